"""Key poses chosen again when no free way reaches them (backends/rekey.py): the staging
and the path search cannot join two key poses that lie in separate regions of the free
space; another solution of the symbols, or a nearby direction, can be reached."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from laban.backends import planner, rekey
from laban.backends.motion import Move
from laban.backends.paths import StagingReport, path_checker_for
from laban.backends.robots import get_robot
from laban.lang.errors import LabanError

ERD_SEEDS = Path(__file__).resolve().parent / "fixtures" / "backends" / "erd_seeds"


def _pepper_space(q1: np.ndarray | None = None):
    from laban.backends.kinematics import kinematics_for

    r = get_robot("pepper")
    kin = kinematics_for(r)
    pc = path_checker_for(r, kin)
    idx = np.array([kin.index[j] for j in r.groups["right_arm"]])
    q0 = np.array([1.56, -0.14, 1.22, 0.52])
    q1 = np.array([1.62, -0.13, -0.5, 0.95]) if q1 is None else q1
    m = Move("right_arm", idx, 0.0, 1.0, q0, q1)
    rows = np.array([kin.rest, kin.rest])
    rows[0][idx], rows[1][idx] = q0, q1
    mbase = pc.add_baseline(pc.add_baseline(pc.base(kin.rest), rows[0]), rows[1])
    return planner.PathSpace.between(m, rows[:1], pc, mbase), pc, kin, m


def test_connected_finds_a_way_round_the_body():
    """Pepper's forearm swept through the body by the straight move: the two poses are
    joined all the same (the search goes round), and the answer repeats."""
    sp, *_ = _pepper_space()
    assert not sp.segment_free(sp.m.q0, sp.m.q1)  # the straight way is not free
    assert planner.connected(sp, 200)
    assert planner.connected(_pepper_space()[0], 200)


def test_connected_refuses_an_end_in_the_body():
    sp, pc, kin, m = _pepper_space()
    for v in np.linspace(pc.lower[m.idx[2]], pc.upper[m.idx[2]], 25):
        q1 = m.q1.copy()
        q1[2] = v
        q = kin.rest.copy()
        q[m.idx] = q1
        if pc.excess(q[None], pc.base(kin.rest), m.group).depth > 0:
            break
    else:
        pytest.skip("no colliding target on this arm")
    sp2, *_ = _pepper_space(q1)
    sp2.mbase = pc.base(kin.rest)  # the end's own contact counts
    assert not planner.connected(sp2, 200)
    assert sp2.checks <= 2  # refused at the ends: no search


def test_unreached_is_the_arm_sweeps_in_time_order():
    idx = np.arange(3)
    mk = lambda g, t1: Move(g, idx, t1 - 1.0, t1, np.zeros(3), np.ones(3))  # noqa: E731
    rs = [StagingReport(mk("right_arm", 3.0), None, 0.02, 1.0, 1.0, left=("contact", ("a", "b"))),
          StagingReport(mk("right_arm", 2.5), None, 0.002, 1.0, 1.0, left=("contact", ("a", "b"))),  # verify allows it
          StagingReport(mk("left_arm", 2.0), None, 0.02, 1.0, 1.0, left=("effort", "j", 1.2), contact_left=0.01),
          StagingReport(mk("right_arm", 1.0), None, 0.02, 1.0, 1.0, left=("effort", "j", 1.2)),  # an effort only
          StagingReport(mk("torso", 1.5), None, 0.02, 1.0, 1.0, left=("contact", ("a", "b"))),  # not an arm
          StagingReport(mk("left_arm", 0.5), "over", -0.001, 1.0, 1.2)]  # staged free
    assert [(r.move.group, r.move.t1) for r in rekey.unreached(rs)] == [("left_arm", 2.0), ("right_arm", 3.0)]


def _erd_robot(rel: str, tmp_path: Path, monkeypatch):
    from laban.backends.robots.description import example_robot_data_dir
    from laban.backends.robots.init import init_robot

    try:
        urdf = example_robot_data_dir() / rel
    except LabanError:
        pytest.skip("example-robot-data is not installed")
    cache = tmp_path / "cache"
    shutil.copytree(ERD_SEEDS, cache / "seeds")
    monkeypatch.setenv("LABAN_CACHE_DIR", str(cache))
    return get_robot(init_robot(urdf, tmp_path / "robot").path)


def _sweeps(t) -> list[str]:
    return [d.message for d in t.diagnostics if d.code == "ROB-W007" and "sweeps" in d.message]


@pytest.mark.parametrize("model,gesture", [
    # the right shoulder's roll turns the hanging arm only toward the body: a raised right
    # arm lies across the torso from the hanging one
    ("simple_humanoid_description/urdf/simple_humanoid_classical.urdf", "robot_d"),
    # the IK's pose for the forearm `right_forward high` sits in a pocket of the free space
    # (its key pose collides itself, ROB-W005: chosen again only within collision_tilt_deg)
    ("so_arm_description/urdf/so101.urdf", "deictic_me_rotate_l"),
])  # 4-6 s each at a load of 3, 10-16 s at 8
def test_a_key_pose_no_way_reaches_is_chosen_again(model, gesture, tmp_path, monkeypatch):
    from laban.backends.compile import compile_score
    from laban.compiler.pipeline import load_score

    robot = _erd_robot(model, tmp_path, monkeypatch)
    with monkeypatch.context() as mp:
        mp.setattr(rekey, "REKEY_ROUNDS", 0)  # the compile without it: the key pose the IK chose
        before = compile_score(load_score(gesture), robot)
    assert _sweeps(before)
    t = compile_score(load_score(gesture), robot)
    assert not _sweeps(t), _sweeps(t)
    said = [d for d in t.diagnostics if d.code == "ROB-W008" and "so that a free way reaches it" in d.message]
    assert said
    if any(d.code == "ROB-W005" for d in before.diagnostics):
        assert all(d.extra["extra_deg"] <= robot.collision_tilt_deg + rekey.EXTRA_DEG for d in said)
    cols = {d.extra["column"] for d in said}
    blocked = {e["column"] for e in t.fidelity["per_symbol"] if e["status"] == "blocked"}
    assert cols & blocked or all(e["status"] == "unreachable" for e in t.fidelity["per_symbol"]
                                 if e["column"] in cols)
    again = compile_score(load_score(gesture), robot)
    assert np.array_equal(np.asarray(again.positions), np.asarray(t.positions))
