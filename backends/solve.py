"""Key poses -> joint configurations: the targets of every key pose, the arm solutions
chosen over the whole gesture, the IK refinement and the freeing of each key pose.

The stages of :mod:`laban.backends.compile` call, in order: :func:`pose_targets` (per key
pose: the segment targets in the torso frame, the torso turn split between the yaw joint
and the head), :func:`plan_arm` (per arm, the table solutions that move the joints least
over the sequence), then :func:`solve_pose` for each key pose in turn: seeded by the
plan and the previous pose, refined with placo, then freed of self-collision and of
efforts the robot cannot hold (keyposes.py). Solving and freeing are one step per key
pose, not two passes: the next key pose is seeded from (and tie-broken to) the pose
that was *kept*.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from laban.backends.geometry import rot_z
from laban.backends.keyposes import FreedPose, free_key_pose
from laban.backends.memo import MemoPerOwner
from laban.backends.motion import np_sum
from laban.backends.kinematics import KEY_POSE_ITERATIONS, KEY_POSE_TOL, UNREACHABLE_FOREARM_WEIGHT, Kinematics
from laban.backends.reach import Reach
from laban.backends.rewrite import split_turn
from laban.backends.robots import Robot
from laban.backends.seeds import DIR_INDEX, DIRECTIONS, VECTORS, SeedTable, angle_deg, nearest_index
from laban.compiler import ir
from laban.lang.directions import Direction
from laban.lang.errors import Diagnostic, Severity

__all__ = ["PoseTargets", "SolvedPose", "pose_targets", "plan_arm", "solve_pose", "FORWARD", "ArmSeed"]

FORWARD = np.array([1.0, 0.0, 0.0])  # the head's target when only a turn moves it
START_EPS = 1e-12  # [s] a key pose at or before this is the start pose
HELD_GROUP_RAD = 1e-3  # [rad] a group whose joints moved more than this was freed off its held values
ARMS = ("right", "left")

ArmSeed = tuple[list[int], np.ndarray]  # (model indices of the arm's joints, their seed values; NaN: keep)


@dataclass
class PoseTargets:
    """What one key pose asks for: segment ``targets`` (unit vectors, torso frame, turns
    applied, held forearms kept reachable), the ``intended`` vectors built from the
    score's *original* directions, the symbols ``arriving`` at it, the torso ``yaw`` joint
    value (None: no yaw joint) and whether the head performs (part of) a torso turn."""

    key_pose: ir.KeyPose
    targets: dict[str, np.ndarray]
    intended: dict[str, np.ndarray]
    arriving: dict[str, ir.TimedSymbol]
    yaw: float | None
    turn_to_head: bool


@dataclass
class SolvedPose:
    """A key pose solved: its time [s of score time], joint values ``q`` (model order),
    targets, intended and ``achieved`` segment vectors, the arriving symbols, the groups
    ``freed`` off their held values to avoid a self-collision, and the columns ``tilted``
    off their symbols ({column: extra deg}, ROB-W008)."""

    time: float
    q: np.ndarray
    targets: dict[str, np.ndarray]
    intended: dict[str, np.ndarray]
    achieved: dict[str, np.ndarray]
    arriving: dict[str, ir.TimedSymbol]
    turn_to_head: bool
    freed: frozenset = frozenset()
    tilted: dict = field(default_factory=dict)


# -- targets ------------------------------------------------------------------------------


def pose_targets(robot: Robot, kin: Kinematics, reach: Reach | None, kp: ir.KeyPose,
                 originals: dict[tuple[str, float], Direction]) -> tuple[PoseTargets, float]:
    """The targets of one key pose, and the degrees of its torso turn clamped away."""
    targets: dict[str, np.ndarray] = {}
    intended: dict[str, np.ndarray] = {}
    arriving: dict[str, ir.TimedSymbol] = {}
    turn_deg = 0.0
    for col, st in kp.targets.items():
        if st.arriving and st.symbol is not None:
            arriving[col] = st.symbol
        if col == "torso":
            if isinstance(st.value, ir.Turn):
                turn_deg = st.value.degrees
            continue
        if col not in kin.segments or st.vector is None:
            continue
        targets[col] = np.asarray(st.vector, float)
        orig = originals.get((col, round(st.symbol.end, 9))) if (st.arriving and st.symbol) else None
        intended[col] = np.asarray(orig.vector(), float) if orig is not None else targets[col]
    if reach is not None and robot.has_rule("nearest_reachable"):
        _reachable_holds(reach, kp, targets)
    turn = split_turn(robot, turn_deg)
    turn_to_head = abs(turn.head_deg) > 1e-9 and "head" in kin.segments
    if turn_to_head:
        base = targets.get("head", FORWARD)
        targets["head"] = rot_z(base, turn.head_deg)
        intended["head"] = rot_z(intended.get("head", base), turn.head_deg)
    return PoseTargets(kp, targets, intended, arriving, turn.yaw, turn_to_head), turn.clamped_deg


def _reachable_holds(reach: Reach, kp: ir.KeyPose, targets: dict[str, np.ndarray]) -> None:
    """A forearm *holding* its direction while the upper arm moves on may be asked for a
    pair the robot cannot reach; hold the nearest reachable forearm direction instead, so
    the forearm does not drag the upper arm off its symbol."""
    for side in ARMS:
        fo, up = f"{side}_forearm", f"{side}_arm"
        st = kp.targets.get(fo)
        if st is None or st.arriving or fo not in targets or up not in targets:
            continue
        if not isinstance(st.value, Direction) or not st.value.is_defined or st.vector is None:
            continue
        if st.symbol is not None and st.symbol.end > kp.time + 1e-9:
            continue  # in progress: an interpolated target
        upper = DIRECTIONS[nearest_index(targets[up])]
        new, f_old, f_new = reach.nearest(fo, st.value, upper)
        if new != st.value and f_old > angle_deg(VECTORS[DIR_INDEX[st.value]], VECTORS[DIR_INDEX[new]]) + f_new:
            targets[fo] = VECTORS[DIR_INDEX[new]].copy()


# -- the arm plan ---------------------------------------------------------------------------


def _arm_layers(table: SeedTable, side: str, targets_seq: list[dict[str, np.ndarray]]) -> list[list[list[float]] | None]:
    """Per key pose, the table's candidate solutions of the arm as lists of floats (new
    lists: the table's are shared), NaN for the joints that keep their value (None: no
    target)."""
    up, fo = f"{side}_arm", f"{side}_forearm"
    arm = table.arms[up]
    layers: list[list[list[float]] | None] = []
    for tg in targets_seq:
        if up not in tg:
            layers.append(None)
            continue
        u = nearest_index(tg[up])
        if fo in tg and arm.pair_err is not None:
            cands = [[float(x) for x in c] for c in (arm.pair_q.get((u, nearest_index(tg[fo]))) or arm.upper[u])]
        else:  # the forearm has no target: it keeps its bend
            cands = [[float(x) for x in c[:2]] + [math.nan] * (len(c) - 2) for c in arm.upper[u]]
        layers.append(cands or None)
    return layers


def plan_arm(kin: Kinematics, table: SeedTable, side: str,
             targets_seq: list[dict[str, np.ndarray]]) -> list[ArmSeed | None]:
    """Choose, for every key pose, one of the table's equally good solutions of the arm
    so that the whole gesture moves the joints least (a Viterbi pass; cost = the time the
    largest joint change needs at its velocity limit). Pitfall 4 of the notes, solved over
    the sequence rather than greedily: Pepper's elbow yaw is free on a straight arm, and a
    greedy choice at the start pose could force a 3 rad swing at the next one.

    Joints marked NaN (the elbow when only the upper arm has a target) keep the value
    they have along the chosen path."""
    arm = table.arms.get(f"{side}_arm")
    if arm is None:
        return [None] * len(targets_seq)
    idx = [kin.index[j] for j in arm.joints]
    vmax = [float(kin.robot.limits[j].velocity) for j in arm.joints]
    layers = _arm_layers(table, side, targets_seq)
    if all(0.0 < w < math.inf for w in vmax):
        path = _viterbi(kin.rest[idx].tolist(), vmax, layers)
    else:  # (a velocity numpy divides by into inf or NaN, where Python raises)
        path = _viterbi_arrays(kin.rest[idx].copy(), np.array(vmax), layers)
    return [None if v is None else (idx, np.array(v, float)) for v in path]


def _viterbi_arrays(rest: np.ndarray, vmax: np.ndarray, layers: list) -> list:
    """plan_arm's pass on numpy arrays, one (candidate, state) pair at a time (what
    :func:`_viterbi` computes on floats)."""
    states: list[tuple[float, np.ndarray, list]] = [(0.0, rest, [])]
    for layer in layers:
        if layer is None:
            states = [(c, v, path + [None]) for c, v, path in states]
            continue
        new_states = []
        for cand in map(np.asarray, layer):
            best = None
            for cost, vals, path in states:
                resolved = np.where(np.isnan(cand), vals, cand)
                total = cost + float(np.max(np.abs(resolved - vals) / vmax))
                if best is None or total < best[0]:
                    best = (total, resolved, path + [resolved])
            new_states.append(best)
        states = new_states
    return min(states, key=lambda s: s[0])[2]


def _viterbi(rest: list[float], vmax: list[float], layers: list[list[list[float]] | None]) -> list[list[float] | None]:
    """plan_arm's pass on Python floats: states carry their resolved joint values (NaN
    filled from the state), a candidate keeps the first state of least total, the path is
    read back from the last layer's first least state. Per element the arithmetic of the
    numpy form it replaced (``where(isnan(c), v, c)``, ``max(abs(r - v) / vmax)``, ``cost +
    that``: IEEE operations, the same floats; tests/test_backends_solve_exact.py)."""
    costs, states = [0.0], [rest]
    back: list[tuple[list[int], list[list[float]]] | None] = []
    for layer in layers:
        if layer is None:
            back.append(None)
            continue
        n_costs, n_states, n_from = [], [], []
        for cand in layer:
            best, best_total, best_r = -1, 0.0, rest
            for s, (cost, vals) in enumerate(zip(costs, states)):
                r = [v if c != c else c for c, v in zip(cand, vals)]
                total = cost + max(abs(x - v) / w for x, v, w in zip(r, vals, vmax))
                if best < 0 or total < best_total:
                    best, best_total, best_r = s, total, r
            n_costs.append(best_total)
            n_states.append(best_r)
            n_from.append(best)
        costs, states = n_costs, n_states
        back.append((n_from, n_states))
    s = min(range(len(costs)), key=costs.__getitem__)
    path: list[list[float] | None] = [None] * len(back)
    for k in range(len(back) - 1, -1, -1):
        step = back[k]
        if step is not None:
            path[k] = step[1][s]
            s = step[0][s]
    return path


# key-pose solutions remembered per kinematic model (a library needs ~1000)
_pose_memo = MemoPerOwner("key poses", 4096)


def _arr_key(a: np.ndarray | None) -> bytes | None:
    return None if a is None else np.ascontiguousarray(a, float).tobytes()


def _pose_key(plan: PoseTargets, seeds: dict[str, ArmSeed | None], q_prev: np.ndarray, hold_idle_arms: bool,
              q_base: np.ndarray | None, start: bool) -> tuple:
    """Everything the IK and the freeing of one key pose read (besides the robot's models)."""
    return (tuple((c, _arr_key(t)) for c, t in plan.targets.items()), plan.yaw, tuple(plan.arriving),
            tuple((s, None if v is None else (tuple(int(i) for i in v[0]), _arr_key(v[1]))) for s, v in seeds.items()),
            _arr_key(q_prev), hold_idle_arms, _arr_key(q_base), start)


# -- one key pose ------------------------------------------------------------------------------


def _seed_head(kin: Kinematics, table: SeedTable, targets: dict[str, np.ndarray],
               q_seed: np.ndarray, q_prev: np.ndarray) -> None:
    if "head" in targets and table.head is not None:
        idx = [kin.index[j] for j in table.head.joints]
        cands = table.head.q[nearest_index(targets["head"])]
        if cands:
            prev = q_prev[idx].tolist()
            # the candidate of least float(np.sum((np.asarray(c) - prev) ** 2)), the first
            # of equals, on floats: the same differences and squares, summed in np.sum's order
            # (motion.np_sum; tests/test_backends_solve_exact.py)
            q_seed[idx] = min(cands, key=lambda c: np_sum([(float(x) - p) * (float(x) - p) for x, p in zip(c, prev)]))


def _forearm_weights(robot: Robot, table: SeedTable, targets: dict[str, np.ndarray]) -> dict[str, float] | None:
    out = {}
    for side in ARMS:
        fo, up = f"{side}_forearm", f"{side}_arm"
        arm = table.arms.get(up)
        if fo in targets and up in targets and arm is not None and arm.pair_err is not None:
            if arm.pair_err[nearest_index(targets[up]), nearest_index(targets[fo]), 1] > robot.reach_threshold_deg:
                out[fo] = UNREACHABLE_FOREARM_WEIGHT
    return out or None


@dataclass
class _IK:
    """The IK solve of one key pose, as :func:`free_key_pose` needs to re-solve it."""

    q: np.ndarray
    fixed: list[str]
    weights: dict[str, float] | None


def _ik(robot: Robot, kin: Kinematics, table: SeedTable, plan: PoseTargets, seeds: dict[str, ArmSeed | None],
        q_prev: np.ndarray, hold_idle_arms: bool) -> _IK:
    """Seed from the arm plan, the head table and the previous pose; refine with placo.
    ``hold_idle_arms``: an arm with no symbol arriving holds where it is."""
    q_seed = q_prev.copy()
    fixed: list[str] = []
    if plan.yaw is not None:
        q_seed[kin.index[robot.torso_yaw_joint]] = plan.yaw
        fixed.append(robot.torso_yaw_joint)
    for seed in seeds.values():
        if seed is not None:
            idx, vals = seed
            q_seed[idx] = np.where(np.isnan(vals), q_prev[idx], vals)
    _seed_head(kin, table, plan.targets, q_seed, q_prev)
    weights = _forearm_weights(robot, table, plan.targets)
    q = kin.solve(q_seed, plan.targets, fixed=fixed, posture=q_prev, iterations=KEY_POSE_ITERATIONS,
                  tol=KEY_POSE_TOL, weights=weights)
    if hold_idle_arms:  # an arm with no symbol arriving holds where it is (its motion does not move it)
        moving = {robot.group_of_column(c) for c in plan.arriving}
        for g in ("right_arm", "left_arm"):
            if g not in moving and robot.groups.get(g):
                gi = [kin.index[j] for j in robot.groups[g]]
                q[gi] = q_prev[gi]
    return _IK(q, fixed, weights)


def _tilt_diagnostics(robot: Robot, kin: Kinematics, plan: PoseTargets, freed: FreedPose, q_first: np.ndarray,
                      start: bool, span: Any) -> list[Diagnostic]:
    """ROB-W008 for each column the freed pose left off its direction."""
    if freed.moved:  # (else nothing to measure at q_first: the model's frames are a function of q alone)
        kin.set_q(q_first)
        untilted = {col: DIRECTIONS[nearest_index(kin.segment_vector(col))] for col in freed.moved}
    kin.set_q(freed.q)  # building the path checker moves the model: measure the pose we keep
    kp, arriving = plan.key_pose, plan.arriving
    out = []
    for col, extra in freed.moved.items():
        st = kp.targets.get(col)
        sym = arriving.get(col) or (st.symbol if st is not None else None) or next(iter(arriving.values()), None)
        where = "the start pose" if start else f"the key pose at {kp.time:.2f} s"
        got = DIRECTIONS[nearest_index(kin.segment_vector(col))]
        reads = "" if got == untilted[col] else f"; it reads as `{got}`, not `{untilted[col]}`"
        out.append(Diagnostic("ROB-W008", Severity.WARNING,
                              f"{col} {extra:.1f} deg off its direction in {where} "
                              f"to {freed.why[col]} on {robot.name}{reads}",
                              getattr(sym, "span", None) or span, extra={"column": col, "extra_deg": round(extra, 2)}))
    return out


def _freed_groups(robot: Robot, kin: Kinematics, q: np.ndarray, q_first: np.ndarray) -> frozenset:
    return frozenset(g for g, js in robot.groups.items()
                     if js and float(np.max(np.abs(q[[kin.index[j] for j in js]] - q_first[[kin.index[j] for j in js]])))
                     > HELD_GROUP_RAD)


def solve_pose(robot: Robot, kin: Kinematics, table: SeedTable, plan: PoseTargets, seeds: dict[str, ArmSeed | None],
               previous: list[SolvedPose], q_prev: np.ndarray, span: Any,
               start_checked: bool | None = None) -> tuple[SolvedPose, list[Diagnostic]]:
    """One key pose: IK, then (when a symbol arrives, or at the start) freed of
    self-collision and of efforts it cannot hold; ROB-W008 for what that tilted.

    The IK and the freeing are remembered per kinematic model, keyed on everything they
    read (:func:`_pose_key`): library gestures repeat key poses from the same previous
    pose, and a hit gives the configurations the solve would give."""
    kp = plan.key_pose
    hold = bool(previous)
    start = not previous and kp.time <= START_EPS
    check = bool(plan.arriving or start)
    # the start pose: its contact tolerated (it is the gesture's baseline), not an effort it
    # cannot hold, and a pose freed of that effort goes no deeper into the body than the
    # written start does (the contact tolerated is the score's, not laban's: PR2
    # `initialize`, its forearms tilted 60 deg inward for the shoulders' effort, started
    # with the grippers 49 mm into each other and swept their fingers through each other
    # leaving it); or, `[collision] start = "checked"`, judged against the rest pose like
    # every key pose (the robot comes from rest). The later poses: against the start's.
    if start_checked is None:
        start_checked = robot.collision_start == "checked"
    start_checked = start and start_checked
    q_base = None if not check or (start and not start_checked) else (
        previous[0].q if previous and previous[0].time <= START_EPS else kin.rest)
    memo = _pose_memo(kin)
    key = _pose_key(plan, seeds, q_prev, hold, q_base, start)
    hit = memo.get(key)
    if hit is None:
        ik = _ik(robot, kin, table, plan, seeds, q_prev, hold_idle_arms=hold)
        fp = None
        if check:
            fp = free_key_pose(robot, kin, table, plan.targets, ik.q, q_prev, ik.fixed, ik.weights,
                               ik.q if q_base is None else q_base)
        memo.put(key, (ik.q.copy(), None if fp is None else FreedPose(fp.q.copy(), dict(fp.moved), dict(fp.why)),
                       fp is not None and fp.q is ik.q))
    else:
        q_ik, fp_memo, same = hit
        ik_q = q_ik.copy()
        fp = None if fp_memo is None else FreedPose(ik_q if same else fp_memo.q.copy(), dict(fp_memo.moved),
                                                    dict(fp_memo.why))
        ik = _IK(ik_q, [], None)
    q, freed, moved, diags = ik.q, frozenset(), {}, []
    if fp is not None:
        q_first = ik.q
        q, moved = fp.q, fp.moved
        if q is not q_first:
            freed = _freed_groups(robot, kin, q, q_first)
        diags = _tilt_diagnostics(robot, kin, plan, fp, q_first, start, span)
    need = {c for c in plan.arriving if c in kin.segments}
    need |= {c.replace("forearm", "arm") for c in plan.arriving if c.endswith("forearm")} & set(kin.segments)
    achieved = {c: kin.segment_vector(c) for c in need}
    pose = SolvedPose(kp.time, q, plan.targets, plan.intended, achieved, plan.arriving, plan.turn_to_head, freed,
                      dict(moved))
    return pose, diags
