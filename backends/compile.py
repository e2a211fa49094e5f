"""``compile_gesture``: a score -> a joint trajectory for one robot.

The stages, each a plain function, in order::

    load score -> rewrite rules (robot description) -> timing -> key poses
      -> targets in the torso frame (turns applied) -> IK per key pose (seeded from the
      robot's table, refined with placo, tie-broken to the previous pose)
      -> moves per joint group -> retime to limits -> sample -> fidelity -> check_limits

A trajectory exceeding a position or velocity limit never leaves this module:
:func:`laban.backends.trajectory.check_limits` runs last and raises.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from laban.backends.kinematics import UNREACHABLE_FOREARM_WEIGHT, Kinematics, kinematics_for
from laban.backends.dynamics import TorqueAwareAccel, TorqueLimit, dynamics_for
from laban.backends.motion import PEAK_ACC, PEAK_VEL, Move, evaluate, sample
from laban.backends.keyposes import free_key_pose
from laban.backends.paths import avoid_collisions
from laban.backends.rewrite import RewriteContext, SymbolRecord, apply_rules
from laban.backends.robots import Robot, get_robot
from laban.backends.seeds import DIRECTIONS, DIR_INDEX, VECTORS, SeedTable, angle_deg, nearest_index, seed_table
from laban.backends.trajectory import Keyframe, Trajectory, assert_within_limits
from laban.compiler import ir
from laban.lang.directions import Direction, geodesic_angle
from laban.lang.errors import Diagnostic, LabanError, Severity

__all__ = ["compile_gesture", "compile_score", "DEFAULT_RATE"]

DEFAULT_RATE = 50.0  # [Hz]
MAX_DURATION = 3600.0  # [s] a gesture longer than an hour is a mistake (and gigabytes of samples)
MAX_KEY_POSES = 20000
MAX_SAMPLES = 1_000_000  # ~130 MB of positions + velocities for 17 joints
WITHIN_FLOOR_DEG = 1.0
_COL_GROUP = {"head": "head", "right_arm": "right_arm", "right_forearm": "right_arm",
              "left_arm": "left_arm", "left_forearm": "left_arm", "torso": "torso"}


# -- input ---------------------------------------------------------------------------------


def load_score(source: Any, *, seed: int = 0) -> ir.Score:
    """A Score, a path to a .lab file, .lab source text, or a library gesture name."""
    if isinstance(source, ir.Score):
        return source
    try:
        from laban.compiler import pipeline
    except ImportError as e:  # the parser pipeline is not installed/built
        raise LabanError(Diagnostic("ROB-E006", Severity.ERROR, f"cannot load scores: {e}")) from None
    if isinstance(source, Path):
        return pipeline.load_score(source, seed=seed)
    if not isinstance(source, str):
        raise LabanError(Diagnostic("ROB-E006", Severity.ERROR,
                                    f"cannot compile a {type(source).__name__}: pass a Score, a path, .lab text or a gesture name"))
    if "{" in source or "\n" in source:
        return pipeline.score_from_source(source, seed=seed)
    if source.endswith(".lab") or os.sep in source or os.path.exists(source):
        return pipeline.load_score(Path(source), seed=seed)
    return pipeline.load_score(source, seed=seed)


def _to_seconds(score: ir.Score) -> ir.TimedScore:
    try:
        from laban.compiler.passes.timing import to_seconds
    except ImportError:
        to_seconds = None
    if to_seconds is not None:
        return to_seconds(score)
    tm = score.timing
    cols = {c: tuple(ir.TimedSymbol(tm.to_seconds(s.start), tm.to_seconds(s.duration), s.value, s.span) for s in syms)
            for c, syms in score.columns.items()}
    return ir.TimedScore(score.name, score.meta, dict(score.initial), cols, score.span)


def _retime(score: ir.Score, target_duration: float) -> ir.Score:
    if target_duration <= 0:
        raise LabanError(Diagnostic("ROB-E007", Severity.ERROR, f"target duration must be > 0 s, got {target_duration}"))
    try:
        from laban.compiler.passes.retime import retime

        return retime(score, target_duration)
    except ImportError:
        pass
    dur = score.timing.to_seconds(score.duration)
    if dur <= 0:
        return score
    k = Fraction(target_duration).limit_denominator(10**6) / Fraction(dur).limit_denominator(10**6)

    def sc(t):
        v = Fraction(t) * k
        return round(v) if score.timing.unit == "ms" else v

    cols = {c: tuple(replace(s, start=sc(s.start), duration=sc(s.duration)) for s in syms)
            for c, syms in score.columns.items()}
    return replace(score, columns=cols)


def _check_size(score: ir.Score, timed: ir.TimedScore, rate: float) -> None:
    dur = timed.duration
    if not math.isfinite(dur) or dur > MAX_DURATION or dur * rate > MAX_SAMPLES:
        raise LabanError(Diagnostic(
            "ROB-E008", Severity.ERROR,
            f"{score.name} lasts {dur:.0f} s ({dur * rate:.3g} samples at {rate:g} Hz); the limits are "
            f"{MAX_DURATION:.0f} s and {MAX_SAMPLES:.0e} samples",
            score.span, hint="check the durations (ms, or beats at the score's tempo)"))


# -- reach queries (used by the nearest_reachable rule and the fidelity report) ------------


class _Reach:
    def __init__(self, robot: Robot, table: SeedTable, kin: Kinematics):
        self.robot, self.table, self.kin = robot, table, kin
        self.thr = robot.reach_threshold_deg
        kin.set_q(kin.rest)
        self.rest_upper = {c: nearest_index(kin.segment_vector(c)) for c in ("right_arm", "left_arm") if c in kin.segments}

    def floors(self, col: str, upper: int | None) -> np.ndarray | None:
        if col == "head":
            return self.table.head.floor if self.table.head else None
        if col in ("right_arm", "left_arm"):
            return self.table.arms[col].upper_floor
        arm = self.table.arms[_COL_GROUP[col]]
        if arm.pair_err is None:
            return None
        u = upper if upper is not None else self.rest_upper[_COL_GROUP[col]]
        return arm.pair_err[u, :, 1]

    def floor(self, col: str, d_index: int, upper: int | None = None) -> float | None:
        f = self.floors(col, upper)
        return None if f is None else float(f[d_index])

    def nearest(self, col: str, d: Direction, upper: Direction | None) -> tuple[Direction, float, float]:
        u = DIR_INDEX[upper] if upper is not None else None
        f = self.floors(col, u)
        if f is None:
            return d, 0.0, 0.0
        i = DIR_INDEX[d]
        if f[i] <= self.thr:
            return d, float(f[i]), float(f[i])
        ok = [j for j in range(len(DIRECTIONS)) if f[j] <= self.thr]
        if not ok:
            return d, float(f[i]), float(f[i])
        j = min(ok, key=lambda j: (round(geodesic_angle(VECTORS[i], VECTORS[j]), 6), f[j]))
        return DIRECTIONS[j], float(f[i]), float(f[j])


# -- key poses -> joint key frames ----------------------------------------------------------


def _rot_z(v: np.ndarray, deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


@dataclass
class _Pose:
    time: float
    q: np.ndarray
    targets: dict[str, np.ndarray]
    intended: dict[str, np.ndarray]  # target vectors built from the *original* directions
    achieved: dict[str, np.ndarray]
    arriving: dict[str, ir.TimedSymbol]
    turn_to_head: bool
    freed: frozenset = frozenset()  # groups re-solved off their held values to avoid a self-collision
    tilted: dict = field(default_factory=dict)  # {column: extra deg} left off the symbol to avoid a self-collision (ROB-W008)


def _split_turn(robot: Robot, kin: Kinematics, deg: float) -> tuple[float | None, float, float]:
    """(yaw joint value or None, degrees left for the head, degrees clamped away)."""
    if robot.torso_yaw_joint is None:
        return None, deg, 0.0
    lim = robot.limits[robot.torso_yaw_joint]
    want = robot.torso_yaw_sign * math.radians(deg)
    got = min(max(want, lim.lower), lim.upper)
    rest_deg = math.degrees((want - got) * robot.torso_yaw_sign)
    if robot.has_rule("torso_turn_to_head"):
        return got, rest_deg, 0.0
    return got, 0.0, rest_deg


def _solve_poses(robot: Robot, kin: Kinematics, table: SeedTable, kps: list[ir.KeyPose],
                 originals: dict[tuple[str, float], Direction], diags: list[Diagnostic],
                 reach: "_Reach | None" = None, span: Any = None) -> list[_Pose]:
    # Pass 1: targets of every key pose (turns applied, held pairs kept reachable).
    plans = []
    clamped_reported = False
    for kp in kps:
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
        yaw, head_deg, clamped = _split_turn(robot, kin, turn_deg)
        if clamped and not clamped_reported and "torso" in kp.targets and kp.targets["torso"].symbol:
            s = kp.targets["torso"].symbol
            diags.append(Diagnostic("ROB-W004", Severity.WARNING,
                                    f"torso `{s.value}` is beyond {robot.torso_yaw_joint}'s range: {clamped:.0f} deg clamped",
                                    s.span))
            clamped_reported = True
        turn_to_head = abs(head_deg) > 1e-9 and "head" in kin.segments
        if turn_to_head:
            base = targets.get("head", np.array([1.0, 0.0, 0.0]))
            targets["head"] = _rot_z(base, head_deg)
            intended["head"] = _rot_z(intended.get("head", base), head_deg)
        plans.append((kp, targets, intended, arriving, yaw, turn_to_head))
    # Pass 2: per arm, the sequence of table solutions that moves the joints least.
    arm_seeds = {side: _plan_arm(kin, table, side, [p[1] for p in plans]) for side in ("right", "left")}
    # Pass 3: refine each key pose with placo, seeded by the plan.
    poses: list[_Pose] = []
    q_prev = kin.rest.copy()
    for k, (kp, targets, intended, arriving, yaw, turn_to_head) in enumerate(plans):
        q_seed = q_prev.copy()
        fixed: list[str] = []
        if yaw is not None:
            q_seed[kin.index[robot.torso_yaw_joint]] = yaw
            fixed.append(robot.torso_yaw_joint)
        for side, seeds in arm_seeds.items():
            if seeds[k] is not None:
                idx, vals = seeds[k]
                q_seed[idx] = np.where(np.isnan(vals), q_prev[idx], vals)
        _seed_head(kin, table, targets, q_seed, q_prev)
        weights = _forearm_weights(robot, table, targets)
        q = kin.solve(q_seed, targets, fixed=fixed, posture=q_prev, iterations=8, tol=1e-5, weights=weights)
        if poses:  # an arm with no symbol arriving holds where it is (its motion does not move it)
            moving = {robot.group_of_column(c) for c in arriving}
            for g in ("right_arm", "left_arm"):
                if g not in moving and robot.groups.get(g):
                    gi = [kin.index[j] for j in robot.groups[g]]
                    q[gi] = q_prev[gi]
        freed: frozenset = frozenset()
        moved: dict[str, float] = {}
        start = not poses and kp.time <= 1e-12
        if arriving or start:
            # the start pose's contact is tolerated (the robot is there when the gesture
            # begins), not an effort it cannot hold
            q_base = q if start else (poses[0].q if poses and poses[0].time <= 1e-12 else kin.rest)
            q_first = q
            freed_pose = free_key_pose(robot, kin, table, targets, q, q_prev, fixed, weights, q_base,
                                       contacts=not start)
            q, moved = freed_pose.q, freed_pose.moved
            if q is not q_first:
                freed = frozenset(g for g, js in robot.groups.items()
                                  if js and float(np.max(np.abs(q[[kin.index[j] for j in js]] - q_first[[kin.index[j] for j in js]]))) > 1e-3)
            kin.set_q(q_first)
            untilted = {col: DIRECTIONS[nearest_index(kin.segment_vector(col))] for col in moved}
            kin.set_q(q)  # building the path checker moves the model: measure the pose we keep
            for col, extra in moved.items():
                st = kp.targets.get(col)
                sym = arriving.get(col) or (st.symbol if st is not None else None) or next(iter(arriving.values()), None)
                where = "the start pose" if start else f"the key pose at {kp.time:.2f} s"
                got = DIRECTIONS[nearest_index(kin.segment_vector(col))]
                reads = "" if got == untilted[col] else f"; it reads as `{got}`, not `{untilted[col]}`"
                diags.append(Diagnostic("ROB-W008", Severity.WARNING,
                                        f"{col} {extra:.1f} deg off its direction in {where} "
                                        f"to {freed_pose.why[col]} on {robot.name}{reads}",
                                        getattr(sym, "span", None) or span, extra={"column": col, "extra_deg": round(extra, 2)}))
        need = {c for c in arriving if c in kin.segments}
        need |= {c.replace("forearm", "arm") for c in arriving if c.endswith("forearm")} & set(kin.segments)
        achieved = {c: kin.segment_vector(c) for c in need}
        poses.append(_Pose(kp.time, q, targets, intended, achieved, arriving, turn_to_head, freed, dict(moved)))
        q_prev = q
    return poses


def _plan_arm(kin: Kinematics, table: SeedTable, side: str,
              targets_seq: list[dict[str, np.ndarray]]) -> list[tuple[list[int], np.ndarray] | None]:
    """Choose, for every key pose, one of the table's equally good solutions of the arm
    so that the whole gesture moves the joints least (a Viterbi pass; cost = the time the
    largest joint change needs at its velocity limit). Pitfall 4 of the notes, solved over
    the sequence rather than greedily: Pepper's elbow yaw is free on a straight arm, and a
    greedy choice at the start pose could force a 3 rad swing at the next one.

    Joints marked NaN (the elbow when only the upper arm has a target) keep the value
    they have along the chosen path."""
    up, fo = f"{side}_arm", f"{side}_forearm"
    arm = table.arms.get(up)
    n = len(targets_seq)
    if arm is None:
        return [None] * n
    idx = [kin.index[j] for j in arm.joints]
    vmax = np.array([kin.robot.limits[j].velocity for j in arm.joints])
    layers: list[list[np.ndarray] | None] = []
    for tg in targets_seq:
        if up not in tg:
            layers.append(None)
            continue
        u = nearest_index(tg[up])
        if fo in tg and arm.pair_err is not None:
            cands = [np.asarray(c, float) for c in (arm.pair_q.get((u, nearest_index(tg[fo]))) or arm.upper[u])]
        else:
            cands = []
            for c in arm.upper[u]:
                c = np.asarray(c, float).copy()
                c[2:] = np.nan  # the forearm has no target: it keeps its bend
                cands.append(c)
        layers.append(cands or None)
    # Viterbi over layers; states carry their resolved joint values (NaN filled on the path).
    start = kin.rest[idx].copy()
    states: list[tuple[float, np.ndarray, list]] = [(0.0, start, [])]
    for layer in layers:
        if layer is None:
            states = [(c, v, path + [None]) for c, v, path in states]
            continue
        new_states = []
        for cand in layer:
            best = None
            for cost, vals, path in states:
                resolved = np.where(np.isnan(cand), vals, cand)
                step = float(np.max(np.abs(resolved - vals) / vmax))
                total = cost + step
                if best is None or total < best[0]:
                    best = (total, resolved, path + [resolved])
            new_states.append(best)
        states = new_states
    _, _, path = min(states, key=lambda s: s[0])
    return [None if v is None else (idx, v) for v in path]


def _seed_head(kin: Kinematics, table: SeedTable, targets: dict[str, np.ndarray],
               q_seed: np.ndarray, q_prev: np.ndarray) -> None:
    if "head" in targets and table.head is not None:
        idx = [kin.index[j] for j in table.head.joints]
        cands = table.head.q[nearest_index(targets["head"])]
        if cands:
            prev = q_prev[idx]
            q_seed[idx] = min(cands, key=lambda c: float(np.sum((np.asarray(c) - prev) ** 2)))


def _forearm_weights(robot: Robot, table: SeedTable, targets: dict[str, np.ndarray]) -> dict[str, float] | None:
    out = {}
    for side in ("right", "left"):
        fo, up = f"{side}_forearm", f"{side}_arm"
        arm = table.arms.get(up)
        if fo in targets and up in targets and arm is not None and arm.pair_err is not None:
            if arm.pair_err[nearest_index(targets[up]), nearest_index(targets[fo]), 1] > robot.reach_threshold_deg:
                out[fo] = UNREACHABLE_FOREARM_WEIGHT
    return out or None


def _reachable_holds(reach: "_Reach", kp: ir.KeyPose, targets: dict[str, np.ndarray]) -> None:
    """A forearm *holding* its direction while the upper arm moves on may be asked for a
    pair the robot cannot reach; hold the nearest reachable forearm direction instead, so
    the forearm does not drag the upper arm off its symbol."""
    for side in ("right", "left"):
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


def _collision_diagnostics(robot: Robot, kin: Kinematics, poses: list[_Pose], diags: list[Diagnostic],
                           q_start: np.ndarray | None = None) -> None:
    """ROB-W005 for key poses whose links touch: on the verifier's collision model (the
    same shapes and tolerated start/rest contact as ``laban verify``) when it is
    available, else on the URDF's primitive shapes (pinocchio)."""
    from laban.backends.paths import DEPTH_TOL, path_checker_for

    pc = path_checker_for(robot, kin)
    if pc is not None:
        base = pc.base(q_start if q_start is not None else kin.rest)

        def touching(q):
            out = []
            for pair, dc in pc.contacts(q):
                if dc - DEPTH_TOL - base.get(pair, 0.0) > 0 and pair not in out:
                    out.append(pair)
            return out
    else:
        from laban.backends.collision import self_collision_for

        sc = self_collision_for(robot, kin.joint_names)
        if not sc.active:
            return

        def touching(q):
            return sc.pairs(q) if sc.collides(q) else []
    for p in poses:
        if not p.arriving:
            continue
        pairs = touching(p.q)
        if not pairs:
            continue
        what = ", ".join(f"{a} touches {b}" for a, b in pairs[:3])
        cause = next((p.arriving[c] for c in ("right_forearm", "left_forearm", "right_arm", "left_arm", "head", "torso")
                      if c in p.arriving), None)
        diags.append(Diagnostic("ROB-W005", Severity.WARNING,
                                f"self-collision in the key pose at {p.time:.2f} s on {robot.name}: {what}",
                                getattr(cause, "span", None), extra={"pairs": len(pairs)}))


# -- key frames -> moves ---------------------------------------------------------------------


def _group_columns(robot: Robot, turn_to_head: bool) -> dict[str, set[str]]:
    g: dict[str, set[str]] = {"head": {"head"}, "right_arm": {"right_arm", "right_forearm"},
                              "left_arm": {"left_arm", "left_forearm"}, "torso": {"torso"}}
    if turn_to_head:
        g["head"].add("torso")
    return g


def _moves(robot: Robot, kin: Kinematics, timed: ir.TimedScore, poses: list[_Pose], q_start: np.ndarray) -> list[Move]:
    any_turn_head = any(p.turn_to_head for p in poses)
    gcols = _group_columns(robot, any_turn_head)
    moves: list[Move] = []
    for g, cols in gcols.items():
        joints = robot.groups.get(g, ())
        if g == "head" and any_turn_head:
            joints = robot.groups.get("head", ())
        if not joints:
            continue
        idx = np.array([kin.index[j] for j in joints])
        syms = sorted((s for c in cols for s in timed.columns.get(c, ())), key=lambda s: s.end)
        t_prev, q_prev = 0.0, q_start[idx]
        for p in poses:
            if p.time <= 1e-12:
                continue
            if not any(c in cols for c in p.arriving) and g not in p.freed:
                continue
            ending = [s for s in syms if t_prev + 1e-9 < s.end <= p.time + 1e-9]
            t0 = max(t_prev, min((s.start for s in ending), default=t_prev))
            t1 = p.time
            if t1 - t0 < 1e-4:  # an instantaneous symbol: give it a sliver the retimer can stretch
                t0 = max(t_prev, t1 - 1e-4)
            cause = next((p.arriving[c] for c in ("right_arm", "left_arm", "head", "right_forearm", "left_forearm", "torso")
                          if c in p.arriving and c in cols), None)
            if cause is None:  # moved only to keep the key pose free of self-collision
                cause = next(iter(p.arriving.values()), None)
            moves.append(Move(g, idx, t0, t1, q_prev.copy(), p.q[idx].copy(), cause))
            t_prev, q_prev = t1, p.q[idx]
    return moves


def _staging_diagnostics(robot: Robot, staged: list, diags: list[Diagnostic]) -> None:
    """ROB-W006: a move staged to avoid self-collision (or a pose on the way the arm cannot
    hold within its effort) took longer; ROB-W007: the motion between two key poses still
    collides or overloads a joint (no staged variant is free)."""
    for m, name, excess, before, after, why, left in staged:
        span = getattr(m.cause, "span", None)
        if name is not None and after > before + 1e-3:
            purpose = (f"to keep {why[1]} within its effort" if why and why[0] == "effort"
                       else "to avoid self-collision")
            diags.append(Diagnostic(
                "ROB-W006", Severity.WARNING,
                f"{m.group} movement staged ({name}) {purpose} on {robot.name}: "
                f"{before:.2f} s -> {after:.2f} s", span, extra={"strategy": name}))
        if excess > 0 and left and left[0] == "effort":
            diags.append(Diagnostic(
                "ROB-W007", Severity.WARNING,
                f"{m.group} movement passes a pose whose gravity takes {left[2] * 100:.0f} % of {left[1]}'s effort "
                f"on {robot.name}" + (f" even staged ({name})" if name else "") + "; no staging keeps it holdable",
                span, extra={"joint": left[1], "effort_share": round(left[2], 3)}))
        elif excess > 0:
            diags.append(Diagnostic(
                "ROB-W007", Severity.WARNING,
                f"{m.group} movement sweeps through the body on {robot.name} (about {excess * 1000 + 4:.0f} mm deep)"
                + (f" even staged ({name})" if name else "")
                + ("; no collision-free staging found" if m.group.endswith("arm") else "; no arm can move aside freely"),
                span, extra={"depth_m": round(excess, 4)}))


# -- fidelity ----------------------------------------------------------------------------------


def _fidelity(robot: Robot, reach: _Reach, records: dict[tuple[str, int], SymbolRecord], score: ir.Score,
              poses: list[_Pose], warp) -> dict:
    by_time = {round(p.time, 9): p for p in poses}
    per = []
    tm = score.timing
    for (col, i), rec in sorted(records.items(), key=lambda kv: (tm.to_seconds(kv[1].symbol.end), kv[0])):
        s = rec.symbol
        if not isinstance(s.value, Direction):
            continue
        t = round(tm.to_seconds(s.end), 9)
        entry: dict[str, Any] = {
            "column": col, "direction": str(s.value), "performed": str(rec.value) if rec.value is not None else None,
            "time": round(warp(t), 6),
            "line": s.span.line if s.span else None, "col": s.span.col if s.span else None,
            "error_deg": None, "floor_deg": None, "status": "ok",
        }
        pose = by_time.get(t)
        if rec.performed_by is not None:  # one_arm: measured on the arm that performs it
            entry["performed_by"] = rec.performed_by
            col = rec.performed_by
        if not s.value.is_defined:
            entry["status"] = "hold"
        elif rec.value is None:
            entry["status"] = "dropped"
            if pose is not None and col.endswith("forearm"):  # the forearm follows the upper arm
                up = col.replace("forearm", "arm")
                if up in pose.achieved:
                    entry["error_deg"] = round(angle_deg(pose.achieved[up], s.value.vector()), 3)
        elif pose is not None and col in pose.achieved:
            asked = rec.value if rec.performed_by is not None and isinstance(rec.value, Direction) else s.value
            want = pose.intended.get(col, np.asarray(asked.vector(), float))
            err = angle_deg(pose.achieved[col], want)
            upper = None
            if col.endswith("forearm"):
                up = col.replace("forearm", "arm")
                upper = nearest_index(pose.targets[up]) if up in pose.targets else None
            floor = reach.floor(col, nearest_index(want), upper)
            entry["error_deg"] = round(err, 3)
            entry["floor_deg"] = None if floor is None else round(floor, 3)
            if floor is not None and floor > robot.reach_threshold_deg:
                entry["status"] = "unreachable"
            elif rec.code in ("ROB-N002", "ROB-N003"):
                entry["status"] = "unreachable"
            elif col in pose.tilted:  # reachable alone, not without the body in the way (ROB-W008)
                entry["status"] = "blocked"
                entry["tilt_deg"] = round(pose.tilted[col], 2)
        per.append(entry)
    ok = [e for e in per if e["status"] == "ok" and e["error_deg"] is not None]
    errs = [e["error_deg"] for e in ok]
    within = sum(1 for e in ok if e["floor_deg"] is None or e["error_deg"] <= e["floor_deg"] + WITHIN_FLOOR_DEG)
    moved = sum(1 for e in per if e.get("performed_by"))
    return {
        "mean_deg": round(float(np.mean(errs)), 3) if errs else 0.0,
        "max_deg": round(float(np.max(errs)), 3) if errs else 0.0,
        "reachable": len(ok),
        "within_floor": within,
        "unreachable": sum(1 for e in per if e["status"] == "unreachable"),
        "blocked": sum(1 for e in per if e["status"] == "blocked"),
        "dropped": sum(1 for e in per if e["status"] == "dropped"),
        "per_symbol": per,
        **({"moved": moved} if moved else {}),  # one_arm: performed by the other arm
    }


# -- the facade --------------------------------------------------------------------------------


def compile_gesture(
    source: Any,
    robot: "str | Path | Robot" = "pepper",
    *,
    rate: float = DEFAULT_RATE,
    seed: int = 0,
    target_duration: float | None = None,
) -> Trajectory:
    """Compile a gesture for a robot.

    ``source``: an ``ir.Score``, a path to a ``.lab`` file, ``.lab`` text, or the name of a
    bundled library gesture. ``robot``: a bundled robot name, a ``robot.toml`` path or a
    Robot. ``rate`` [Hz]: sampling rate of the output. ``seed``: seed of the score's
    variation blocks. ``target_duration`` [s]: stretch/compress the score first.

    Raises LabanError on bad input; never returns a trajectory outside the robot's
    position or velocity limits."""
    if not (isinstance(rate, (int, float)) and 1.0 <= rate <= 2000.0):
        raise LabanError(Diagnostic("ROB-E007", Severity.ERROR, f"rate must be between 1 and 2000 Hz, got {rate}"))
    rob = get_robot(robot)
    score = load_score(source, seed=seed)
    if target_duration is not None:
        score = _retime(score, float(target_duration))
    return compile_score(score, rob, rate=float(rate))


def _accel_limits(robot: Robot, kin: Kinematics, moves: list[Move], q_start: np.ndarray) -> TorqueAwareAccel:
    """The retimer's acceleration limits: the description's, lowered per move where the
    actuators' torque beyond gravity cannot accelerate the inertia it carries
    (backends.dynamics). The rest of the body is where the score has it at the move's
    times (positions at score time do not depend on the retiming)."""
    base = np.array([robot.limits[j].acceleration for j in kin.joint_names])
    unwarped = [replace(m, w0=m.t0, w1=m.t1) for m in moves]
    end = max((m.t1 for m in moves), default=0.0)
    step = max(0.01, end / 4000)  # [s] of score time; one vectorized evaluation
    grid, _ = evaluate(unwarped, q_start, np.arange(int(end / step) + 2) * step)
    last = len(grid) - 1

    def body_at(t: float) -> np.ndarray:
        return grid[min(max(int(round(t / step)), 0), last)]

    return TorqueAwareAccel(dynamics_for(robot, kin.joint_names), base, body_at)


def _torque_limit(m: Move, vmax: np.ndarray, amax: TorqueAwareAccel) -> TorqueLimit | None:
    """The torque limit that set a slowed move's duration, if it did (not a velocity)."""
    tl = amax.limit(m)
    if tl is None:
        return None
    dq = np.abs(m.q1 - m.q0)
    other = np.maximum(PEAK_VEL * dq / vmax[m.idx], np.sqrt(PEAK_ACC * dq / amax.base[m.idx]))
    return tl if tl.duration > float(np.max(other)) else None


def compile_score(score: ir.Score, robot: Robot, *, rate: float = DEFAULT_RATE) -> Trajectory:
    """The backend proper, on a flat IR score."""
    table = seed_table(robot)
    kin = kinematics_for(robot)
    reach = _Reach(robot, table, kin)
    ctx = RewriteContext(robot, reach)
    for col, syms in score.columns.items():
        for i, s in enumerate(syms):
            ctx.records[(col, i)] = SymbolRecord(col, s, s.value, None)
    rewritten = apply_rules(score, ctx)
    for col in rewritten.columns:
        if col not in ir.COLUMNS:
            ctx.note("ROB-N006", Severity.NOTE, f"column {col!r} is not performed by robots", None)
    timed = _to_seconds(rewritten)
    _check_size(score, timed, rate)
    kps = ir.key_poses(timed)
    if len(kps) > MAX_KEY_POSES:
        raise LabanError(Diagnostic("ROB-E008", Severity.ERROR,
                                    f"{score.name}: {len(kps)} key poses; the limit is {MAX_KEY_POSES}", score.span))
    tm = score.timing
    originals = {(col, round(tm.to_seconds(r.symbol.end), 9)): r.symbol.value for (col, _), r in ctx.records.items()
                 if isinstance(r.symbol.value, Direction) and r.symbol.value.is_defined}
    diags = ctx.diagnostics
    poses = _solve_poses(robot, kin, table, kps, originals, diags, reach, span=score.span)
    q_start = poses[0].q if poses and poses[0].time <= 1e-12 else kin.rest.copy()
    _collision_diagnostics(robot, kin, poses, diags, q_start)
    moves = _moves(robot, kin, timed, poses, q_start)
    end = max([timed.duration, score.timing.to_seconds(score.duration)] + [p.time for p in poses])  # dropped columns keep their time
    vmax = np.array([robot.limits[j].velocity for j in kin.joint_names])
    amax = _accel_limits(robot, kin, moves, q_start)
    moves, warp, new_end, staged = avoid_collisions(robot, kin, moves, q_start, end, vmax, amax)
    _staging_diagnostics(robot, staged, diags)
    reported_stages = set()
    for m in moves:
        if m.slowed_from is not None and m.limit_joint is not None:
            s = m.cause
            if m.staged is not None:  # one warning per staged movement (its first slowed stage)
                key = (m.group, id(s))
                if key in reported_stages:
                    continue
                reported_stages.add(key)
            tl = _torque_limit(m, vmax, amax)
            if tl is not None:  # the acceleration the joint's torque left after gravity allows
                j = kin.joint_names[tl.joint]
                why = (f"{j}'s torque ({tl.effort:.3g} N m, {tl.gravity:.1f} N m of it holding against "
                       f"gravity)")
            else:
                j = kin.joint_names[m.limit_joint]
                why = f"{j}'s limits ({robot.limits[j].velocity:.2f} rad/s, {robot.limits[j].acceleration:.0f} rad/s^2)"
            diags.append(Diagnostic(
                "ROB-W002", Severity.WARNING,
                f"{m.group} movement{' stage' if m.staged else ''} slowed from {m.slowed_from:.2f} s to "
                f"{m.w1 - m.w0:.2f} s to respect {why}",
                getattr(s, "span", None), extra={"joint": j}))
    if new_end > MAX_DURATION * 4 or new_end * rate > 4 * MAX_SAMPLES:  # slowing down may stretch a score
        raise LabanError(Diagnostic("ROB-E008", Severity.ERROR,
                                    f"{score.name}: {new_end:.0f} s after slowing down for {robot.name}'s limits",
                                    score.span))
    times, Q, V = sample(moves, q_start, new_end, rate)
    out_idx = [kin.index[j] for j in robot.joints]
    keyframes = []
    # Key frame positions are the trajectory's own values at those times: a group that
    # does not move at a key pose shows where it holds, not a re-solved equivalent.
    kf_times = np.array([warp(p.time) for p in poses])
    kf_q, _ = evaluate(moves, q_start, kf_times)
    for p, t_kf, q_kf in zip(poses, kf_times, kf_q):
        syms = tuple({"column": c, "value": str(s.value), "line": s.span.line if s.span else None,
                      "col": s.span.col if s.span else None} for c, s in p.arriving.items())
        keyframes.append(Keyframe(float(t_kf), tuple(float(x) for x in q_kf[out_idx]), syms))
    if not keyframes or keyframes[0].time > 1e-12:
        keyframes.insert(0, Keyframe(0.0, tuple(float(x) for x in q_start[out_idx]), ()))
    fidelity = _fidelity(robot, reach, ctx.records, score, poses, warp)
    traj = Trajectory(
        robot=robot.name, gesture=score.name, joints=list(robot.joints), times=times.tolist(),
        positions=Q[:, out_idx].tolist(), velocities=V[:, out_idx].tolist(), keyframes=keyframes,
        diagnostics=list(diags), fidelity=fidelity, rate=rate,
    )
    assert_within_limits(traj, robot)
    return traj
