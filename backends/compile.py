"""``compile_gesture``: a score -> a joint trajectory for one robot.

The backend is :data:`STAGES`, an ordered tuple of stages, as the front end is
``compiler.pipeline.STRUCTURAL_PASSES``. Each stage is a function
``(Backend, value) -> (value, diagnostics)`` from one typed value to the next::

    Score --rewrite--> Rewritten --time--> Timed --targets--> Targeted
      --solve key poses--> Solved --check key poses--> Solved --moves--> Moves
      --retime--> Retimed --stage paths--> Staged --sample--> Sampled --report--> Trajectory

- rewrite: the robot's rewrite rules (robot description), a record per symbol;
- time: score time -> seconds, the key poses, the size limits;
- targets: per key pose, the segment targets in the torso frame (turns applied);
- solve key poses: per arm the table solutions that move least (Viterbi), then per key
  pose the IK (seeded by that plan, refined with placo, tie-broken to the previous pose)
  and the freeing of the pose from self-collision and unholdable efforts (one step per
  key pose: the next one is seeded from the pose kept), ROB-W008;
- check key poses: ROB-W005 for key poses whose links still touch;
- moves: per joint group, one minimum-jerk move per key pose it takes part in;
- retime: the velocity limits and the torque-aware acceleration limits;
- stage paths: moves that sweep through the body replaced by staged ones, the timeline
  retimed to the limits (ROB-W006, W007, W002);
- sample: positions and velocities at the rate, key frames;
- report: the fidelity report and the trajectory.

A trajectory exceeding a position or velocity limit never leaves this module:
:func:`laban.backends.trajectory.assert_within_limits` runs after the last stage and raises.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np

from laban.backends.contact import DEPTH_TOL, contact_model_for, excess
from laban.backends.dynamics import TorqueAwareAccel, TorqueLimit, dynamics_for
from laban.backends.kinematics import Kinematics, kinematics_for
from laban.backends.motion import PEAK_ACC, PEAK_VEL, Move, positions, sample
from laban.backends.paths import StagingReport, avoid_collisions
from laban.backends import rekey
from laban.backends.reach import Reach, reach_for
from laban.backends.rewrite import RewriteContext, SymbolRecord, apply_rules
from laban.backends.robots import Robot, get_robot
from laban.backends.seeds import SeedTable, seed_table
from laban.backends.solve import START_EPS, PoseTargets, SolvedPose, plan_arm, pose_targets, solve_pose
from laban.backends.trajectory import Keyframe, Trajectory, assert_within_limits
from laban.backends.fidelity import WITHIN_FLOOR_DEG, fidelity_report
from laban.compiler import ir
from laban.compiler.passes.retime import retime
from laban.compiler.passes.timing import to_seconds
from laban.lang.directions import Direction
from laban.lang.errors import Diagnostic, LabanError, Severity

__all__ = ["compile_gesture", "compile_score", "load_score", "DEFAULT_RATE", "STAGES", "Backend", "run_stages",
           "Rewritten", "Timed", "Targeted", "Solved", "Moves", "Retimed", "Staged", "Sampled", "WITHIN_FLOOR_DEG"]

DEFAULT_RATE = 50.0  # [Hz]
MIN_RATE, MAX_RATE = 1.0, 2000.0  # [Hz] accepted sampling rates
MAX_DURATION = 3600.0  # [s] a gesture longer than an hour is a mistake (and gigabytes of samples)
MAX_KEY_POSES = 20000
MAX_SAMPLES = 1_000_000  # ~130 MB of positions + velocities for 17 joints
SLOWED_STRETCH = 4  # slowing down for the limits may stretch a score up to this many times the limits above
INSTANT_S = 1e-4  # [s] an instantaneous symbol gets this sliver the retimer can stretch
ACCEL_GRID_STEPS = 4000  # score-time samples of the body for the torque-aware limits ...
ACCEL_GRID_MIN_S = 0.01  # [s] ... at most this fine
REPORTED_CONTACT_PAIRS = 3  # link pairs named in a ROB-W005 message
MM_PER_M = 1000.0
W007_DEPTH_MM = DEPTH_TOL * 1000  # the contact depth reported by ROB-W007 adds back the compiler's tolerance
# Which arriving symbol a diagnostic points at, first match: the key-pose check names the
# distal segments first, the moves their group's own columns first.
_CONTACT_CAUSE = ("right_forearm", "left_forearm", "right_arm", "left_arm", "head", "torso")
_MOVE_CAUSE = ("right_arm", "left_arm", "head", "right_forearm", "left_forearm", "torso")


# -- input ---------------------------------------------------------------------------------


def load_score(source: Any, *, seed: int = 0) -> ir.Score:
    """A Score, a path to a .lab file, .lab source text, or a library gesture name."""
    from laban.compiler import pipeline

    if isinstance(source, ir.Score):
        return source
    if isinstance(source, Path):
        return pipeline.load_score(source, seed=seed)
    if not isinstance(source, str):
        raise LabanError(Diagnostic("ROB-E006", Severity.ERROR,
                                    f"cannot compile a {type(source).__name__}: pass a Score, a path, .lab text or a gesture name"))
    if "{" in source or "\n" in source:
        return pipeline.score_from_source(source, seed=seed)
    return pipeline.load_score(source, seed=seed)  # a path or a library name: pipeline.read_source decides


def _retime(score: ir.Score, target_duration: float) -> ir.Score:
    """``score`` stretched to ``target_duration`` [s] (compiler.passes.retime: a beat
    score changes tempo, a millisecond score scales its symbol boundaries)."""
    if target_duration <= 0:
        raise LabanError(Diagnostic("ROB-E007", Severity.ERROR, f"target duration must be > 0 s, got {target_duration}"))
    return retime(score, target_duration)


# -- the stages' values ----------------------------------------------------------------------


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False  # shared by every compile for the robot: a write would be a bug
    return a


@dataclass(frozen=True)
class RobotArrays:
    """What the stages read of the robot as index and limit arrays, made once per robot
    and model (:meth:`Backend.of`) instead of once per compile; read-only."""

    vmax: np.ndarray
    """[rad/s] the description's velocity limits, model order."""
    amax: np.ndarray
    """[rad/s^2] the description's acceleration limits, model order."""
    out_idx: np.ndarray
    """The model index of each output joint (``robot.joints`` order)."""
    groups: dict[str, np.ndarray]
    """The model indices of each joint group's joints (groups with joints)."""

    @classmethod
    def of(cls, robot: Robot, kin: Kinematics) -> "RobotArrays":
        names = kin.joint_names
        return cls(_read_only(np.array([robot.limits[j].velocity for j in names])),
                   _read_only(np.array([robot.limits[j].acceleration for j in names])),
                   _read_only(np.array([kin.index[j] for j in robot.joints], dtype=int)),
                   {g: _read_only(np.array([kin.index[j] for j in joints])) for g, joints in robot.groups.items() if joints})


_ARRAYS: dict[tuple[int, int], tuple[Robot, Kinematics, RobotArrays]] = {}


def _robot_arrays(robot: Robot, kin: Kinematics) -> RobotArrays:
    key = (id(robot), id(kin))
    hit = _ARRAYS.get(key)
    if hit is None or hit[0] is not robot or hit[1] is not kin:
        hit = (robot, kin, RobotArrays.of(robot, kin))
        _ARRAYS[key] = hit  # holding the objects keeps their ids unique
    return hit[2]


@dataclass(frozen=True)
class Backend:
    """What every stage of one compile reads: the robot, its kinematic model, seed table
    and reach queries, and the output rate [Hz]."""

    robot: Robot
    kin: Kinematics
    table: SeedTable
    reach: Reach
    rate: float
    start_checked: bool | None = None
    """The start pose freed of contact beyond the rest pose's (True) or its contact the
    gesture's baseline (False); None: as the robot's ``[collision] start`` says, ``auto``
    read as tolerated (:func:`compile_score` applies the rule, startpose.py)."""
    rekeyed: tuple = ()
    """Key poses chosen again so that a free way reaches them (rekey.Rekey; rekey.py)."""
    arrays: RobotArrays | None = None
    """The robot's index and limit arrays (None: made from ``robot`` and ``kin``)."""

    def __post_init__(self) -> None:
        if self.arrays is None:
            object.__setattr__(self, "arrays", _robot_arrays(self.robot, self.kin))

    @classmethod
    def of(cls, robot: Robot, rate: float = DEFAULT_RATE) -> "Backend":
        table = seed_table(robot)
        kin = kinematics_for(robot)
        return cls(robot, kin, table, reach_for(robot, table, kin), rate, arrays=_robot_arrays(robot, kin))


@dataclass(frozen=True)
class Rewritten:
    """The score as written, the score the robot performs, and per symbol of the score
    as written (column, index) what the rules made of it."""

    score: ir.Score
    performed: ir.Score
    records: dict[tuple[str, int], SymbolRecord]


@dataclass(frozen=True)
class Timed:
    """The performed score in seconds, its key poses, and the original direction of
    every symbol by (column, end time [s])."""

    rewritten: Rewritten
    timed: ir.TimedScore
    key_poses: list[ir.KeyPose]
    originals: dict[tuple[str, float], Direction]


@dataclass(frozen=True)
class Targeted:
    timed: Timed
    plans: list[PoseTargets]


@dataclass(frozen=True)
class Solved:
    """The key poses solved, and the configuration the gesture starts from."""

    timed: Timed
    poses: list[SolvedPose]
    q_start: np.ndarray


@dataclass(frozen=True)
class Moves:
    """Per joint group, the moves between key poses (score time), and the end [s]."""

    solved: Solved
    moves: list[Move]
    end: float


@dataclass(frozen=True)
class Retimed:
    """The moves with the retimer's limits: velocity [rad/s] and acceleration."""

    moves: Moves
    vmax: np.ndarray
    amax: TorqueAwareAccel


@dataclass(frozen=True)
class Staged:
    """The final moves (staged where they collided), the time warp score -> trajectory
    time, the trajectory's end [s] and the staging report."""

    retimed: Retimed
    moves: list[Move]
    warp: Callable[[float], float]
    end: float
    report: list[StagingReport]


@dataclass(frozen=True)
class Sampled:
    staged: Staged
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    keyframes: list[Keyframe]


Stage = Callable[[Backend, Any], "tuple[Any, list[Diagnostic]]"]


# -- rewrite, time, targets --------------------------------------------------------------------


def rewrite_stage(b: Backend, score: ir.Score) -> tuple[Rewritten, list[Diagnostic]]:
    """The robot's rewrite rules; ROB-N006 for columns robots do not perform."""
    ctx = RewriteContext(b.robot, b.reach)
    for col, syms in score.columns.items():
        for i, s in enumerate(syms):
            ctx.records[(col, i)] = SymbolRecord(col, s, s.value, None)
    performed = apply_rules(score, ctx)
    for col in performed.columns:
        if col not in ir.COLUMNS:
            ctx.note("ROB-N006", Severity.NOTE, f"column {col!r} is not performed by robots", None)
    return Rewritten(score, performed, ctx.records), ctx.diagnostics


def _check_size(score: ir.Score, timed: ir.TimedScore, rate: float) -> None:
    dur = timed.duration
    if not math.isfinite(dur) or dur > MAX_DURATION or dur * rate > MAX_SAMPLES:
        raise LabanError(Diagnostic(
            "ROB-E008", Severity.ERROR,
            f"{score.name} lasts {dur:.0f} s ({dur * rate:.3g} samples at {rate:g} Hz); the limits are "
            f"{MAX_DURATION:.0f} s and {MAX_SAMPLES:.0e} samples",
            score.span, hint="check the durations (ms, or beats at the score's tempo)"))


def time_stage(b: Backend, rw: Rewritten) -> tuple[Timed, list[Diagnostic]]:
    """Seconds and key poses; raises ROB-E008 beyond the size limits."""
    score = rw.score
    timed = to_seconds(rw.performed)
    _check_size(score, timed, b.rate)
    kps = ir.key_poses(timed)
    if len(kps) > MAX_KEY_POSES:
        raise LabanError(Diagnostic("ROB-E008", Severity.ERROR,
                                    f"{score.name}: {len(kps)} key poses; the limit is {MAX_KEY_POSES}", score.span))
    tm = score.timing
    originals = {(col, round(tm.to_seconds(r.symbol.end), 9)): r.symbol.value for (col, _), r in rw.records.items()
                 if isinstance(r.symbol.value, Direction) and r.symbol.value.is_defined}
    return Timed(rw, timed, kps, originals), []


def targets_stage(b: Backend, t: Timed) -> tuple[Targeted, list[Diagnostic]]:
    """Per key pose, its targets; ROB-W004 (once) for a torso turn beyond the yaw range."""
    robot, diags, plans = b.robot, [], []
    for kp in t.key_poses:
        plan, clamped = pose_targets(robot, b.kin, b.reach, kp, t.originals)
        if clamped and not diags and "torso" in kp.targets and kp.targets["torso"].symbol:
            s = kp.targets["torso"].symbol
            diags.append(Diagnostic("ROB-W004", Severity.WARNING,
                                    f"torso `{s.value}` is beyond {robot.torso_yaw_joint}'s range: {clamped:.0f} deg clamped",
                                    s.span))
        plans.append(plan)
    return Targeted(t, plans), diags


# -- key poses ---------------------------------------------------------------------------------


def solve_stage(b: Backend, tg: Targeted) -> tuple[Solved, list[Diagnostic]]:
    """The arm plans over the gesture, then each key pose solved and freed in turn."""
    robot, kin = b.robot, b.kin
    arm_seeds = {side: plan_arm(kin, b.table, side, [p.targets for p in tg.plans]) for side in ("right", "left")}
    poses: list[SolvedPose] = []
    diags: list[Diagnostic] = []
    q_prev = kin.rest.copy()
    span = tg.timed.rewritten.score.span
    checked = b.start_checked if b.start_checked is not None else robot.collision_start == "checked"
    for k, plan in enumerate(tg.plans):
        seeds = {side: s[k] for side, s in arm_seeds.items()}
        pose, d = solve_pose(robot, kin, b.table, plan, seeds, poses, q_prev, span, start_checked=checked)
        for rk in b.rekeyed:
            if rk.index == k:
                pose, more = rekey.apply(b, rk, pose, span)
                d = d + more
        poses.append(pose)
        diags += d
        q_prev = pose.q
    q_start = poses[0].q if poses and poses[0].time <= START_EPS else kin.rest.copy()
    return Solved(tg.timed, poses, q_start), diags


def _touching(b: Backend, q_start: np.ndarray) -> Callable[[np.ndarray], list] | None:
    """The key-pose contact query of the one contact model (contact.py: the verifier's
    shapes, the start's and the rest pose's contact tolerated, DEPTH_TOL); asked through
    the path checker when the robot has one (it remembers answers). None when the model
    has no shapes."""
    from laban.backends.paths import path_checker_for

    query: Any = path_checker_for(b.robot, b.kin)
    if query is None:
        query = contact_model_for(b.robot, b.kin.joint_names)
        if not query.active:
            return None
    base = query.base(q_start)

    def touching(q: np.ndarray) -> list:
        out = []
        for pair, dc in query.contacts(q):
            if excess(dc, pair, base, DEPTH_TOL) > 0 and pair not in out:
                out.append(pair)
        return out

    return touching


def check_key_poses_stage(b: Backend, s: Solved) -> tuple[Solved, list[Diagnostic]]:
    """ROB-W005 for each key pose (with a symbol arriving) whose links touch."""
    touching = _touching(b, s.q_start)
    diags: list[Diagnostic] = []
    for p in s.poses if touching is not None else ():
        if not p.arriving:
            continue
        pairs = touching(p.q)
        if not pairs:
            continue
        what = ", ".join(f"{a} touches {b_}" for a, b_ in pairs[:REPORTED_CONTACT_PAIRS])
        cause = next((p.arriving[c] for c in _CONTACT_CAUSE if c in p.arriving), None)
        diags.append(Diagnostic("ROB-W005", Severity.WARNING,
                                f"self-collision in the key pose at {p.time:.2f} s on {b.robot.name}: {what}",
                                getattr(cause, "span", None), extra={"pairs": len(pairs)}))
    return s, diags


# -- moves, timing, paths --------------------------------------------------------------------------


def _group_moves(g: str, idx: np.ndarray, cols: tuple[str, ...], timed: ir.TimedScore, poses: list[SolvedPose],
                 q_start: np.ndarray) -> list[Move]:
    """Group ``g``'s moves: one to each key pose where one of its columns' symbols
    arrives (or where it was freed), from the start of the earliest of those symbols."""
    syms = sorted((s for c in cols for s in timed.columns.get(c, ())), key=lambda s: s.end)
    ends = [s.end for s in syms]  # increasing: the symbols ending in (a, b] are syms[bisect(a):bisect(b)]
    moves: list[Move] = []
    t_prev, q_prev = 0.0, q_start[idx]
    for p in poses:
        if p.time <= START_EPS:
            continue
        if not any(c in cols for c in p.arriving) and g not in p.freed:
            continue
        ending = syms[bisect_right(ends, t_prev + 1e-9):bisect_right(ends, p.time + 1e-9)]
        t0 = max(t_prev, min((s.start for s in ending), default=t_prev))
        t1 = p.time
        if t1 - t0 < INSTANT_S:  # an instantaneous symbol: give it a sliver the retimer can stretch
            t0 = max(t_prev, t1 - INSTANT_S)
        cause = next((p.arriving[c] for c in _MOVE_CAUSE if c in p.arriving and c in cols), None)
        if cause is None:  # moved only to keep the key pose free of self-collision
            cause = next(iter(p.arriving.values()), None)
        moves.append(Move(g, idx, t0, t1, q_prev.copy(), p.q[idx].copy(), cause))
        t_prev, q_prev = t1, p.q[idx]
    return moves


def moves_stage(b: Backend, s: Solved) -> tuple[Moves, list[Diagnostic]]:
    """Per joint group (the head's also driven by the torso column when it performs a turn)."""
    any_turn_head = any(p.turn_to_head for p in s.poses)
    moves: list[Move] = []
    for g, cols in ir.GROUP_COLUMNS.items():
        if g == "head" and any_turn_head:
            cols = (*cols, "torso")
        idx = b.arrays.groups.get(g)
        if idx is None:  # (no joints)
            continue
        moves += _group_moves(g, idx, cols, s.timed.timed, s.poses, s.q_start)
    score = s.timed.rewritten.score
    # dropped columns keep their time
    end = max([s.timed.timed.duration, score.timing.to_seconds(score.duration)] + [p.time for p in s.poses])
    return Moves(s, moves, end), []


_MOVE_FIELDS = tuple(f.name for f in fields(Move))


def _unwarped(m: Move) -> Move:
    """``replace(m, w0=m.t0, w1=m.t1)`` for a fifth of dataclasses.replace's cost: a new
    Move of the same fields (Move has no __post_init__; motion's caches in a move's
    ``__dict__`` are not copied, as replace would not)."""
    u = object.__new__(Move)
    d = m.__dict__
    u.__dict__.update({f: d[f] for f in _MOVE_FIELDS})
    u.w0, u.w1 = m.t0, m.t1
    return u


def _accel_limits(robot: Robot, kin: Kinematics, moves: list[Move], q_start: np.ndarray,
                  base: np.ndarray | None = None) -> TorqueAwareAccel:
    """The retimer's acceleration limits: the description's (``base``, model order),
    lowered per move where the actuators' torque beyond gravity cannot accelerate the
    inertia it carries (backends.dynamics). The rest of the body is where the score has it
    at the move's times (positions at score time do not depend on the retiming)."""
    if base is None:
        base = np.array([robot.limits[j].acceleration for j in kin.joint_names])
    unwarped = [_unwarped(m) for m in moves]
    end = max((m.t1 for m in moves), default=0.0)
    step = max(ACCEL_GRID_MIN_S, end / ACCEL_GRID_STEPS)  # [s] of score time; one vectorized evaluation
    grid = positions(unwarped, q_start, np.arange(int(end / step) + 2) * step)
    last = len(grid) - 1

    def body_at(t: float) -> np.ndarray:
        return grid[min(max(int(round(t / step)), 0), last)]

    def bodies_at(ts: np.ndarray) -> np.ndarray:  # = body_at of each (rint rounds half to even, as round)
        k = np.rint(ts / step).astype(int)
        return grid[np.minimum(np.maximum(k, 0, out=k), last, out=k)]  # = np.clip, without its wrappers

    return TorqueAwareAccel(dynamics_for(robot, kin.joint_names), base, body_at, bodies_at=bodies_at)


def retime_stage(b: Backend, mv: Moves) -> tuple[Retimed, list[Diagnostic]]:
    ra = b.arrays
    return Retimed(mv, ra.vmax, _accel_limits(b.robot, b.kin, mv.moves, mv.solved.q_start, ra.amax)), []


def _staging_diagnostics(robot: Robot, report: list[StagingReport]) -> list[Diagnostic]:
    """ROB-W006: a move staged to avoid self-collision (or a pose on the way the arm cannot
    hold within its effort) took longer; ROB-W007: the motion between two key poses still
    collides or overloads a joint (no staged variant is free)."""
    diags = []
    for r in report:
        m, name, why, left = r.move, r.strategy, r.why, r.left
        span = getattr(m.cause, "span", None)
        if name is not None and r.after > r.before + 1e-3:
            purpose = (f"to keep {why[1]} within its effort" if why and why[0] == "effort"
                       else "to avoid self-collision")
            diags.append(Diagnostic(
                "ROB-W006", Severity.WARNING,
                f"{m.group} movement staged ({name}) {purpose} on {robot.name}: "
                f"{r.before:.2f} s -> {r.after:.2f} s", span, extra={"strategy": name}))
        if r.excess > 0 and left and left[0] == "effort":
            diags.append(Diagnostic(
                "ROB-W007", Severity.WARNING,
                f"{m.group} movement passes a pose whose gravity takes {left[2] * 100:.0f} % of {left[1]}'s effort "
                f"on {robot.name}" + (f" even staged ({name})" if name else "") + "; no staging keeps it holdable"
                + ("; the joint-space path search found no holdable way either" if r.searched else ""),
                span, extra={"joint": left[1], "effort_share": round(left[2], 3)}))
        depth = r.contact_left if left and left[0] == "effort" else r.excess  # an overload may hide a sweep
        if r.excess > 0 and depth > 0:
            diags.append(Diagnostic(
                "ROB-W007", Severity.WARNING,
                f"{m.group} movement sweeps through the body on {robot.name} "
                f"(about {depth * MM_PER_M + W007_DEPTH_MM:.0f} mm deep)"
                + (f" even staged ({name})" if name else "")
                + ("; no collision-free staging found" if m.group.endswith("arm") else "; no arm can move aside freely")
                + ("; the joint-space path search found no free way either" if r.searched else ""),
                span, extra={"depth_m": round(depth, 4)}))
    return diags


def _torque_limit(m: Move, vmax: np.ndarray, amax: TorqueAwareAccel) -> TorqueLimit | None:
    """The torque limit that set a slowed move's duration, if it did (not a velocity)."""
    tl = amax.limit(m)
    if tl is None:
        return None
    dq = np.abs(m.q1 - m.q0)
    other = np.maximum(PEAK_VEL * dq / vmax[m.idx], np.sqrt(PEAK_ACC * dq / amax.base[m.idx]))
    return tl if tl.duration > float(np.max(other)) else None


def _slowed_diagnostics(b: Backend, moves: list[Move], vmax: np.ndarray, amax: TorqueAwareAccel) -> list[Diagnostic]:
    """ROB-W002 for each move the limits slowed (one per staged movement: its first slowed stage)."""
    robot, kin = b.robot, b.kin
    diags, reported_stages = [], set()
    for m in moves:
        if m.slowed_from is None or m.limit_joint is None:
            continue
        s = m.cause
        if m.staged is not None:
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
    return diags


def stage_paths_stage(b: Backend, rt: Retimed) -> tuple[Staged, list[Diagnostic]]:
    """Colliding moves staged (paths.avoid_collisions) and the timeline retimed;
    raises ROB-E008 when slowing down stretched the score beyond the size limits."""
    mv = rt.moves
    moves, warp, new_end, report = avoid_collisions(b.robot, b.kin, mv.moves, mv.solved.q_start, mv.end,
                                                    rt.vmax, rt.amax)
    diags = _staging_diagnostics(b.robot, report) + _slowed_diagnostics(b, moves, rt.vmax, rt.amax)
    if new_end > MAX_DURATION * SLOWED_STRETCH or new_end * b.rate > SLOWED_STRETCH * MAX_SAMPLES:
        score = mv.solved.timed.rewritten.score
        raise LabanError(Diagnostic("ROB-E008", Severity.ERROR,
                                    f"{score.name}: {new_end:.0f} s after slowing down for {b.robot.name}'s limits",
                                    score.span))
    return Staged(rt, moves, warp, new_end, report), diags


# -- sample, report ---------------------------------------------------------------------------------


def sample_stage(b: Backend, st: Staged) -> tuple[Sampled, list[Diagnostic]]:
    """Samples at the rate; key frames at the warped key-pose times. Key frame positions
    are the trajectory's own values at those times: a group that does not move at a key
    pose shows where it holds, not a re-solved equivalent."""
    solved = st.retimed.moves.solved
    q_start, poses = solved.q_start, solved.poses
    times, Q, V = sample(st.moves, q_start, st.end, b.rate)
    out_idx = b.arrays.out_idx
    kf_times = np.array([st.warp(p.time) for p in poses])
    kf_q = positions(st.moves, q_start, kf_times)[:, out_idx].tolist()  # (tolist: the same floats as float())
    keyframes = []
    for p, t_kf, q_kf in zip(poses, kf_times.tolist(), kf_q):
        syms = tuple({"column": c, "value": str(s.value), "line": s.span.line if s.span else None,
                      "col": s.span.col if s.span else None} for c, s in p.arriving.items())
        keyframes.append(Keyframe(t_kf, tuple(q_kf), syms))
    if not keyframes or keyframes[0].time > START_EPS:
        keyframes.insert(0, Keyframe(0.0, tuple(q_start[out_idx].tolist()), ()))
    return Sampled(st, times, Q[:, out_idx], V[:, out_idx], keyframes), []


def report_stage(b: Backend, sm: Sampled) -> tuple[Trajectory, list[Diagnostic]]:
    """The trajectory with its fidelity report (its diagnostics: :func:`run_stages`)."""
    st = sm.staged
    solved = st.retimed.moves.solved
    rw = solved.timed.rewritten
    fidelity = fidelity_report(b.robot, b.reach, rw.records, rw.score, solved.poses, st.warp)
    # the samples as the arrays: made lists when first read (trajectory._Samples)
    traj = Trajectory(
        robot=b.robot.name, gesture=rw.score.name, joints=list(b.robot.joints), times=sm.times,
        positions=sm.positions, velocities=sm.velocities, keyframes=sm.keyframes,
        diagnostics=[], fidelity=fidelity, rate=b.rate,
    )
    return traj, []


STAGES: tuple[tuple[str, Stage], ...] = (
    ("rewrite", rewrite_stage),
    ("time", time_stage),
    ("targets", targets_stage),
    ("solve key poses", solve_stage),
    ("check key poses", check_key_poses_stage),
    ("moves", moves_stage),
    ("retime", retime_stage),
    ("stage paths", stage_paths_stage),
    ("sample", sample_stage),
    ("report", report_stage),
)
"""The backend, in order: each ``(Backend, value) -> (next value, diagnostics)``."""


def run_stages(b: Backend, value: Any, stages: tuple[tuple[str, Stage], ...] = STAGES) -> tuple[Any, list[Diagnostic]]:
    """Run ``stages`` in order from ``value``: (the last value, every diagnostic in order).
    A prefix of :data:`STAGES` gives an intermediate value (each stage is testable alone)."""
    diags: list[Diagnostic] = []
    for _name, stage in stages:
        value, d = stage(b, value)
        diags += d
    return value, diags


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
    if not (isinstance(rate, (int, float)) and MIN_RATE <= rate <= MAX_RATE):
        raise LabanError(Diagnostic("ROB-E007", Severity.ERROR,
                                    f"rate must be between {MIN_RATE:g} and {MAX_RATE:g} Hz, got {rate}"))
    rob = get_robot(robot)
    score = load_score(source, seed=seed)
    if target_duration is not None:
        score = _retime(score, float(target_duration))
    return compile_score(score, rob, rate=float(rate))


def _stages_with_start_rule(b: Backend, score: ir.Score) -> tuple[Sampled, list[Diagnostic]]:
    """Every stage but the report, the start pose judged by the robot's ``[collision]
    start`` rule; ``auto`` (the default): tolerated, and, when it left a contact unfreed
    from a start that touches (:func:`~laban.backends.startpose.may_retry`) and the
    verifier's simulation of it fails for contact, compiled again from the targets with the
    start checked, keeping the better of the two by that same simulation
    (:func:`~laban.backends.startpose.outcome`, :func:`~laban.backends.startpose.prefer_checked`)."""
    from laban.backends import startpose

    rule = b.robot.collision_start
    n = next(k for k, (name, _) in enumerate(STAGES) if name == "solve key poses")
    targeted, diags = run_stages(b, score, STAGES[:n])

    def run(bb: Backend) -> tuple[Sampled, list[Diagnostic]]:
        return run_stages(bb, targeted, STAGES[n:-1])

    def rekeyed(bb: Backend) -> tuple[Sampled, list[Diagnostic]]:  # key poses no free way reaches, chosen again
        s, d = run(bb)
        return rekey.improve(bb, s, d, run)[1:]

    first, d1 = rekeyed(replace(b, start_checked=rule == "checked"))
    if rule != "auto" or not startpose.may_retry(b.robot, b.kin, first.staged.retimed.moves.solved.q_start, d1):
        return first, diags + d1

    def outcome(s: Sampled, d: list[Diagnostic]) -> startpose.Outcome:
        return startpose.outcome(b.robot, s.times, s.positions, s.velocities, [k.time for k in s.keyframes], d)

    o1 = outcome(first, d1)
    if o1.contacts:
        other, d2 = rekeyed(replace(b, start_checked=True))
        if startpose.prefer_checked(o1, outcome(other, d2)):
            return other, diags + d2
    return first, diags + d1


def compile_score(score: ir.Score, robot: Robot, *, rate: float = DEFAULT_RATE) -> Trajectory:
    """The backend proper, on a flat IR score: :data:`STAGES`, then the limit check."""
    b = Backend.of(robot, rate)
    sampled, diags = _stages_with_start_rule(b, score)
    traj, more = run_stages(b, sampled, STAGES[-1:])  # report
    traj.diagnostics = diags + more
    # the limit gate, on the sampled arrays the trajectory holds (its lists, when read, are
    # made of them: the same floats)
    assert_within_limits(traj, robot)
    return traj
