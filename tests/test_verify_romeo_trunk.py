"""Romeo's second trunk shell, left out of the collision model (robot.toml [collision] drop)."""

from __future__ import annotations

import numpy as np

from laban.backends.robots import get_robot


def _world_cloud(robot, link: str) -> np.ndarray:
    """The link's collision vertices in the world at the rest pose (pinocchio FK)."""
    import pinocchio as pin

    from laban.backends.capsules import link_clouds
    from laban.backends.simmodel import package_roots

    pts = link_clouds(robot.urdf_path, package_roots())[link]
    model = pin.buildModelFromXML(robot.urdf_text())
    data = model.createData()
    q = pin.neutral(model)
    for j, v in robot.rest.items():
        q[model.joints[model.getJointId(j)].idx_q] = v
    pin.framesForwardKinematics(model, data, q)
    M = data.oMf[model.getFrameId(link)]
    return pts @ M.rotation.T + M.translation


def test_romeo_body_and_torso_carry_the_same_trunk_shell():
    """The fact the declaration rests on: at rest the two shells coincide (extents within 2 mm)."""
    r = get_robot("romeo")
    body, torso = _world_cloud(r, "body"), _world_cloud(r, "torso")
    assert np.allclose(body.min(axis=0), torso.min(axis=0), atol=0.002)
    assert np.allclose(body.max(axis=0), torso.max(axis=0), atol=0.002)


def test_dropped_shell_is_not_in_the_model_and_arms_are_clear_at_rest():
    from laban.backends.simmodel import sim_model_for

    r = get_robot("romeo")
    assert [link for link, _ in r.drop_shapes] == ["body"] and all(why for _, why in r.drop_shapes)
    sm = sim_model_for(r)
    assert "body" not in set(sm.geom_body)
    # with the static copy gone, neither the arms nor the neck touch the trunk at rest
    assert not any("Shoulder" in a + b or "Neck" in a + b for a, b in sm.rest_depth)


def test_trunk_turn_with_hanging_arms_is_free_on_romeo():
    from laban.backends.verify import verify_gesture

    rep = verify_gesture("contrast", "romeo")  # turn right 40 / left 40 with hanging arms
    assert not rep.collisions, [f.message for f in rep.collisions]
