"""The backend stage by stage (backends/compile.STAGES), and the pieces of the path
staging (paths.py: the staging table, the via-point search, the sample counts) on their
own, on the real Pepper model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from laban.backends import compile as cb
from laban.backends.motion import Move
from laban.backends.paths import (MAX_SAMPLES, SAMPLE_DT, SAMPLE_RAD, STRATEGIES, n_samples, path_checker_for,
                                  sample_times, staged_variant, via_search)
from laban.backends.robots import get_robot
from laban.compiler.pipeline import score_from_source
from laban.lang.errors import LabanError

WAVE = ("score w {\n  timing ms\n  pose 600 { right_arm: right high, right_forearm: place high }\n"
        "  pose 400 { right_forearm: right high }\n  pose 500 { torso: turn 170, head: left high }\n}\n")


@pytest.fixture(scope="module")
def backend():
    return cb.Backend.of(get_robot("pepper"))


@pytest.fixture(scope="module")
def score():
    return score_from_source(WAVE, "w.lab", library=None)


def _upto(name: str):
    names = [n for n, _ in cb.STAGES]
    return cb.STAGES[: names.index(name) + 1]


def test_the_stages_in_order():
    assert [n for n, _ in cb.STAGES] == ["rewrite", "time", "targets", "solve key poses", "check key poses", "moves",
                                         "retime", "stage paths", "sample", "report"]


def test_each_stage_gives_the_next_typed_value(backend, score):
    want = [cb.Rewritten, cb.Timed, cb.Targeted, cb.Solved, cb.Solved, cb.Moves, cb.Retimed, cb.Staged, cb.Sampled,
            cb.Trajectory]
    value = score
    for (name, stage), typ in zip(cb.STAGES, want):
        value, diags = stage(backend, value)
        assert isinstance(value, typ), name
        assert all(d.code.startswith("ROB-") for d in diags), name


def test_prefix_and_whole_agree_with_compile_score(backend, score):
    traj = cb.compile_score(score, backend.robot)
    solved, d1 = cb.run_stages(backend, score, _upto("solve key poses"))
    rest, d2 = cb.run_stages(backend, solved, cb.STAGES[len(_upto("solve key poses")):])
    assert [d.code for d in d1 + d2] == [d.code for d in traj.diagnostics]
    assert rest.positions == traj.positions and rest.times == traj.times


def test_targets_stage_splits_a_turn_between_torso_and_head(backend, score):
    """Pepper has no torso yaw joint: torso_turn_to_head gives `turn 170` to the head, so
    nothing is clamped (no ROB-W004) and the head target turns with it."""
    timed, _ = cb.run_stages(backend, score, _upto("time"))
    targeted, diags = cb.targets_stage(backend, timed)
    assert backend.robot.has_rule("torso_turn_to_head") and diags == []
    assert len(targeted.plans) == len(timed.key_poses)
    last = targeted.plans[-1]
    assert backend.robot.torso_yaw_joint is None and last.yaw is None and last.turn_to_head
    from laban.backends.geometry import rot_z
    from laban.lang.directions import Direction

    want = rot_z(np.asarray(Direction.parse("left high").vector(), float), 170.0)
    assert np.allclose(last.targets["head"], want)  # `left high`, turned with the body


def test_solve_stage_poses_within_limits(backend, score):
    solved, _ = cb.run_stages(backend, score, _upto("solve key poses"))
    lo, hi = np.asarray(backend.kin.lower), np.asarray(backend.kin.upper)
    assert len(solved.poses) == len(solved.timed.key_poses) >= 3
    for p in solved.poses:
        assert np.all(p.q >= lo - 1e-9) and np.all(p.q <= hi + 1e-9)


def test_time_stage_refuses_an_hour_long_score(backend):
    long = score_from_source("score l {\n  timing ms\n  pose 4000000 { head: left high }\n}\n", "l.lab", library=None)
    rw, _ = cb.rewrite_stage(backend, long)
    with pytest.raises(LabanError) as e:
        cb.time_stage(backend, rw)
    assert e.value.diagnostics[0].code == "ROB-E008"


# -- paths: the staging table, the via-point search, the sample counts -----------------------


@pytest.fixture(scope="module")
def arm_move(backend):
    pc = path_checker_for(backend.robot, backend.kin)
    g = "right_arm"
    idx = np.array([backend.kin.index[j] for j in backend.robot.groups[g]])
    q0 = backend.kin.rest[idx].copy()
    q1 = np.clip(q0 + np.array([-1.2, -0.4, 1.0, 1.2, 0.0][: len(idx)]), pc.lower[idx], pc.upper[idx])
    m = Move(g, idx, 1.0, 2.0, q0, q1)
    m.w0, m.w1 = 1.0, 2.0
    return pc, m


def test_staging_table_variants_stay_in_the_span_and_reach_the_target(arm_move):
    pc, m = arm_move
    S, E = pc.split[m.group]
    seen = 0
    for name, stages in STRATEGIES:
        sub = staged_variant(m, name, stages, pc.split[m.group], pc.rest, pc.lower, pc.upper, pc.side)
        if not sub:
            continue
        seen += 1
        assert all(m.t0 - 1e-12 <= x.t0 < x.t1 <= m.t1 + 1e-12 for x in sub), name
        assert all(x.staged == name and x.group == m.group for x in sub), name
        final = m.q0.copy()
        pos = {int(i): k for k, i in enumerate(m.idx)}
        for x in sorted(sub, key=lambda x: x.t1):
            final[[pos[int(i)] for i in x.idx]] = x.q1
        assert np.allclose(final, m.q1), name  # every variant ends where the move ends
        parts = [S, E, E[:1], E[1:], np.sort(np.concatenate([S, E]))]
        allowed = [{int(m.idx[k]) for k in p} for p in parts]
        assert all({int(i) for i in x.idx} in allowed for x in sub), name  # a stage moves one part of the arm
    assert seen >= len(STRATEGIES) - 2  # only a missing side pose may skip a variant


def test_sample_counts():
    def mv(dq, dt):
        m = Move("right_arm", np.array([0]), 0.0, dt, np.array([0.0]), np.array([dq]))
        m.w0, m.w1 = 0.0, dt
        return m

    assert n_samples(mv(0.0, 0.0)) == 4  # at least 4
    assert n_samples(mv(100.0, 0.1)) == MAX_SAMPLES  # at most MAX_SAMPLES
    assert n_samples(mv(1.0, 0.1)) == math.ceil(1.0 / SAMPLE_RAD)
    assert n_samples(mv(0.1, 1.0)) == round(1.0 / SAMPLE_DT)
    t = sample_times(1.0, 2.0, 5)
    assert len(t) == 5 and t[0] > 1.0 and t[-1] < 2.0 and np.allclose(np.diff(t), 1 / 6)


def test_via_search_is_seeded_and_ends_at_the_move_ends(backend, arm_move):
    pc, m = arm_move
    base = pc.base(backend.kin.rest)
    a = via_search(m, [], pc, backend.kin.rest, lambda t: t, base, 8)
    b = via_search(m, [], pc, backend.kin.rest, lambda t: t, base, 8)
    assert a is not None and b is not None
    assert a[0] == b[0] and all(np.array_equal(x.q1, y.q1) for x, y in zip(a[1], b[1]))  # compiles repeat exactly
    first, second = a[1]
    assert np.array_equal(first.q0, m.q0) and np.array_equal(second.q1, m.q1)
    assert np.array_equal(first.q1, second.q0)  # through one via point
    assert np.all(first.q1 >= pc.lower[m.idx] - 1e-12) and np.all(first.q1 <= pc.upper[m.idx] + 1e-12)
    assert first.t1 == second.t0 == pytest.approx(1.5)
