"""Key poses no free way reaches: another solution of the same symbols, or a nearby
direction, that a free way joins to the key pose before.

The IK (solve.py) chooses each key pose for its symbols alone; the staging and the path
search (paths.py, planner.py) then look for a free way between consecutive key poses.
When the two lie in separate regions of the free space no search can join them: on
``simple_humanoid_classical`` the right shoulder's roll turns the hanging arm only toward
the body, so every raised right arm lies across the torso from the hanging one; on the
SO-101 a key pose with two joints at their limits sits in a pocket of the free space.
That is the key pose's choice, not the path's.

So, after a compile, an arm move the path search left sweeping through the body deeper
than the verifier allows (it would be ``ROB-W007``) gets its *end* key pose chosen
again: the IK's other solutions of the same targets (seeded from the move's start, from
the seed table's entries for the symbols, from quasi-random starts), then the segments'
targets moved to the nearest other directions (up to NEAR_DEG away), each kept only if
it is itself free and holdable. In order of the direction error they add, each is asked
whether a free way joins it to the move's start
(:func:`~laban.backends.planner.connected`); a candidate a free straight segment joins
to one already found unreachable is in that region too and is not asked. The first that
is reached is compiled again in place of the key pose; the compile is kept only when
fewer moves are left unfree (a key pose that collides itself, ROB-W005, moves only
within the robot's ``collision_tilt_deg``). A column it moved off its symbol is
``ROB-W008`` (fidelity status ``blocked``). Everything is bounded by counts (REKEY_ROUNDS compiles, TESTS
searches of TEST_ITERS rounds): a compile repeats bit for bit. A gesture whose moves all
came out free never gets here.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np

from laban.backends.contact import CONTACT_TOL, DEPTH_TOL
from laban.backends.geometry import angle_deg
from laban.backends.kinematics import KEY_POSE_ITERATIONS, KEY_POSE_TOL
from laban.backends.motion import Move, positions
from laban.backends.seeds import DIRECTIONS, VECTORS, ik_starts, nearest_index
from laban.lang.errors import Diagnostic, Severity

__all__ = ["Rekey", "unreached", "choose", "chain", "apply", "improve", "REKEY_ROUNDS"]

REKEY_ROUNDS = 3  # compiles again per gesture at most
TESTS = 8  # connectivity searches per unreached key pose at most
CHAIN = 12  # key poses of one group chosen again for one compile at most
TEST_ITERS = 200  # RRT-connect rounds of one connectivity search
NEAR_DEG = 90.0  # [deg] the other directions a segment's target may move to
RESEEDS = 6  # quasi-random IK starts of the arm
SAME_RAD = 0.05  # [rad] candidates closer than this (each joint) are one
EXTRA_DEG = 0.5  # [deg] a column whose error grew more than this is reported (ROB-W008)
MIN_EXCESS = CONTACT_TOL - DEPTH_TOL  # [m] a sweep beyond the compiler's tolerance by this fails verify


@dataclass(frozen=True)
class Rekey:
    """The key pose ``index`` (of the solved poses) with ``group``'s joints at ``values``
    (the group's joints in model order) instead of the IK's; ``tilted``: the columns it
    moved off their symbol, (column, extra deg)."""

    index: int
    group: str
    values: tuple[float, ...]
    tilted: tuple[tuple[str, float], ...]


def unreached(report: list) -> list:
    """The staging report's arm moves left sweeping through the body deeper than the
    verifier allows (MIN_EXCESS past the compiler's tolerance), in time order. A shallower
    sweep keeps its ROB-W007 and its key poses: no symbol is worth trading for it."""
    out = [r for r in report if r.excess > MIN_EXCESS and r.move.group.endswith("_arm")
           and ((r.left is not None and r.left[0] == "contact") or r.contact_left > 0)]
    return sorted(out, key=lambda r: (r.move.t1, r.move.group))


def _score(report: list) -> int:
    return sum(1 for r in report if r.excess > 0)


def _columns(pose, group: str) -> list[str]:
    side = group.split("_")[0]
    return [c for c in (f"{side}_arm", f"{side}_forearm") if c in pose.targets]


def _errors(kin, q: np.ndarray, targets: dict, cols: list[str]) -> np.ndarray:
    kin.set_q(q)
    return np.array([angle_deg(kin.segment_vector(c), targets[c]) for c in cols])


def _starts(b, pose, group: str, cols: list[str], q_from: np.ndarray) -> list[tuple[dict, np.ndarray, list]]:
    """(targets, seed values of the arm's joints, their model indices) to solve, in order:
    the symbols from the move's start, from the table's entries, from quasi-random starts;
    then each column's target moved to the other directions nearest it."""
    kin, robot = b.kin, b.robot
    tg = {c: pose.targets[c] for c in cols}
    idx = [kin.index[j] for j in robot.groups[group]]
    out = [(tg, q_from, idx)]
    arm = b.table.arms.get(cols[0]) if cols[0].endswith("_arm") else None
    if arm is not None:
        aidx = [kin.index[j] for j in arm.joints]
        u = nearest_index(tg[cols[0]])
        fo = cols[1] if len(cols) > 1 else None
        pair = arm.pair_q.get((u, nearest_index(tg[fo]))) if fo and arm.pair_err is not None else None
        out += [(tg, np.asarray(c, float), aidx) for c in (pair or arm.upper[u])]
        out += [(tg, s[aidx], aidx) for s in ik_starts(kin, arm.joints, RESEEDS)[1:]]
    for c in cols:
        ang = [angle_deg(v, tg[c]) for v in VECTORS]
        for i in sorted(range(len(VECTORS)), key=lambda i: (ang[i], i)):
            if 1e-6 < ang[i] <= NEAR_DEG + 1e-6:
                out.append(({**tg, c: VECTORS[i].copy()}, q_from, idx))
    return out


def _candidates(b, pc, base: dict, pose, group: str, idx: np.ndarray, q_from: np.ndarray,
                row: np.ndarray) -> list[tuple[float, np.ndarray, tuple]]:
    """(extra direction error [deg], the arm's joint values, (column, extra) moved) of the
    free, holdable solutions of :func:`_starts`, distinct, least extra error first."""
    kin = b.kin
    cols = _columns(pose, group)
    if not cols:
        return []
    err0 = _errors(kin, pose.q, pose.targets, cols)
    seen = [pose.q[idx]]
    found = []
    for k, (tg, vals, sidx) in enumerate(_starts(b, pose, group, cols, q_from)):
        seed = row.copy()
        seed[sidx] = np.where(np.isnan(vals), seed[sidx], vals)
        q = kin.solve(seed, tg, posture=seed, iterations=KEY_POSE_ITERATIONS, tol=KEY_POSE_TOL)
        full = row.copy()
        full[idx] = q[idx]
        if any(float(np.max(np.abs(full[idx] - s))) < SAME_RAD for s in seen):
            continue
        seen.append(full[idx].copy())
        if pc.excess(full[None, :], base, group).depth > 0:
            continue
        extra = _errors(kin, full, pose.targets, cols) - err0
        moved = tuple((c, round(float(e), 2)) for c, e in zip(cols, extra) if e > EXTRA_DEG)
        found.append((round(float(np.max(extra)), 6), k, full[idx].copy(), moved))
    found.sort(key=lambda f: (f[0], f[1]))
    return [(e, v, moved) for e, _, v, moved in found]


def _setting(b, sampled, m: Move):
    """(the index of ``m``'s end key pose, the path checker, the start's baseline, the
    body at ``m``'s two ends on the compile's timeline with ``m``'s group at its ends),
    or None (no such key pose, no contact model)."""
    from laban.backends.paths import path_checker_for

    st = sampled.staged
    solved = st.retimed.moves.solved
    k = next((i for i, p in enumerate(solved.poses) if abs(p.time - m.t1) < 1e-9), None)
    pc = path_checker_for(b.robot, b.kin)
    if k is None or pc is None:
        return None
    env = positions(st.moves, solved.q_start, np.array([st.warp(m.t0), st.warp(m.t1)]))
    env[0][m.idx], env[1][m.idx] = m.q0, m.q1
    return k, pc, pc.base(solved.q_start), env


def _reached(pc, base: dict, env: np.ndarray, m: Move, vals: np.ndarray) -> bool:
    """Whether a free way joins ``m``'s start to ``vals`` (the body at the rows ``env``)."""
    from laban.backends.planner import PathSpace, connected

    rows = env.copy()
    rows[1][m.idx] = vals
    mbase = pc.add_baseline(pc.add_baseline(dict(base), rows[0]), rows[1])
    return connected(PathSpace.between(Move(m.group, m.idx, 0.0, 1.0, m.q0.copy(), vals.copy()), rows, pc, mbase),
                     TEST_ITERS)


def choose(b, sampled, m: Move) -> Rekey | None:
    """Another key pose at the end of the arm move ``m`` (of the compile ``sampled``) that
    a free way joins to the move's start (the rest of the body where the timeline has it
    at the move's two ends), the least off its symbols of those tried; or None. Between two
    key poses free themselves (beyond the start's contact) the pose may move up to NEAR_DEG
    off its symbols (the sweep is the path's: nothing else frees it); when one of them
    collides (ROB-W005), only as far as the robot's ``collision_tilt_deg`` lets a key pose
    be freed (a pose the robot cannot take is its own: PR2 `sorry2`'s crossed forearms)."""
    got = _setting(b, sampled, m)
    if got is None:
        return None
    k, pc, base, env = got
    # a key pose that collides itself (ROB-W005) may move as far as its own freeing may (keyposes.py)
    most = NEAR_DEG if pc.excess(env, base, m.group).depth <= 0 else b.robot.collision_tilt_deg
    unreached_at = [m.q1.copy()]
    tests = 0
    poses = sampled.staged.retimed.moves.solved.poses
    for extra, vals, moved in _candidates(b, pc, base, poses[k], m.group, m.idx, m.q0, env[1]):
        if tests >= TESTS or extra > most + EXTRA_DEG:
            break
        if any(_joined(pc, env[1], m, u, vals, base) for u in unreached_at):
            continue  # in a region already found unreachable
        tests += 1
        if _reached(pc, base, env, m, vals):
            return Rekey(k, m.group, tuple(float(x) for x in vals), moved)
        unreached_at.append(vals)
    return None


def chain(b, sampled, m: Move) -> list[Rekey]:
    """:func:`choose` for ``m``, then for each later move of its group that the pose
    chosen leaves unreached (a raised arm held through several key poses), in turn: the
    key poses one compile again tries (at most CHAIN)."""
    later = sorted((x for x in sampled.staged.retimed.moves.moves if x.group == m.group and x.t1 > m.t1 + 1e-9),
                   key=lambda x: x.t1)
    out: list[Rekey] = []
    rk = choose(b, sampled, m)
    while rk is not None and len(out) < CHAIN:
        out.append(rk)
        if not later:
            break
        nxt = replace(later.pop(0), q0=np.array(rk.values))
        got = _setting(b, sampled, nxt)
        if got is None or _reached(got[1], got[2], got[3], nxt, nxt.q1):
            break
        rk = choose(b, sampled, nxt)
    return out


def _joined(pc, row: np.ndarray, m: Move, a: np.ndarray, c: np.ndarray, base: dict) -> bool:
    """Whether the straight segment a -> c of ``m``'s group is free (the body at ``row``)."""
    from laban.backends.planner import PathSpace

    rows = row[None, :].copy()
    sp = PathSpace.between(Move(m.group, m.idx, 0.0, 1.0, a.copy(), c.copy()), rows, pc,
                           pc.add_baseline(pc.add_baseline(dict(base), _with(row, m.idx, a)), _with(row, m.idx, c)))
    return sp.segment_free(a, c)


def _with(row: np.ndarray, idx: np.ndarray, vals: np.ndarray) -> np.ndarray:
    out = row.copy()
    out[idx] = vals
    return out


def apply(b, rk: Rekey, pose, span: Any) -> tuple[Any, list[Diagnostic]]:
    """The solved ``pose`` with ``rk``'s joint values, and ROB-W008 for each column moved."""
    kin, robot = b.kin, b.robot
    q = pose.q.copy()
    idx = [kin.index[j] for j in robot.groups[rk.group]]
    q[idx] = rk.values
    kin.set_q(q)
    achieved = {c: kin.segment_vector(c) for c in pose.achieved}
    tilted = {**pose.tilted, **dict(rk.tilted)}
    diags = []
    for col, extra in rk.tilted:
        sym = pose.arriving.get(col) or next(iter(pose.arriving.values()), None)
        got = DIRECTIONS[nearest_index(kin.segment_vector(col))]
        diags.append(Diagnostic(
            "ROB-W008", Severity.WARNING,
            f"{col} {extra:.1f} deg off its direction in the key pose at {pose.time:.2f} s so that a free way "
            f"reaches it from the key pose before on {robot.name} (none reaches the pose the IK chose); "
            f"it reads as `{got}`", getattr(sym, "span", None) or span,
            extra={"column": col, "extra_deg": extra}))
    return replace(pose, q=q, achieved=achieved, tilted=tilted, freed=pose.freed | {rk.group}), diags


def improve(b, sampled, diags: list[Diagnostic], run: Callable[[Any], tuple[Any, list[Diagnostic]]]):
    """``sampled`` (a compile of ``b``) compiled again with the end key pose of each arm
    move left unfree re-chosen (:func:`choose`; at most REKEY_ROUNDS compiles). A
    re-chosen pose stays when its move came out free and no more moves are left unfree
    than before it (the next move may still need its own); the compile returned is the
    one with the fewest moves left unfree, the first compile on a tie. ``run(backend)``:
    the stages again. Returns (the backend, the compile kept, its diagnostics)."""
    best = cur = (b, sampled, diags)
    tried: set = set()
    for _ in range(REKEY_ROUNDS):
        b, sampled, _d = cur
        rks: list[Rekey] = []
        for r in unreached(sampled.staged.report):
            key = (r.move.group, round(r.move.t1, 9))
            if key not in tried:
                tried.add(key)
                rks = chain(b, sampled, r.move)
                if rks:
                    break
        if not rks:
            break
        b2 = replace(b, rekeyed=(*b.rekeyed, *rks))
        s2, d2 = run(b2)
        freed = all((r.move.group, round(r.move.t1, 9)) != key for r in unreached(s2.staged.report))
        if freed and _score(s2.staged.report) <= _score(sampled.staged.report):
            cur = (b2, s2, d2)
            if _score(s2.staged.report) < _score(best[1].staged.report):
                best = cur
    return best
