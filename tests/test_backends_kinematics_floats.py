"""The IK loop's arithmetic on Python floats is numpy's, bit for bit.

``Kinematics`` measures each segment's axis, the dynamic carriers' local axes and the solve
cost on Python floats (a seed table runs ~250 000 IK steps; numpy's per-call overhead on
3-vectors was most of a step). That is only right if the floats are the ones the numpy
expressions give: ``b - a``, ``v / sqrt(v @ v)``, ``R.T @ v`` and ``Rlw @ v``, ``v @ t``,
and ``errors_deg`` must be ``angle_deg(segment_vector(c), t)``.
These tests compare them on random configurations of a robot with rigid carriers and a
head axis (Pepper) and one whose upper-arm axis is re-measured every step (Unitree G1), and
check that setting the configuration the model is already in keeps its frames while any
other refreshes them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from laban.backends.geometry import angle_deg
from laban.backends.kinematics import kinematics_for
from laban.backends.robots import get_robot


def _numpy_axis(kin, sm) -> np.ndarray:
    w = kin.wrapper
    if sm.facing is not None:
        v = w.get_T_world_frame(sm.carrier)[:3, :3] @ sm.facing
    else:
        v = w.get_T_world_frame(sm.end)[:3, 3] - w.get_T_world_frame(sm.origin)[:3, 3]
    return v / math.sqrt(float(v @ v))


def _configs(kin, n: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(kin.lower, kin.upper)


@pytest.mark.parametrize("robot", ["pepper", "g1"])
def test_axes_and_cost_on_floats_are_numpys(robot):
    kin = kinematics_for(get_robot(robot))
    rng = np.random.default_rng(7)
    dynamic = 0
    for q in _configs(kin, 40, 1):
        kin.set_q(q)
        Rwl = kin.torso_rotation()
        Rlw = Rwl.T
        terms, want = [], 0.0
        for col, sm in kin.segments.items():
            v = _numpy_axis(kin, sm)
            assert kin._axis_xyz(sm) == tuple(v.tolist()), col
            assert np.array_equal(kin._current_axis(sm), v), col
            assert kin.segment_vector(col).tobytes() == (Rwl.T @ v).tobytes(), col
            R = kin.wrapper.get_T_world_frame(sm.carrier)[:3, :3]
            assert np.array_equal(kin._measure_axis_fast(sm), R.T @ v), col
            dynamic += sm.dynamic
            t = rng.normal(size=3)
            t /= np.linalg.norm(t)
            w = float(rng.uniform(0.01, 1.0))
            terms.append((sm, tuple(t.tolist()), w))
            want += w * (1.0 - max(-1.0, min(1.0, float((Rlw @ v) @ t))))
        assert kin._terms_cost(terms, Rlw.tolist()) == want
        tgt = {sm.column: np.array(t) for sm, t, _w in terms}
        want_err = {c: angle_deg(Rwl.T @ _numpy_axis(kin, kin.segments[c]), t) for c, t in tgt.items()}
        assert kin.errors_deg(tgt) == want_err
    assert robot != "g1" or dynamic  # G1's upper arms have no rigid carrier: the fast measure is exercised
    kin.set_q(kin.rest)


def test_setting_the_same_configuration_keeps_the_frames():
    kin = kinematics_for(get_robot("pepper"))
    q = next(_configs(kin, 1, 2))
    kin.set_q(q)
    T = kin._frame("RElbowRoll")
    kin.set_q(q.copy())  # the same bits: nothing to update
    assert kin._frame("RElbowRoll") is T
    q2 = q.copy()
    q2[kin.index["RShoulderPitch"]] += 0.1
    kin.set_q(q2)
    fresh = kin.wrapper.get_T_world_frame("RElbowRoll")
    assert kin._frame("RElbowRoll") is not T and np.array_equal(kin._frame("RElbowRoll"), fresh)
    assert not np.allclose(fresh, T)
    kin.set_q(kin.rest)


@pytest.mark.parametrize("robot", ["pepper", "g1"])
def test_a_solves_answer_set_again_reads_as_fresh_frames(robot):
    """A seed table sets each solve's answer again to measure it: the model must then be at
    that answer (whether the solve left it there or not)."""
    kin = kinematics_for(get_robot(robot))
    target = np.array([1.0, 0.0, -1.0]) / math.sqrt(2.0)
    for q in _configs(kin, 4, 3):
        q1 = kin.solve(0.5 * (q + kin.rest), {"right_arm": target, "right_forearm": np.array([1.0, 0.0, 0.0])},
                       iterations=30, tol=1e-6)
        kin.set_q(q1)
        assert np.array_equal(kin.get_q(), np.clip(q1, kin.lower, kin.upper))
        for col, sm in kin.segments.items():
            assert np.array_equal(kin._current_axis(sm), _numpy_axis(kin, sm)), col
    kin.set_q(kin.rest)


@pytest.mark.parametrize("robot", ["pepper", "g1"])
def test_a_solve_leaves_the_joints_it_does_not_move_bit_for_bit(robot):
    """The loop measures a step on the joints it moves only: the masked ones (other groups,
    ``fixed``) must come out of placo's QP with the seed's exact bits."""
    kin = kinematics_for(get_robot(robot))
    group = kin.robot.groups["right_arm"]
    target = np.array([0.3, -0.6, -0.7]) / np.linalg.norm([0.3, -0.6, -0.7])
    solved = 0
    for q in _configs(kin, 6, 4):
        seed = np.clip(0.5 * (q + kin.rest), kin.lower, kin.upper)
        out = kin.solve(seed, {"right_arm": target}, iterations=20, tol=1e-9, fixed=[group[0]])
        moved = [kin.index[j] for j in group[1:]]
        still = [i for i in range(len(seed)) if i not in moved]
        assert out[still].tobytes() == seed[still].tobytes()
        solved += np.abs(out[moved] - seed[moved]).max() > 1e-3
    assert solved >= 3  # the solves did move the group's other joints
    kin.set_q(kin.rest)


def test_step_is_numpys_largest_change():
    from laban.backends.kinematics import _step

    rng = np.random.default_rng(5)
    for k in range(300):
        a, b = rng.normal(size=9), rng.normal(size=9)
        if k % 10 == 1:
            a[k % 9] = np.nan
        if k % 10 == 2:
            b[(k + 3) % 9] = np.inf
        pos = tuple(range(9))
        want = float(np.abs(a - b).max())
        got = _step(a.tolist(), b.tolist(), pos)
        assert (math.isnan(got) and math.isnan(want)) or got == want
    assert _step([1.0], [2.0], ()) == 0.0


@pytest.mark.parametrize("robot", ["pepper", "g1"])
def test_a_configuration_come_back_to_reads_as_fresh_frames(robot):
    """set_q to a configuration the model was at a few moves ago gets the frames and axes
    read there (Kinematics._recall): they must be what reading them afresh gives."""
    kin = kinematics_for(get_robot(robot))
    qs = list(_configs(kin, 5, 6))
    for q in qs:  # read every segment's axis at each configuration, remembered
        kin.set_q(q)
        for sm in kin.segments.values():
            kin._current_axis(sm)
    for q in reversed(qs):  # back to each: recalled, and equal to a fresh read
        kin.set_q(q)
        assert np.array_equal(kin.torso_rotation(), kin.wrapper.get_T_world_frame(kin.robot.torso_frame)[:3, :3]
                              @ kin.R_tl)
        for col, sm in kin.segments.items():
            assert np.array_equal(kin._current_axis(sm), _numpy_axis(kin, sm)), col
            assert kin._axis_xyz(sm) == tuple(_numpy_axis(kin, sm).tolist()), col
    kin.set_q(kin.rest)


@pytest.mark.parametrize("robot", ["pepper", "nao"])
def test_tasks_not_aimed_again_solve_as_when_aimed_every_time(robot):
    """A task already holding a target's (read-only) world vector is not set to it again
    (Kinematics._aimed): a run of solves sharing targets, some exactly on the segment
    (nudged off the singularity, which forgets the aim), gives the answers it gives when
    every targeted task is set before each solve (the form it replaced)."""
    from laban.backends.memo import clear_all

    kin = kinematics_for(get_robot(robot))
    rng = np.random.default_rng(11)
    cols = [c for c in ("right_arm", "right_forearm", "left_arm", "head") if c in kin.segments]
    base = {}
    for c in cols:
        t = rng.normal(size=3)
        base[c] = t / np.linalg.norm(t)
    kin.set_q(kin.rest)
    on_axis = {"right_arm": kin.segment_vector("right_arm")}  # exactly on the segment: nudged
    runs = []
    for k in range(12):
        tg = dict(base)
        c = cols[k % len(cols)]
        t = base[c] + rng.normal(scale=0.3, size=3)
        tg[c] = t / np.linalg.norm(t)
        runs.append({**tg, **on_axis} if k % 4 < 2 else tg)  # on the segment from rest, then from elsewhere
    seeds = [kin.rest.copy() if k % 4 == 0 else rng.uniform(kin.lower, kin.upper) for k in range(len(runs))]
    answers = []
    for forget in (False, True):
        clear_all()
        kin._aimed.clear()
        got = []
        for seed, tg in zip(seeds, runs):
            if forget:
                kin._aimed.clear()  # every targeted task set again, as before
            got.append(kin.solve(seed, tg, iterations=8, tol=1e-5).tobytes())
        answers.append(got)
    assert answers[0] == answers[1]
    kin.set_q(kin.rest)
