"""The joint-space path search (backends/planner.py): the last resort of the path staging
for an arm move that no staged variant or via point frees."""

from __future__ import annotations

import numpy as np
import pytest

from laban.backends import planner
from laban.backends.motion import Move, positions
from laban.backends.paths import path_checker_for
from laban.backends.robots import get_robot


@pytest.fixture(scope="module")
def pepper_move():
    """Pepper's right arm from a bent-out pose to one with the elbow yaw turned the other
    way: the straight joint-space line sweeps the forearm through the body."""
    from laban.backends.kinematics import kinematics_for

    r = get_robot("pepper")
    kin = kinematics_for(r)
    pc = path_checker_for(r, kin)
    g = "right_arm"
    idx = np.array([kin.index[j] for j in r.groups[g]])
    m = Move(g, idx, 1.0, 2.0, np.array([1.56, -0.14, 1.22, 0.52]), np.array([1.62, -0.13, -0.5, 0.95]))
    m.w0, m.w1 = 1.0, 2.0
    mbase = pc.base(kin.rest)
    for q in positions([m], kin.rest, np.array([1.0, 2.0])):
        pc.add_baseline(mbase, q)
    return pc, kin.rest, m, mbase


def _dense(moves: list[Move], q_start: np.ndarray) -> np.ndarray:
    return positions(moves, q_start, np.linspace(1.0, 2.0, 500))


def test_the_search_frees_a_colliding_move(pepper_move):
    pc, rest, m, mbase = pepper_move
    assert pc.excess(_dense([m], rest)[1:-1], mbase, m.group).depth > 0.01  # the straight move collides
    planner.forget(pc)
    sub = planner.plan_path(m, [], pc, rest, lambda t: t, mbase, 40)
    assert sub is not None and len(sub) >= 2
    assert all(x.staged == planner.PLANNED and x.group == m.group for x in sub)
    assert np.array_equal(sub[0].q0, m.q0) and np.array_equal(sub[-1].q1, m.q1)
    assert sub[0].t0 == m.t0 and sub[-1].t1 == m.t1
    assert all(np.array_equal(a.q1, b.q0) and a.t1 == b.t0 for a, b in zip(sub, sub[1:]))  # consecutive stages
    lo, hi = pc.lower[m.idx], pc.upper[m.idx]
    assert all(np.all(x.q1 >= lo) and np.all(x.q1 <= hi) for x in sub)  # waypoints inside the limits
    assert pc.excess(_dense(sub, rest), mbase, m.group).depth <= 0  # free at 2 ms steps, not only where searched


def test_the_search_repeats_exactly(pepper_move):
    pc, rest, m, mbase = pepper_move
    runs = []
    for _ in range(2):
        planner.forget(pc)  # searched again, not remembered
        runs.append(planner.plan_path(m, [], pc, rest, lambda t: t, mbase, 40))
    a, b = runs
    assert a is not None and len(a) == len(b)
    assert all(np.array_equal(x.q1, y.q1) and x.t1 == y.t1 for x, y in zip(a, b))


def test_no_search_when_a_key_pose_collides(pepper_move):
    """The key poses are the search's ends: one that collides (beyond the baseline) has no
    free path (ROB-W005 is that pose's), and the search says None at once."""
    pc, rest, m, mbase = pepper_move
    bad = Move(m.group, m.idx, 1.0, 2.0, m.q0.copy(), m.q1.copy())
    bad.w0, bad.w1 = 1.0, 2.0
    elbow_in = bad.q1.copy()
    for v in np.linspace(pc.lower[m.idx[2]], pc.upper[m.idx[2]], 25):
        elbow_in[2] = v
        q = rest.copy()
        q[m.idx] = elbow_in
        if pc.excess(q[None], pc.base(rest), m.group).depth > 0:
            break
    else:
        pytest.skip("no colliding target on this arm")
    bad.q1 = elbow_in
    planner.forget(pc)
    assert planner.plan_path(bad, [], pc, rest, lambda t: t, pc.base(rest), 40) is None


@pytest.mark.slow  # init, two compiles and a simulation of PR2: ~30-50 s on the shared machine
def test_pr2_move_out_of_the_start_is_planned_free(pr2, monkeypatch):
    """PR2 `surprised`: the arms leave `place low` beside the wide base for `forward low`
    arms; every staged variant and via point swept the wrist 25 mm through the base
    (ROB-W007, verify: `path`). The path search finds a free way; the trajectory stays in
    its limits, compiles again to the same bits, and the verifier finds no collision. The
    torso lift at its lowest (0): the sweep was measured when the simulation welded the held
    lift there whatever its rest; at init's mid-range rest the hands hang above the base."""
    from dataclasses import replace

    from laban.backends.compile import compile_gesture
    from laban.backends.trajectory import check_limits
    from laban.backends.verify import verify_gesture

    from laban.backends.kinematics import kinematics_for

    robot, cache = pr2
    robot = replace(robot, rest={**robot.rest, "torso_lift_joint": 0.0})
    monkeypatch.setenv("LABAN_CACHE_DIR", str(cache))
    pc = path_checker_for(robot, kinematics_for(robot))
    planner.forget(pc)
    traj = compile_gesture("surprised", robot)
    assert any(d.code == "ROB-W006" and d.extra.get("strategy") == planner.PLANNED for d in traj.diagnostics)
    assert not [d for d in traj.diagnostics if d.code == "ROB-W007"]
    assert check_limits(traj, robot) == []
    planner.forget(pc)  # searched again, not remembered
    again = compile_gesture("surprised", robot)
    assert np.array_equal(np.asarray(traj.positions), np.asarray(again.positions))
    assert traj.times == again.times
    rep = verify_gesture("surprised", robot)
    assert rep.collisions == [] and rep.passed, [d.message for d in rep.diagnostics][:3]
