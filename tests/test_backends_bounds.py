"""The conservative pre-test of the exact contact query (backends/bounds.py): a row it
clears has no contact that could count, on random moves of the bundled robots; the path
check's answers are the same with and without it."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from laban.backends.bounds import SAFETY, _DSBL_FILTERPARENT, capsule_of_geom
from laban.backends.contact import contact_model_for
from laban.backends.kinematics import kinematics_for
from laban.backends.paths import path_checker_for
from laban.backends.robots import get_robot


def _moves(kin, rng, n_moves: int = 30, rows: int = 20) -> np.ndarray:
    """Rows of random straight moves within the limits: in each, one group's joints go
    from one random configuration to another (the others still), or every joint does."""
    lo, hi = np.asarray(kin.lower, float), np.asarray(kin.upper, float)
    groups = list(kin.robot.groups.values()) + [list(kin.joint_names)]
    out = []
    for k in range(n_moves):
        a, b = rng.uniform(lo, hi), rng.uniform(lo, hi)
        idx = [kin.index[j] for j in groups[k % len(groups)] if j in kin.index]
        Q = np.repeat(a[None], rows, axis=0)
        Q[:, idx] = a[idx] + np.linspace(0.0, 1.0, rows)[:, None] * (b[idx] - a[idx])
        out.append(Q)
    return np.stack(out)


def _violations(cm, moves: np.ndarray) -> tuple[int, int]:
    """(rows cleared for some group with a contact of a pair that counts for it, rows
    cleared): a contact deeper than 1e-6 m on a row the pre-test cleared is a violation."""
    groups = [None, *cm_groups(cm)]
    bad = cleared = 0
    for Q in moves:
        clear = {g: cm.clear(Q, g) for g in groups}
        for k, q in enumerate(Q):
            hits = [(p, d) for p, d in cm.contacts(q) if d > 1e-6]
            for g in groups:
                cleared += bool(clear[g][k])
                bad += bool(clear[g][k]) and any(cm.moves_with(p, g) for p, _ in hits)
    return bad, cleared


def cm_groups(cm) -> list[str]:
    return sorted(set().union(*cm.body_groups.values()))


@pytest.mark.parametrize("name", ["pepper", "nao", "gesturebot"])
def test_a_cleared_row_has_no_contact_that_counts(name):
    robot = get_robot(name)
    kin = kinematics_for(robot)
    cm = contact_model_for(robot, kin.joint_names)
    bad, cleared = _violations(cm, _moves(kin, np.random.default_rng(7)))
    assert cleared > 100  # the check is about something
    assert bad == 0


def test_the_check_catches_capsules_a_centimetre_too_thin():
    """The random moves come close enough to contact that a pre-test with every capsule
    1 cm thinner than the shape it must enclose is caught clearing a touching row."""
    robot = get_robot("pepper")
    kin = kinematics_for(robot)
    cm = contact_model_for(robot, kin.joint_names)
    cm.clear(kin.rest[None], None)
    good = cm._bounds
    thin = copy.copy(good)
    thin.radius = np.maximum(good.radius - 0.01, 0.0)
    thin._by_group = {}
    try:
        cm._bounds = thin
        bad, _ = _violations(cm, _moves(kin, np.random.default_rng(7)))
    finally:
        cm._bounds = good
    assert bad > 0


@pytest.mark.parametrize("name", ["pepper", "nao"])
def test_every_contact_mujoco_reports_is_a_candidate_pair(name):
    import mujoco

    assert _DSBL_FILTERPARENT == int(mujoco.mjtDisableBit.mjDSBL_FILTERPARENT)
    robot = get_robot(name)
    kin = kinematics_for(robot)
    cm = contact_model_for(robot, kin.joint_names)
    cm.clear(kin.rest[None], None)
    cand = {tuple(p) for p in cm._bounds.pairs.tolist()}
    seen = 0
    for Q in _moves(kin, np.random.default_rng(3), n_moves=120):
        for q in Q:
            cm.contacts(q)
            for c in range(cm.d.ncon):
                assert tuple(sorted(int(g) for g in cm.d.contact.geom[c])) in cand
                seen += 1
    assert seen > 20


@pytest.mark.parametrize("name", ["pepper", "nao"])
def test_the_capsule_points_follow_mujoco_kinematics(name):
    import mujoco

    robot = get_robot(name)
    kin = kinematics_for(robot)
    cm = contact_model_for(robot, kin.joint_names)
    cm.clear(kin.rest[None], None)
    b = cm._bounds
    for Q in _moves(kin, np.random.default_rng(5), n_moves=8, rows=5):
        cm._set(Q[0])
        mujoco.mj_kinematics(cm.m, cm.d)
        w = b.points_world(Q, cm.d.xpos.copy(), cm.d.xmat.copy())
        for k, q in enumerate(Q):
            cm._set(q)
            mujoco.mj_kinematics(cm.m, cm.d)
            for g in range(cm.m.ngeom):
                a, e, _r = capsule_of_geom(cm.m, g)
                want = cm.d.geom_xpos[g][:, None] + cm.d.geom_xmat[g].reshape(3, 3) @ np.stack([a, e], 1)
                got = w[3 * k:3 * k + 3, b.column[g]:b.column[g] + 2]
                assert np.abs(got - want).max() < 1e-9


def test_a_mesh_capsule_encloses_every_vertex():
    """g1's links are convex hulls of mesh vertices: each capsule holds all of them."""
    from laban.backends.simmodel import sim_model_for

    m = sim_model_for(get_robot("g1")).model
    meshes = 0
    for g in range(m.ngeom):
        if int(m.geom_type[g]) != 7:
            continue
        a, b, r = capsule_of_geom(m, g)
        mid = int(m.geom_dataid[g])
        v = np.asarray(m.mesh_vert[m.mesh_vertadr[mid]:m.mesh_vertadr[mid] + m.mesh_vertnum[mid]], float)
        d = b - a
        s = np.clip((v - a) @ d / max(float(d @ d), 1e-300), 0.0, 1.0)
        assert np.linalg.norm(v - a - s[:, None] * d, axis=1).max() <= r + 1e-12
        meshes += 1
    assert meshes > 10


def test_the_path_check_gives_the_same_answers_with_and_without_the_pretest():
    robot = get_robot("pepper")
    kin = kinematics_for(robot)
    pc = path_checker_for(robot, kin)
    cm = pc.contact
    base = pc.base(kin.rest)
    moves = _moves(kin, np.random.default_rng(11), n_moves=24, rows=16)
    asked = []
    for Q in moves:
        for g in (None, "right_arm", "left_arm", "head"):
            for stop, first in ((np.inf, None), (0.002, None), (np.inf, 7)):
                asked.append((Q, g, stop, first))
    with_it = [pc.excess(Q, base, g, stop, first) for Q, g, stop, first in asked]
    assert cm._bounds is not None and any(e.depth > 0 for e in with_it) and any(e.depth <= 0 for e in with_it)
    saved = cm._bounds
    try:
        cm._bounds = None  # no pre-test: every row queried exactly
        pc.forget()
        without = [pc.excess(Q, base, g, stop, first) for Q, g, stop, first in asked]
    finally:
        cm._bounds = saved
    assert with_it == without
    assert SAFETY > 0
