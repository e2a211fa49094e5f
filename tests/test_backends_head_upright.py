"""A head direction is where the face points with the head upright (Kinematics.head_cost):
a redundant neck is not allowed to cock the head to face closer."""

from __future__ import annotations

import numpy as np

from laban.backends.compile import compile_gesture
from laban.backends.kinematics import HEAD_TILT_FREE_DEG, kinematics_for
from laban.backends.robots import get_robot
from laban.lang.directions import Direction


def _tilt_at(robot, traj, k) -> float:
    kin = kinematics_for(robot)
    q = kin.rest.copy()
    for j, v in zip(traj.joints, traj.keyframes[k].positions):
        q[kin.index[j]] = v
    kin.set_q(q)
    return kin.head_tilt_deg()


def test_icub_looks_down_without_rolling_its_head():
    """iCub `nice`: head forward low. The plain solve rolled neck_roll to its limit
    (70 deg) and put the head into the upper arm; upright, the verifier finds no contact."""
    from laban.backends.verify import verify_gesture

    r = get_robot("icub")
    t = compile_gesture("nice", r)
    assert all(_tilt_at(r, t, k) <= HEAD_TILT_FREE_DEG + 0.5 for k in range(len(t.keyframes)))
    assert verify_gesture("nice", r).passed


def test_plain_solve_would_roll_and_upright_solve_does_not():
    r = get_robot("icub")
    kin = kinematics_for(r)
    target = np.asarray(Direction.parse("forward high").vector(), float)
    plain = kin.solve(kin.rest, {"head": target}, iterations=40, upright=False)
    kin.set_q(plain)
    assert kin.head_tilt_deg() > 30  # the rolled optimum exists: the test can fail
    up = kin.solve(kin.rest, {"head": target}, iterations=40)
    kin.set_q(up)
    assert kin.head_tilt_deg() <= HEAD_TILT_FREE_DEG
    kin.set_q(kin.rest)


def test_two_joint_necks_are_upright_by_construction():
    for name in ("pepper", "nao", "romeo"):
        r = get_robot(name)
        kin = kinematics_for(r)
        for d in ("left high", "right_forward low", "forward high"):
            q = kin.solve(kin.rest, {"head": np.asarray(Direction.parse(d).vector(), float)}, iterations=40)
            kin.set_q(q)
            assert kin.head_tilt_deg() < 1.0, (name, d)
        kin.set_q(kin.rest)
