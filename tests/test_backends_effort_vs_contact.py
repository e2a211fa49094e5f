"""An effort the arm cannot hold is the robot's; a sweep or a pose into the body is laban's.

Two places traded the second for the first: the start pose, freed of an effort its arms
cannot hold, could be tilted into the body (its contact is tolerated as the gesture's
baseline), and the path staging ranked a move it could not make holdable by one number,
max(contact, effort), so a staged variant with less overload and a hand through the body
beat the straight move that had none."""

from __future__ import annotations

import numpy as np
import pytest

from laban.backends.contact import DEPTH_TOL
from laban.backends.paths import _better


def test_a_staging_ranks_by_contact_before_effort():
    # (contact excess, whole excess) [m]: less contact first, whatever the effort
    assert _better((0.0, 0.150), (0.032, 0.079))
    assert not _better((0.032, 0.079), (0.0, 0.150))
    # the same contact: the whole excess decides, by more than the tolerance
    assert _better((0.0, 0.079), (0.0, 0.150), 1e-4)
    assert not _better((0.0, 0.15, ), (0.0, 0.15005), 1e-4)
    # without an effort check the rank is (e, e): the order of e alone, as before
    for e, f in ((0.01, 0.02), (0.02, 0.01), (0.01, 0.01)):
        for tol in (0.0, 1e-4, 0.02):
            assert _better((e, e), (f, f), tol) == (e < f - tol)


@pytest.mark.slow  # PR2's init (shared) and one compile: ~15 s on the shared machine
def test_a_start_freed_of_its_effort_goes_no_deeper_into_the_body(pr2, monkeypatch):
    """PR2's 30 N m shoulders cannot hold both arms `forward middle` (52 N m). The start
    pose was freed of that effort without looking at the body (its contact is the
    gesture's, tolerated): both forearms tilted 60 deg inward, the grippers 49 mm into each
    other on laban's hulls (25-43 mm on the links' own meshes), and `initialize` swept their
    fingers through each other leaving it (verify: `path`). The start keeps no contact
    between the two arms that the written start does not have: what is left is the
    shoulders' effort (the robot's)."""
    from laban.backends.compile import compile_score, load_score
    from laban.backends.contact import contact_model_for
    from laban.backends.kinematics import kinematics_for

    robot, cache = pr2
    monkeypatch.setenv("LABAN_CACHE_DIR", str(cache))
    arms = ("right_arm: forward middle, right_forearm: forward middle, "
            "left_arm: forward middle, left_forearm: forward middle")
    src = f"score s {{\n  timing ms\n  start {{ {arms} }}\n  pose 500 {{ head: forward low }}\n}}\n"
    traj = compile_score(load_score(src), robot)
    cm = contact_model_for(robot, kinematics_for(robot).joint_names)
    index = {j: k for k, j in enumerate(kinematics_for(robot).joint_names)}
    q = kinematics_for(robot).rest.copy()
    for j, v in zip(traj.joints, traj.positions[0]):
        q[index[j]] = v
    between = [(p, d) for p, d in cm.contacts(q) if d > DEPTH_TOL
               and {g for b in p for g in cm.body_groups.get(b, ())} >= {"left_arm", "right_arm"}]
    assert between == [], between
    assert np.all(np.isfinite(traj.positions[0]))


@pytest.mark.slow  # PR2's init (shared) and one move's staging: ~10 s on the shared machine
def test_a_staging_that_lowers_an_overload_through_the_body_is_not_kept(pr2, monkeypatch):
    """PR2 `come2`'s right arm from a raised, bent pose back down (the left arm hanging
    at its start): no staging keeps the 30 N m shoulder holdable. By max(contact, effort)
    the least bad variant was `forearm leads` (14 mm of overload, a forearm 12 mm into the
    body); ranked contact first the variant kept has no contact (pib `big`, `go`, `nice`,
    `tired`: `forearm first` halved a 1 N m shoulder's overload and put a fingertip 32 mm
    into the trunk, verify `path`; now `effort`, the robot's)."""
    from laban.backends.compile import _accel_limits
    from laban.backends.kinematics import kinematics_for
    from laban.backends.motion import Move, positions
    from laban.backends.paths import STRATEGIES, Staging, Timeline, _MoveStager, _move_excess, path_checker_for, \
        sample_times

    robot, cache = pr2
    monkeypatch.setenv("LABAN_CACHE_DIR", str(cache))
    kin = kinematics_for(robot)
    pc = path_checker_for(robot, kin)
    assert pc.torque_active
    q_start = kin.rest.copy()
    for side, s in (("l", 1.0), ("r", -1.0)):
        for j, v in zip(("shoulder_pan", "shoulder_lift", "upper_arm_roll"), (1.5827 * s, 1.3963, 1.5671 * s)):
            q_start[kin.index[f"{side}_{j}_joint"]] = v
    idx = np.array([kin.index[j] for j in robot.groups["right_arm"]])
    q0 = np.array([-1.249, 0.6591, -2.6952, -1.5082, -1.1424])
    up = Move("right_arm", idx, 2.5, 3.5, q_start[idx].copy(), q0.copy())  # how the arm got there
    m = Move("right_arm", idx, 3.5, 4.5, q0.copy(), np.array([-1.5913, 1.3091, -3.1416, -0.2617, -1.1424]))
    vmax = np.array([robot.limits[j].velocity for j in kin.joint_names])
    st = Staging(robot, kin, pc, q_start, 4.5, vmax, _accel_limits(robot, kin, [up, m], q_start))
    tl = Timeline([up, m], *st.replan([up, m]))
    ex, mbase = _move_excess(st, m, tl.moves, pc.base(q_start))
    assert ex.depth > 0
    stager = _MoveStager(st, m, tl, mbase)
    rows = sample_times(m.w0, m.w1, stager.n)
    ranked = []
    for name, stages in STRATEGIES:
        sub = stager.variant(name, stages)
        for x in sub:
            x.w0, x.w1 = tl.warp(x.t0), tl.warp(x.t1)
        Q = positions([up, *sub], q_start, rows)
        ranked.append((pc.excess(Q, mbase, m.group).depth, pc.excess(Q, mbase, m.group, effort=False).depth, name))
    least = min(ranked)
    assert least[0] > 0 and least[1] > DEPTH_TOL  # by one number: an overload lowered through the body
    accepted, best = stager.fixed(ex.row)
    assert accepted is None  # no variant is free
    assert best[0][0] == 0.0 and best[1] != least[2]  # ranked contact first: one that keeps off the body
    assert min(c for _, c, _ in ranked) <= 0.0
