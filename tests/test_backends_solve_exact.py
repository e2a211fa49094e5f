"""The solve stage's faster forms give the floats of the forms they replaced.

The key-pose check's ``collision`` / ``overload`` / ``badness_of`` are running maxima on
Python floats: each is compared here with the numpy expression it replaced, on random
configurations of robots with contact shapes and effort-limited joints."""

from __future__ import annotations

import math

import numpy as np
import pytest

from laban.backends.contact import excess
from laban.backends.dynamics import HOLD_SHARE, M_PER_SHARE
from laban.backends.kinematics import kinematics_for
from laban.backends.robots import get_robot


@pytest.mark.parametrize("robot", ["pepper", "talos"])
def test_pose_check_maxima_are_the_numpy_forms(robot):
    from laban.backends.keyposes import _PoseCheck

    rob = get_robot(robot)
    kin = kinematics_for(rob)
    check = _PoseCheck(rob, kin, kin.rest)
    rng = np.random.default_rng(11)
    groups = [g for g in ("right_arm", "left_arm", "head") if rob.groups.get(g)]
    seen_contact = seen_load = 0
    for _ in range(40):
        q = rng.uniform(kin.lower, kin.upper)
        pairs = check.pc.contacts(q) if check.pc is not None else []
        sh = check.dyn.effort_shares(q) if len(check.usable) else np.zeros(0)
        for group in [None, *groups]:
            cm = check.pc.contact if check.pc is not None else None
            want_c = max([excess(dc, p, check.base, check.tol) for p, dc in pairs
                          if cm is not None and cm.moves_with(p, group)] + [0.0])
            d = sh - HOLD_SHARE
            if group is not None:
                d = d[np.array([check.joint_group[i] == group for i in check.usable], dtype=bool)]
            want_o = max(float(np.max(d, initial=0.0)), 0.0) if len(check.usable) else 0.0
            assert check.collision(q, group) == want_c
            assert check.overload(q, group) == want_o
            want_b = max(want_c / M_PER_SHARE, want_o)
            assert check.badness(q, group) == want_b
            if group is not None:
                assert check.badness_of(q, group) == (want_b, check.badness(q))
            seen_contact += want_c > 0
            seen_load += want_o > 0
    assert seen_contact  # random poses do collide: the contact branch is exercised
    assert robot != "talos" or seen_load  # TALOS's weak shoulders: the effort branch too
    kin.set_q(kin.rest)


def test_plan_arms_float_pass_is_the_numpy_pass():
    """solve._viterbi (Python floats) against solve._viterbi_arrays (the numpy pass it
    replaced) on random layers with ties, NaN joints and layers without a target."""
    from laban.backends.solve import _viterbi, _viterbi_arrays

    robot = get_robot("pepper")
    kin = kinematics_for(robot)
    joints = robot.groups["right_arm"]
    idx = [kin.index[j] for j in joints]
    vmax = [float(robot.limits[j].velocity) for j in joints]
    rng = np.random.default_rng(3)
    ties = 0
    for trial in range(200):
        layers = []
        for _ in range(int(rng.integers(1, 9))):
            if rng.random() < 0.2:
                layers.append(None)
                continue
            base = rng.uniform(kin.lower[idx], kin.upper[idx]).tolist()
            layer = []
            for _ in range(int(rng.integers(1, 5))):
                c = list(base) if rng.random() < 0.3 else rng.uniform(kin.lower[idx], kin.upper[idx]).tolist()
                if rng.random() < 0.4:
                    c[2:] = [math.nan] * (len(c) - 2)  # the forearm keeps its bend
                ties += c in layer
                layer.append(c)
            layers.append(layer)
        got = _viterbi(kin.rest[idx].tolist(), vmax, layers)
        want = _viterbi_arrays(kin.rest[idx].copy(), np.array(vmax), layers)
        assert len(got) == len(want)
        for g, w in zip(got, want):
            assert (g is None) == (w is None)
            if g is not None:
                assert np.array(g, float).tobytes() == np.asarray(w, float).tobytes(), trial
    assert ties  # equal candidates: the first state of least total is kept by both


@pytest.mark.parametrize("robot", ["pepper", "icub"])
def test_head_seed_on_floats_is_the_numpy_choice(robot):
    """solve._seed_head picks, on floats, the head candidate the numpy form picked:
    ``min(cands, key=lambda c: float(np.sum((np.asarray(c) - prev) ** 2)))``, for every
    head direction of the table, from random previous poses and from a candidate itself
    (ties: the first of equals)."""
    from laban.backends.seeds import VECTORS, seed_table
    from laban.backends.solve import _seed_head

    rob = get_robot(robot)
    kin = kinematics_for(rob)
    table = seed_table(rob)
    idx = [kin.index[j] for j in table.head.joints]
    rng = np.random.default_rng(5)
    checked = 0
    for d, cands in enumerate(table.head.q):
        if not cands:
            continue
        for trial in range(6):
            q_prev = rng.uniform(kin.lower, kin.upper)
            if trial == 0:
                q_prev[idx] = cands[-1]
            prev = q_prev[idx]
            want = min(cands, key=lambda c: float(np.sum((np.asarray(c) - prev) ** 2)))
            q_seed = q_prev.copy()
            _seed_head(kin, table, {"head": VECTORS[d]}, q_seed, q_prev)
            assert q_seed[idx].tobytes() == np.asarray(want, float).tobytes(), (d, trial)
            checked += 1
    assert checked > 50
