"""Self-collision-free motion between key poses: check the sampled arm moves, stage them.

The key poses are solved (and checked, ROB-W005) one by one; the minimum-jerk motion
*between* two of them is a straight line in joint space, and on a humanoid arm that line
can sweep the hand through the body: going from a hanging arm to a bent one, the elbow
flexes (and the elbow yaw turns the forearm inward) while the upper arm still hangs, so
the hand passes through the hip.

This module checks every arm move that changes the arm's joints noticeably against the
same collision model ``laban verify`` uses (the MuJoCo model of the robot description:
the URDF's primitive shapes, or one convex hull per link for the example-robot-data
models; 2-6 microseconds per configuration), on the *whole* timed trajectory (other
groups move meanwhile), at a coarse sampling of the move. When the move collides, it
tries staged versions of it, in this order, and keeps the first that is free (or the
least deep: the least contact, then the least excess, :func:`_better`):

1. the upper arm leads: shoulder joints during the first 60 % of the move, the joints
   that move the forearm (elbow, elbow yaw, shoulder yaw about the upper arm) during the
   last 60 % (overlapping, no stop);
2. the same, fully sequential (a via-point with the upper arm at its target and the
   forearm still where it was);
3. the forearm leads (60 / 60 %, then sequential): for moves back to a hanging arm;
4. through the rest pose's forearm joints (the forearm first folds to its rest values,
   the upper arm moves, the forearm unfolds to its target);
5. the forearm's joints one at a time around the upper arm's move (elbow yaw first,
   elbow flexion last, or the other way round);
6. through the side: the upper arm first points sideways down (`left low` / `right low`,
   the seed table's solution), the forearm turns, the upper arm goes to its target;
7. the upper arm overshoots its target (half as far again) while the forearm turns, then
   comes back; or it first moves away from its target (lifts) and comes back;
8. the whole arm moves in the second half of the span (it waits for the other arm), or in
   the first half: two arms crossing each other's way take turns.

When none of these and no searched via point frees a move (it would be ROB-W007), the
move is staged once more on the final timeline with a joint-space path search allowed
(``backends.planner``: RRT-connect between the key poses, shortcut, stop-and-go stages).

Each stage is itself a minimum-jerk move with zero velocity and acceleration at both
ends, inside the original move's time span, so position limits hold by construction and
the retimer (``motion.plan_timing``) sees the staged moves' real velocity and
acceleration needs: when staging needs more time, the timeline stretches and the
compiler says so (ROB-W006 at the symbol).

The same checks count an effort the arm cannot hold (robots where some arm pose needs
more than HOLD_SHARE of a joint's URDF effort against gravity, measured when the checker
is built: TALOS): a configuration whose gravity takes more than that share counts as an
excess of (share - HOLD_SHARE) x M_PER_SHARE metres, beyond what the move's end poses
already need (the staged variants and the via-point search then look for a holdable
way; a straight arm that must pass the horizontal often has none: ROB-W007).

Which joints move the upper arm is measured, not declared: a joint of the arm group
whose small rotation changes the upper arm's direction (forward kinematics of the
compiler's own model) is a shoulder joint; the others move the forearm.
"""

from __future__ import annotations

import bisect
import math
import threading
from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np

from laban.backends.memo import Memo
from laban.backends.contact import DEPTH_TOL, ContactModel, contact_model_for, raise_baseline
from laban.backends.dynamics import M_PER_SHARE
from laban.backends.motion import Move, plan_timing, positions
from laban.backends.robots import Robot

__all__ = ["PathChecker", "Excess", "path_checker_for", "avoid_collisions", "StagingReport", "MIN_MOVE_RAD",
           "DEPTH_TOL"]

MIN_MOVE_RAD = 0.25  # [rad] moves whose largest joint change is smaller are not checked (unless the torso turns)
SAMPLE_DT = 0.04  # [s] between checked configurations of a move, at most
SAMPLE_RAD = 0.1  # [rad] of the move's largest joint change between them, at most
MAX_SAMPLES = 40  # per move
DENSE_DT = 0.02  # [s] between the configurations of the last sweeps: the trajectory's samples (50 Hz)
DENSE_MAX_SAMPLES = 400  # per move, in the last sweeps
FREE_VARIANTS = 3  # free variants retimed before taking the one that lengthens the gesture least
# Staged variants: per stage (part, f0, f1, via) with part "S" (shoulder joints) or "E"
# (forearm joints), f0/f1 fractions of the move's time span, via: where the part goes
# ("target"; "rest": the rest pose's values of those joints; "over"/"lift": see OVERSHOOT).
STRATEGIES: tuple[tuple[str, tuple[tuple[str, float, float, str], ...]], ...] = (
    ("upper arm leads", (("S", 0.0, 0.75, "target"), ("E", 0.25, 1.0, "target"))),
    ("upper arm leads", (("S", 0.0, 0.6, "target"), ("E", 0.4, 1.0, "target"))),
    ("upper arm first", (("S", 0.0, 0.5, "target"), ("E", 0.5, 1.0, "target"))),
    ("forearm leads", (("E", 0.0, 0.75, "target"), ("S", 0.25, 1.0, "target"))),
    ("forearm leads", (("E", 0.0, 0.6, "target"), ("S", 0.4, 1.0, "target"))),
    ("forearm first", (("E", 0.0, 0.5, "target"), ("S", 0.5, 1.0, "target"))),
    ("through the rest forearm", (("E", 0.0, 0.35, "rest"), ("S", 0.2, 0.8, "target"), ("E", 0.65, 1.0, "target"))),
    ("the forearm's joints in turn", (("E0", 0.0, 0.4, "target"), ("S", 0.2, 0.8, "target"), ("E1", 0.6, 1.0, "target"))),
    ("the forearm's joints in reverse turn", (("E1", 0.0, 0.4, "target"), ("S", 0.2, 0.8, "target"), ("E0", 0.6, 1.0, "target"))),
    ("through the side", (("S", 0.0, 0.45, "side"), ("E", 0.25, 0.75, "target"), ("S", 0.55, 1.0, "target"))),
    ("upper arm overshoots", (("S", 0.0, 0.4, "over"), ("E", 0.25, 0.75, "target"), ("S", 0.6, 1.0, "target"))),
    ("upper arm lifts first", (("S", 0.0, 0.4, "lift"), ("E", 0.25, 0.75, "target"), ("S", 0.6, 1.0, "target"))),
    ("waits for the other arm", (("A", 0.5, 1.0, "target"),)),
    ("goes before the other arm", (("A", 0.0, 0.5, "target"),)),
)
MEMO_SIZE = 200_000  # remembered contact answers at most, LRU (the library needs ~30 000 per robot; ~300 B each)
TORQUE_PROBES = 64  # quasi-random arm poses that decide whether the effort check is on for a robot
TORQUE_PROBE_SEED = 0
OVERSHOOT = 0.5  # "over": target + 0.5 x the shoulder change; "lift": start - 0.5 x (clipped to the limits)


@dataclass(frozen=True)
class Excess:
    """What :meth:`PathChecker.excess` found: the largest penetration beyond the baseline
    and DEPTH_TOL [m] (or effort excess, in metres through M_PER_SHARE; <= 0: free), the
    row of the configurations where it is (-1: none), and what it was:
    ``("contact", link pair)`` or ``("effort", joint, gravity share of its effort)``."""

    depth: float
    row: int
    kind: tuple | None = None


class PathChecker:
    """Collision and effort queries along a move, in the compiler's joint order: the
    robot's :class:`~laban.backends.contact.ContactModel` (the verifier's shapes) plus
    the static gravity torque of the arms (dynamics.py)."""

    def __init__(self, robot: Robot, kin, contact: ContactModel):
        self.contact = contact
        self.body_groups = contact.body_groups
        self.rest_depth = contact.rest_depth
        self.active = contact.active
        self._memo = Memo("contacts", MEMO_SIZE)  # configuration -> contacts (see contacts())
        self._counted: dict[str | None, dict] = {}  # group -> {pair: a body of it moves with the group}
        self.split = _split_arm_joints(robot, kin)
        self.rest = kin.rest.copy()
        self.lower, self.upper = np.asarray(kin.lower, float).copy(), np.asarray(kin.upper, float).copy()
        self.side, self.vias = _table_poses(robot, self.split)
        self._torque_setup(robot, kin)

    def _torque_setup(self, robot: Robot, kin) -> None:
        """Gravity torque as a second obstacle: a configuration whose gravity takes more
        than HOLD_SHARE of a joint's effort counts as an excess of (share - HOLD_SHARE) x
        M_PER_SHARE metres. Only on robots where some arm configuration needs that
        (measured at construction on TORQUE_PROBES quasi-random arm poses): elsewhere it
        costs nothing."""
        from laban.backends.dynamics import HOLD_SHARE, dynamics_for

        self.dyn = dynamics_for(robot, kin.joint_names)
        self.t_idx = self.dyn.usable_idx
        self.hold_share = HOLD_SHARE
        joint_group = {j: g for g, js in robot.groups.items() for j in js}
        names = kin.joint_names
        self.t_group = [joint_group.get(names[i]) for i in self.t_idx]
        self.joint_names = list(names)
        self.torque_active = False
        if not len(self.t_idx):
            return
        rng = np.random.default_rng(TORQUE_PROBE_SEED)
        arm_idx = [kin.index[j] for g in ("right_arm", "left_arm") for j in robot.groups.get(g, ())]
        for _ in range(TORQUE_PROBES):
            q = self.rest.copy()
            q[arm_idx] = rng.uniform(self.lower[arm_idx], self.upper[arm_idx])
            if np.max(self.shares(q)) > HOLD_SHARE:
                self.torque_active = True
                break

    def shares(self, q_kin: np.ndarray) -> np.ndarray:
        """|gravity torque| / effort of each effort-limited joint (order of ``t_idx``)."""
        return self.dyn.effort_shares(q_kin)

    def add_baseline(self, base: dict, q_kin: np.ndarray) -> dict:
        """``base`` raised to what ``q_kin`` already has: its contacts' depths and (torque
        checked) its joints' gravity shares under the key ("torque", joint)."""
        raise_baseline(base, self.contacts(q_kin))
        if self.torque_active:
            for k, sh in enumerate(self.shares(q_kin)):
                key = ("torque", int(self.t_idx[k]))
                base[key] = max(base.get(key, 0.0), float(sh))
        return base

    def contacts(self, q_kin: np.ndarray) -> list[tuple[tuple[str, str], float]]:
        """(link pair, penetration depth [m]) of every contact at ``q_kin`` (compiler order).

        Remembered per configuration (an LRU of MEMO_SIZE, kept across compiles): a
        compile asks for the same configurations again and again (the key poses as
        baselines of every move and check, the rows of a move on a timeline that staging
        did not change, the settle rounds), and the gestures of a library share key poses
        and moves (the rest and start poses, the same arm directions). The answer is a
        function of the configuration alone, so it is the same."""
        return list(self._entry(q_kin)[0])

    def _entry(self, q_kin: np.ndarray) -> tuple[tuple, float]:
        """(the contacts of ``q_kin`` as a tuple, the deepest of their depths or -inf):
        the memo's entry. The deepest depth lets :meth:`excess` pass over a configuration
        without looking at its contacts one by one when none can count (see there)."""
        key = q_kin.tobytes()
        hit = self._memo.get(key)
        return self._miss(q_kin, key) if hit is None else hit

    def _miss(self, q_kin: np.ndarray, key: bytes) -> tuple[tuple, float]:
        """The exact query of ``q_kin``, remembered under ``key`` (its bytes)."""
        out = tuple(self._contacts(q_kin))
        top = -math.inf
        for _, dc in out:
            if dc > top:
                top = dc
        hit = (out, top)
        self._memo.put(key, hit)
        return hit

    def forget(self) -> None:
        """Drop the remembered contacts and gravity shares."""
        self._memo.clear()
        self.dyn.forget()

    def _contacts(self, q_kin: np.ndarray) -> list[tuple[tuple[str, str], float]]:
        return self.contact.contacts(q_kin)

    def base(self, q_start: np.ndarray) -> dict:
        """Penetration present at rest or at the gesture's start: only deeper counts (as in
        verify); and the gravity shares of the start."""
        return self.add_baseline(dict(self.rest_depth), q_start)

    def excess(self, Q: np.ndarray, base: dict, group: str | None = None, stop: float = np.inf,
               first: int | None = None, effort: bool = True) -> Excess:
        """Largest penetration beyond ``base`` + DEPTH_TOL over the configurations ``Q``,
        counting only contacts that involve a body moved by ``group`` (None: any), where
        it is and what it was (:class:`Excess`). Stops early once it reaches ``stop``; row
        ``first`` is checked first."""
        order = range(len(Q)) if first is None else [first, *(k for k in range(len(Q)) if k != first)]
        # A contact's excess is depth - DEPTH_TOL - base(pair) <= depth - DEPTH_TOL when no
        # baseline is negative (depths are > 0): a configuration whose deepest contact is
        # within DEPTH_TOL of the worst so far cannot change it (the same floats: x - b <= x
        # for b >= 0), so only its deepest depth is compared (most rows of most moves).
        skip = all(v >= 0.0 for v in base.values())
        # the inner loop of the compiler: _entry and contact.excess inlined (the same
        # arithmetic), whether a pair counts for ``group`` remembered per checker
        get, miss, base_get = self._memo.get, self._miss, base.get
        counted = self._counted.get(group)
        if counted is None:
            counted = self._counted[group] = {}
        moves_with = self.contact.moves_with
        torque = self.torque_active and effort
        w_depth, w_row, w_kind = 0.0, -1, None
        for k in order:
            q = Q[k]
            key = q.tobytes()
            hit = get(key)
            if hit is None:
                hit = miss(q, key)
            contacts, top = hit
            if not (skip and top - DEPTH_TOL <= w_depth):
                for pair, dc in contacts:
                    e = dc - DEPTH_TOL - base_get(pair, 0.0)  # = contact.excess(dc, pair, base, DEPTH_TOL)
                    if e <= w_depth:
                        continue
                    c = counted.get(pair)
                    if c is None:
                        c = counted[pair] = moves_with(pair, group)
                    if c:
                        w_depth, w_row, w_kind = e, k, ("contact", pair)
            if torque:
                w = self._worst_effort(q, k, base, group, Excess(w_depth, w_row, w_kind))
                w_depth, w_row, w_kind = w.depth, w.row, w.kind
            if w_depth >= stop:
                break
        return Excess(w_depth, w_row, w_kind)

    def _worst_effort(self, q: np.ndarray, k: int, base: dict, group: str | None, worst: Excess) -> Excess:
        for j, sh in enumerate(self.shares(q)):
            if group is not None and self.t_group[j] != group:
                continue
            e = (sh - max(self.hold_share, base.get(("torque", int(self.t_idx[j])), 0.0))) * M_PER_SHARE
            if e > worst.depth:
                worst = Excess(e, k, ("effort", self.joint_names[int(self.t_idx[j])], float(sh)))
        return worst


def _split_arm_joints(robot: Robot, kin) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per arm group: (positions in the group of the joints that move the upper arm, the others)."""
    out = {}
    for g, col in (("right_arm", "right_arm"), ("left_arm", "left_arm")):
        joints = robot.groups.get(g, ())
        if not joints or col not in kin.segments:
            continue
        kin.set_q(kin.rest)
        v0 = kin.segment_vector(col)
        s, e = [], []
        for k, j in enumerate(joints):
            q = kin.rest.copy()
            i = kin.index[j]
            lo, hi = kin.lower[i], kin.upper[i]
            q[i] = q[i] + 0.05 if q[i] + 0.05 <= hi else q[i] - 0.05
            kin.set_q(q)
            moved = float(np.linalg.norm(kin.segment_vector(col) - v0)) > 1e-4
            (s if moved else e).append(k)
        kin.set_q(kin.rest)
        if s and e:
            out[g] = (np.array(s, int), np.array(e, int))
    return out


_CLEAR_UPPER = ("forward low", "forward middle", "{s}_forward low", "{s}_forward middle", "{s} low", "{s} middle")
_CLEAR_FOREARM = ("forward middle", "forward high", "place high", "{s}_forward high")


def _table_poses(robot: Robot, split) -> tuple[dict[str, list[np.ndarray]], dict[str, list[np.ndarray]]]:
    """Per arm group, from the seed table: (1) the shoulder solutions for the upper arm
    pointing `left low` / `right low` (away from the body), the via-point of "through the
    side"; (2) whole-arm solutions of poses that hold the hand away from the body (upper
    arm forward or out to the side, low or middle; forearm forward, up or out-up), the
    first candidates of the via-point search."""
    from laban.backends.seeds import DIR_INDEX, seed_table
    from laban.lang.directions import Direction

    table = seed_table(robot)
    side: dict[str, list[np.ndarray]] = {}
    clear: dict[str, list[np.ndarray]] = {}
    for g, (S, _) in split.items():
        arm = table.arms.get(g)
        if arm is None or tuple(arm.joints) != tuple(robot.groups[g]):
            continue
        s = "left" if g.startswith("left") else "right"
        cands = [np.asarray(c, float)[S] for c in arm.upper[DIR_INDEX[Direction.parse(f"{s} low")]]]
        cands = [c for c in cands if np.all(np.isfinite(c))]
        if cands:
            side[g] = cands
        if arm.pair_err is None:
            continue
        whole = []
        for u in _CLEAR_UPPER:
            for f in _CLEAR_FOREARM:
                key = (DIR_INDEX[Direction.parse(u.format(s=s))], DIR_INDEX[Direction.parse(f.format(s=s))])
                whole += [c for c in (np.asarray(c, float) for c in arm.pair_q.get(key, ())[:1]) if np.all(np.isfinite(c))]
        if whole:
            clear[g] = whole
    return side, clear


_CACHE: dict[tuple[int, int], tuple[Robot, "PathChecker | None"]] = {}
_LOCK = threading.Lock()


def path_checker_for(robot: Robot, kin) -> "PathChecker | None":
    """Cached per robot and thread (MjData is scratch space); None when the model has no
    shapes or no arm whose upper arm and forearm joints can be told apart. Raises
    ROB-E013 when MuJoCo rejects the model."""
    key = (id(robot), threading.get_ident())
    hit = _CACHE.get(key)
    if hit is None or hit[0] is not robot:
        # A model MuJoCo rejects is a located error (ROB-E013, exit 2), not a silently
        # skipped path check.
        contact = contact_model_for(robot, kin.joint_names)
        with _LOCK:
            pc = PathChecker(robot, kin, contact)
        hit = (robot, pc if pc is not None and pc.active and pc.split else None)
        _CACHE[key] = hit
    return hit[1]


def staged_variant(m: Move, name: str, stages, split, rest: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                   side: dict | None = None) -> list[Move]:
    """``m`` as the staged variant ``stages`` of STRATEGIES (``split``: the arm's
    (shoulder, forearm) joint positions in the group; ``side``: the side poses per
    group). Empty when the variant needs a side pose the table does not have."""
    side = side or {}
    S, E = split
    parts = {"S": S, "E": E, "E0": E[:1], "E1": E[1:], "A": np.sort(np.concatenate([S, E]))}
    cur = m.q0.copy()
    out = []
    T = m.t1 - m.t0
    for part, f0, f1, via in stages:
        sel = parts[part]
        q_from = cur[sel].copy()
        if via == "target":
            q_to = m.q1[sel]
        elif via == "rest":
            q_to = rest[m.idx[sel]]
        elif via == "side":
            cands = side.get(m.group) if part == "S" else None
            if not cands:
                return []
            q_to = min(cands, key=lambda c: float(np.sum((c - q_from) ** 2)))
            q_to = np.clip(q_to, lower[m.idx[sel]], upper[m.idx[sel]])  # the table's values are rounded
        else:
            dq = m.q1[sel] - m.q0[sel]
            q_to = m.q1[sel] + OVERSHOOT * dq if via == "over" else m.q0[sel] - OVERSHOOT * dq
            q_to = np.clip(q_to, lower[m.idx[sel]], upper[m.idx[sel]])
        if float(np.max(np.abs(q_to - q_from), initial=0.0)) < 1e-9:
            continue
        out.append(Move(m.group, m.idx[sel], m.t0 + f0 * T, m.t0 + f1 * T, q_from.copy(), np.array(q_to, float),
                        m.cause, staged=name))
        cur[sel] = q_to
    return out


def _window(moves: list[Move]) -> tuple[float, float]:
    return min(x.w0 for x in moves), max(x.w1 for x in moves)


def sample_times(w0: float, w1: float, n: int) -> np.ndarray:
    return w0 + (w1 - w0) * (np.arange(1, n + 1) / (n + 1))


def n_samples(m: Move) -> int:
    """Configurations checked on a move: one per SAMPLE_RAD of its largest joint change
    and per SAMPLE_DT, within [4, MAX_SAMPLES]."""
    dq = float(np.max(np.abs(m.q1 - m.q0), initial=0.0))
    return int(min(MAX_SAMPLES, max(4, math.ceil(dq / SAMPLE_RAD), round((m.w1 - m.w0) / SAMPLE_DT))))


_PLANS = threading.local()  # .memo: the timelines planned during this thread's avoid_collisions


def _replan(moves: list[Move], end: float, vmax: np.ndarray, amax: np.ndarray):
    """``plan_timing`` of ``moves`` from scratch. Staging plans a trial timeline, then the
    current one again to restore its times ("restore the current times"), often for the
    same list of moves: a timeline already planned during this ``avoid_collisions`` is
    restored from what planning wrote (each move's warped times, slowed_from, limit_joint)
    instead of planned again; the moves are kept alive with it, so their ids stay theirs."""
    memo = getattr(_PLANS, "memo", None)
    key = (tuple(map(id, moves)), end, id(vmax), id(amax))
    if memo is not None:
        hit = memo.get(key)
        if hit is not None:
            _, fields, warp, new_end = hit
            for x, (w0, w1, slowed, lim) in zip(moves, fields):
                x.w0, x.w1, x.slowed_from, x.limit_joint = w0, w1, slowed, lim
            return warp, new_end
    for x in moves:
        x.slowed_from = None
        x.limit_joint = None
    warp, new_end = plan_timing(moves, end, vmax, amax)
    if memo is not None:
        memo[key] = (tuple(moves), [(x.w0, x.w1, x.slowed_from, x.limit_joint) for x in moves], warp, new_end)
    return warp, new_end


@dataclass(frozen=True)
class Staging:
    """What every staging step of one compile needs: the robot, its models, the start
    configuration, the score's end [s of score time] and the retimer's limits."""

    robot: Robot
    kin: Any
    pc: PathChecker
    q_start: np.ndarray
    end: float
    vmax: np.ndarray
    amax: Any
    dense: bool = False  # the last sweeps: moves sampled every DENSE_DT (what the verifier sees)
    plan: bool = False  # the path search (planner.py) allowed: only for what the sweeps left unfree
    unplanned: set | None = None  # ids of the moves it found no free way for (with plan)
    span_rows: "_SweepRows | None" = None  # the sweeps' rows, evaluated together (see there)

    def samples(self, m: Move, span: float | None = None) -> int:
        """Configurations checked on ``m`` (or on the ``span`` [s] standing for it):
        :func:`n_samples`, or every DENSE_DT when dense."""
        n = n_samples(m)
        if self.dense:
            span = m.w1 - m.w0 if span is None else span
            n = max(n, min(DENSE_MAX_SAMPLES, math.ceil(span / DENSE_DT)))
        return n

    def replan(self, moves: list[Move]) -> tuple[Callable[[float], float], float]:
        """Retime ``moves`` (their ``w0``/``w1`` change): (warp, new end)."""
        return _replan(moves, self.end, self.vmax, self.amax)

    def rows(self, moves: list[Move], w0: float, w1: float, n: int) -> np.ndarray:
        """The ``n`` checked configurations of the timeline ``moves`` inside (w0, w1)."""
        return positions(moves, self.q_start, sample_times(w0, w1, n))

    def group_idx(self, g: str) -> np.ndarray:
        return np.array([self.kin.index[j] for j in self.robot.groups[g]])


@dataclass
class Timeline:
    """The moves as they stand, with the warp and the end [s] of their last retiming."""

    moves: list[Move]
    warp: Callable[[float], float]
    end: float


@dataclass
class Staged:
    """One move's staging: the timeline with it, the strategy, the excess left [m] (<= 0:
    free) and the moves put in (the stages replacing an arm move; the arms-aside moves
    beside a torso move)."""

    timeline: Timeline
    strategy: str
    excess: float
    added: list[Move]


@dataclass
class StagingReport:
    """Per colliding move: the original move, the strategy (None when no variant helped),
    the residual excess [m] (<= 0: free), its warped duration before and after [s], what
    made it stage and what is left (:attr:`Excess.kind`; None when free)."""

    move: Move
    strategy: str | None
    excess: float
    before: float
    after: float
    why: tuple | None = None
    left: tuple | None = None
    contact_left: float = 0.0  # [m] contact excess left when what is left is an effort (both are reported)
    searched: bool = False  # the path search (planner.py) found no free way either


def _aside_moves(st: Staging, m: Move, moves: list[Move], g: str) -> list[Move]:
    """Arm ``g``'s upper arm out to the side over the first half of ``m`` and back."""
    tm = m.t0 + 0.5 * (m.t1 - m.t0)
    idx = st.group_idx(g)
    S = st.pc.split[g][0]
    q_hold = positions(moves, st.q_start, np.array([m.w0]))
    q_hold = q_hold[0][idx[S]]
    q_side = min(st.pc.side[g], key=lambda c: float(np.sum((c - q_hold) ** 2)))
    q_side = np.clip(q_side, st.pc.lower[idx[S]], st.pc.upper[idx[S]])
    return [Move(g, idx[S], m.t0, tm, q_hold.copy(), q_side.copy(), m.cause, staged="arm aside"),
            Move(g, idx[S], tm, m.t1, q_side.copy(), q_hold.copy(), m.cause, staged="arm aside")]


def _arms_aside(st: Staging, m: Move, tl: Timeline, mbase: dict, n: int) -> Staged | None:
    """A torso (or head) move that sweeps an arm through the body: the arms that hold
    during it move their upper arm out to the side (the seed table's `left low` /
    `right low` shoulder solution) over its first half and back over its second half.
    One arm at a time, then both; then a searched via point (:func:`_arms_via`)."""
    holding = [g for g in st.pc.split if g in st.pc.side
               and not any(x.group == g and x.t0 < m.t1 - 1e-9 and x.t1 > m.t0 + 1e-9 for x in tl.moves)]
    if not holding:
        return None
    tries = [[g] for g in holding] + ([holding] if len(holding) > 1 else [])
    for gs in tries:
        sub = [x for g in gs for x in _aside_moves(st, m, tl.moves, g)]
        trial = tl.moves + sub
        t_warp, t_end = st.replan(trial)
        e = st.pc.excess(st.rows(trial, t_warp(m.t0), t_warp(m.t1), n), mbase, None).depth
        if e <= 0:
            return Staged(Timeline(trial, t_warp, t_end), "arms aside" if len(gs) > 1 else f"{gs[0]} aside", e, sub)
    return _arms_via(st, m, tl, mbase, n, holding)


def _arms_via(st: Staging, m: Move, tl: Timeline, mbase: dict, n: int, holding: list[str]) -> Staged | None:
    """The last resort for a torso move: a searched via point (:func:`via_search`) for
    each holding arm in turn, the arm leaving its held pose and coming back to it."""
    warp, _ = st.replan(tl.moves)  # restore the current times
    trial, sub = list(tl.moves), []
    for g in holding:
        idx = st.group_idx(g)
        q_hold = positions(tl.moves, st.q_start, np.array([m.w0]))[0][idx]
        hold = Move(g, idx, m.t0, m.t1, q_hold.copy(), q_hold.copy(), m.cause)
        hold.w0, hold.w1 = m.w0, m.w1
        found = via_search(hold, trial, st.pc, st.q_start, warp, mbase, n)
        if found is None:
            continue
        e_now = st.pc.excess(st.rows(trial, m.w0, m.w1, n), mbase, g).depth
        if found[0] < e_now - 1e-4:
            trial += found[1]
            sub += found[1]
    if sub:
        t_warp, t_end = st.replan(trial)
        e = st.pc.excess(st.rows(trial, t_warp(m.t0), t_warp(m.t1), n), mbase, None).depth
        if e <= 0:
            return Staged(Timeline(trial, t_warp, t_end), "via point", e, sub)
        st.replan(tl.moves)
    return None


def _move_excess(st: Staging, m: Move, moves: list[Move], base: dict,
                 subs: list[Move] | None = None, effort: bool = True, stop: float = np.inf) -> tuple[Excess, dict]:
    """Excess penetration [m] on the current timeline over ``m``'s warped span (or the
    span of the stages ``subs`` standing for it), counting contacts of ``m``'s group (any,
    for a torso move), beyond what the span's two end poses already have (a key pose that
    collides, ROB-W005, is the key pose's); and that baseline. ``stop``: as
    :meth:`PathChecker.excess`'s."""
    w0, w1 = _window(subs) if subs else (m.w0, m.w1)
    n = st.samples(m, w1 - w0)
    rows = st.span_rows
    Q = positions(moves, st.q_start, _span_times(w0, w1, n)) if rows is None else rows.get(st, moves, w0, w1, n)
    mbase = dict(base)
    for q in (Q[0], Q[-1]):
        st.pc.add_baseline(mbase, q)
    return st.pc.excess(Q[1:-1], mbase, m.group if m.group in st.pc.split else None, stop=stop, effort=effort), mbase


def _span_times(w0: float, w1: float, n: int) -> np.ndarray:
    """The times :func:`_move_excess` looks at: the span's two ends and ``n`` inside."""
    return np.concatenate([[w0], sample_times(w0, w1, n), [w1]])


def _span_key(w0: float, w1: float, n: int) -> tuple[str, str, int]:
    return (float(w0).hex(), float(w1).hex(), n)  # exact (and -0.0 is not 0.0)


class _SweepRows:
    """The configurations :func:`_move_excess` checks, for the moves of the sweeps
    (:class:`_Settler`), evaluated together: asked for one move's span on a state of the
    timeline, one :func:`positions` call gives it and the spans of the moves the sweep
    checks next (``ahead``), which a sweep that stages nothing asks for on the same
    state. A timeline of 15-60 moves costs about as much per call (its moves' index
    searches and writes) for 30 rows as for 300; the sweeps made ~700 calls over the
    Pepper library, most on an unchanged timeline.

    The rows are the same bits as a call of their own: positions() finds each time's
    interval by binary search (bisect or searchsorted, the same index) and evaluates
    each time with the same element-wise float operations whatever the other times
    are. A state is the list of moves (kept alive with it, so their ids stay theirs)
    with their warped times; any change starts a new one."""

    def __init__(self, q_start: np.ndarray):
        self.q_start = q_start
        self.state: tuple[list[Move], list[tuple[float, float]]] | None = None
        self.rows: dict[tuple[str, str, int], np.ndarray] = {}
        self.ahead: Callable[[Staging], list[tuple[float, float, int]]] = lambda st: []

    def get(self, st: Staging, moves: list[Move], w0: float, w1: float, n: int) -> np.ndarray:
        """``positions(moves, q_start, _span_times(w0, w1, n))``."""
        ws = [(x.w0, x.w1) for x in moves]
        old = self.state
        if old is None or len(old[0]) != len(moves) or any(a is not b for a, b in zip(old[0], moves)) or old[1] != ws:
            self.state, self.rows = (list(moves), ws), {}
        key = _span_key(w0, w1, n)
        hit = self.rows.get(key)
        if hit is None:
            spans = {key: (w0, w1, n)}
            for s in self.ahead(st):
                k = _span_key(*s)
                if k not in self.rows:
                    spans.setdefault(k, s)
            Q = positions(moves, self.q_start, np.concatenate([_span_times(*s) for s in spans.values()]))
            i = 0
            for k, s in spans.items():
                self.rows[k] = Q[i:i + s[2] + 2]
                i += s[2] + 2
            hit = self.rows[key]
        return hit


class _Overlay:
    """``evaluate(others + sub, q_start, rows)[0]`` for many variants ``sub`` of one
    group's move, as the staging screen and the via-point search need (14 fixed variants,
    up to 80 via points, all on the same rows): a group's joints take values from that
    group's moves only, so the other groups' columns are evaluated once and each variant
    re-evaluates its own group's moves (the same moves, in the same order: identical
    values). Falls back to the whole evaluation if the groups' joints overlap, or if
    another group's moves were retimed since."""

    def __init__(self, others: list[Move], group: str, q_start: np.ndarray, rows: np.ndarray):
        self.q_start, self.rows = q_start, rows
        self.others = others
        self.same = [x for x in others if x.group == group]
        self.rest = [x for x in others if x.group != group]
        self.times = [(x.w0, x.w1) for x in self.rest]
        self.Q = positions(self.rest, q_start, rows)
        self.rest_cols = set().union(*(map(int, x.idx) for x in self.rest)) if self.rest else set()

    def __call__(self, sub: list[Move]) -> np.ndarray:
        own = self.same + sub
        cols = sorted(set().union(*(map(int, x.idx) for x in own))) if own else []
        if self.rest_cols.intersection(cols) or self.times != [(x.w0, x.w1) for x in self.rest]:
            return positions(self.others + sub, self.q_start, self.rows)
        Qg = positions(own, self.q_start, self.rows)
        Q = self.Q.copy()
        Q[:, cols] = Qg[:, cols]
        return Q


VIA_ROUNDS = 4  # cross-entropy rounds of the via-point search
VIA_SAMPLES = 16  # candidate via points per round
VIA_ELITE = 4
VIA_SEED_PRIME = 7919  # the search's seed: joints x this prime + the move's duration in ms
VIA_SIGMA_RANGE = 0.25  # the first spread: this share of each joint's range ...
VIA_SIGMA_MAX = 0.8  # [rad] ... at most
VIA_SIGMA_MIN = 0.02  # [rad] the spread never narrows below this
GESTURE_POSE_RAD = 0.05  # [rad] the arm's poses elsewhere in the gesture closer than this to another candidate: one


def _via_starts(m: Move, pc: PathChecker, mid: np.ndarray) -> list[np.ndarray]:
    """The first via-point candidates: the midpoint, the side pose, the clear poses."""
    lo, hi = pc.lower[m.idx], pc.upper[m.idx]
    S = pc.split[m.group][0]
    starts = [mid]
    for c in pc.side.get(m.group, ()):
        v = mid.copy()
        v[S] = c
        starts.append(v)
    return starts + [np.clip(c, lo, hi) for c in pc.vias.get(m.group, ())]


def _gesture_poses(m: Move, others: list[Move], q_start: np.ndarray) -> list[np.ndarray]:
    """The arm's configurations where its other moves (key poses and the stage points of
    moves staged already) begin and end: each was reached, and left, without collision.
    A move back to the start (the library's last `place low`) through the first pose the
    arm went to out of it, or through the via point that freed the way out, retraces a
    free way back (PR2's returns to `place low` past its wide base)."""
    own = [x for x in others if x.group == m.group]
    times = sorted({t for x in own for t in (x.w0, x.w1) if not m.w0 - 1e-9 < t < m.w1 + 1e-9})
    if not times:
        return []
    out: list[np.ndarray] = []
    for q in positions(own, q_start, np.array(times))[:, m.idx]:
        if min(float(np.max(np.abs(q - p))) for p in (m.q0, m.q1, *out)) > GESTURE_POSE_RAD:
            out.append(q)
    return out


def via_stages(m: Move, v: np.ndarray, warp) -> list[Move]:
    """``m`` through the via point ``v`` at the middle of its span (warped with ``warp``)."""
    tm = m.t0 + 0.5 * (m.t1 - m.t0)
    sub = [Move(m.group, m.idx, m.t0, tm, m.q0.copy(), v.copy(), m.cause, staged="via point"),
           Move(m.group, m.idx, tm, m.t1, v.copy(), m.q1.copy(), m.cause, staged="via point")]
    for x in sub:
        x.w0, x.w1 = warp(x.t0), warp(x.t1)
    return sub


def _via_score(pc: PathChecker, rows: Callable[[], np.ndarray], mbase: dict, group: str, d: float, bound: float,
               top: list[tuple[float, float]]) -> float:
    """The excess of a via-point candidate (detour ``d``, its ``rows``) as the search
    keeps it, measured only as far as it can matter. A round keeps its VIA_ELITE least
    (max(excess, 0), detour) keys (the elite, the best among them); ``top``: those of
    the candidates before. A candidate whose key cannot come before the elite's last
    (ties keep the earlier) is not in the elite at the end either, so its value is
    never looked at: it is measured up to where that is proven (an excess reaching the
    last's, or beyond it when its detour is smaller), or not at all (the elite free and
    its detour no smaller: inf). Every candidate that can enter it is measured as ever
    (``bound``: the search's, the best excess of the rounds before), so the elite, the
    best and the search's answer are the same."""
    stop = bound
    if len(top) >= VIA_ELITE:
        last_e, last_d = top[VIA_ELITE - 1]
        if last_e <= 0.0:
            if d >= last_d:
                return math.inf
            stop = FIRST_EXCESS
        else:
            stop = min(bound, last_e if d >= last_d else math.nextafter(last_e, math.inf))
    e = pc.excess(rows(), mbase, group, stop=stop).depth
    bisect.insort(top, (max(e, 0.0), d))
    del top[VIA_ELITE:]
    return e


def via_search(m: Move, others: list[Move], pc: PathChecker, q_start: np.ndarray, warp, mbase: dict,
               n: int) -> tuple[float, list[Move]] | None:
    """The last resort for an arm move no fixed staging frees: a via point for all of the
    arm's joints, found by a small cross-entropy search (seeded, so compiles repeat
    exactly). The arm goes to the via point over the first half of the span and on to its
    target over the second, both minimum-jerk, inside the joint limits. The first
    candidates are the midpoint, the side pose (`left low` / `right low`) and the seed
    table's poses that hold the hand clear of the body (_table_poses); then the search
    spreads around the best with a quarter of each joint's range; each round keeps the
    least colliding few (then the nearest to the straight move among the free ones).
    When that leaves every candidate sweeping through the body (the move would be
    ROB-W007 for contact; an effort the arm cannot hold is the robot's), the same search
    runs again from the arm's own poses elsewhere in the gesture
    (:func:`_gesture_poses`: a return to the start through the way out of it); a move the
    first search frees comes out as before. Returns (excess, stages) of the best
    candidate, or None."""
    lo, hi = pc.lower[m.idx], pc.upper[m.idx]
    mid = 0.5 * (m.q0 + m.q1)
    rng = np.random.default_rng(len(m.idx) * VIA_SEED_PRIME + int(round(1000 * (m.t1 - m.t0))))
    overlay = _Overlay(others, m.group, q_start, sample_times(m.w0, m.w1, n))

    def search(starts: list[np.ndarray]) -> tuple[float, float, np.ndarray]:
        mean = starts[0]
        sigma = np.minimum(VIA_SIGMA_RANGE * (hi - lo), VIA_SIGMA_MAX)
        best: tuple[float, float, np.ndarray] | None = None  # (excess, detour, via)
        for rnd in range(VIA_ROUNDS):
            cands = list(starts) if rnd == 0 else []
            cands += [np.clip(mean + sigma * rng.standard_normal(len(m.idx)), lo, hi) for _ in range(VIA_SAMPLES)]
            scored = []
            top: list[tuple[float, float]] = []  # the VIA_ELITE least keys of the round so far
            for v in cands:
                d = float(np.linalg.norm(v - mid))
                e = _via_score(pc, lambda: overlay(via_stages(m, v, warp)), mbase, m.group, d,
                               best[0] if best and best[0] > 0 else np.inf, top)
                scored.append((e, d, v))
            scored.sort(key=lambda x: (max(x[0], 0.0), x[1]))
            if best is None or (max(scored[0][0], 0.0), scored[0][1]) < (max(best[0], 0.0), best[1]):
                best = scored[0]
            elite = np.array([x[2] for x in scored[:VIA_ELITE]])
            mean = elite.mean(axis=0)
            sigma = np.maximum(elite.std(axis=0), VIA_SIGMA_MIN)
            if best[0] <= 0 and rnd >= 1:
                break
        return best

    best = search(_via_starts(m, pc, mid))
    # nothing free and what is left is a sweep through the body (not a pose the arm cannot
    # hold: the robot's effort, which no way back frees): search again from the arm's own
    # poses elsewhere in the gesture
    if best[0] > 0 and (pc.excess(overlay(via_stages(m, best[2], warp)), mbase, m.group).kind or ("",))[0] == "contact":
        own = _gesture_poses(m, others, q_start)
        if own:
            again = search(own)
            if again[0] < best[0]:
                best = again
    return best[0], via_stages(m, best[2], warp)


FIRST_EXCESS = math.ulp(0.0)  # a ``stop`` that ends a check at its first row with an excess (any excess >= it)


def _spread(n: int) -> list[int]:
    """0 .. n-1 coarse to fine: the rows whose index + 1 has the most trailing zero
    bits first (n = 40: 31, 15, 7, 23, 39, 3, 11, ...), so a stretch of colliding rows
    is met after a few rows wherever it lies."""
    return sorted(range(n), key=lambda k: (-((k + 1) & -(k + 1)), k))


class _Probe:
    """Whether the rows of one move's variants are free (:meth:`_MoveStager.fixed`),
    looking first where an excess is likely: the move's worst row, then the rows where
    the variants before found theirs (the most recent first: stagings of one move often
    collide at the same phase), then the others coarse to fine. Only "is any row's
    excess above 0" is asked, so the order does not change the answer, only how many
    rows are queried before it is known."""

    def __init__(self, n: int, k0: int):
        self.n = n
        self.hot: list[int] = [k0] if 0 <= k0 < n else []
        self.spread = _spread(n)

    def order(self) -> list[int]:
        hot = set(self.hot)
        return self.hot + [k for k in self.spread if k not in hot]

    def excess(self, pc: PathChecker, Q: np.ndarray, mbase: dict, group: str | None) -> float:
        """0 when every row of ``Q`` is free, else the excess of the first row found with
        one (> 0; not the largest)."""
        if len(Q) != self.n:
            return pc.excess(Q, mbase, group, stop=FIRST_EXCESS).depth
        order = self.order()
        ex = pc.excess(Q[order], mbase, group, stop=FIRST_EXCESS)
        if ex.depth > 0:
            k = order[ex.row]
            if k in self.hot:
                self.hot.remove(k)
            self.hot.insert(0, k)
        return ex.depth


@dataclass
class _Trial:
    """A staged variant retimed: its stages, the whole timeline with them, its excess
    and its rank (:meth:`_MoveStager.rank`)."""

    name: str
    sub: list[Move]
    timeline: Timeline
    excess: float
    rank: tuple[float, float] = (0.0, 0.0)


def _better(a: tuple[float, float], b: tuple[float, float], tol: float = 0.0) -> bool:
    """Rank ``a`` comes before ``b`` (:meth:`_MoveStager.rank`: contact first, then the
    whole excess) by more than ``tol``."""
    if abs(a[0] - b[0]) > tol:
        return a[0] < b[0]
    return a[1] < b[1] - tol


class _MoveStager:
    """The staged variants of one colliding arm move ``m`` (an item of ``tl.moves``)."""

    def __init__(self, st: Staging, m: Move, tl: Timeline, mbase: dict):
        self.st, self.m, self.tl, self.mbase = st, m, tl, mbase
        self.n = st.samples(m)
        self.others = [x for x in tl.moves if x is not m]

    def retimed(self, name: str, sub: list[Move], probe: "_Probe | None" = None) -> _Trial:
        """The timeline with ``sub`` in place of ``m``, retimed; excess over the stages' span.
        With ``probe`` only whether it is free is decided (:meth:`fixed` keeps no other):
        the rows in the probe's order up to the first with an excess, which is then the
        trial's (> 0, not the largest) and its rank is not measured; a free trial's rank
        is (0, 0) either way (no row has an excess, so none has a contact one)."""
        trial = self.others + sub
        t_warp, t_end = self.st.replan(trial)
        Q = self.st.rows(trial, *_window(sub), self.n)
        if probe is None:
            e = self.st.pc.excess(Q, self.mbase, self.m.group).depth
            return _Trial(name, sub, Timeline(trial, t_warp, t_end), e, self.rank(Q, e))
        e = probe.excess(self.st.pc, Q, self.mbase, self.m.group)
        return _Trial(name, sub, Timeline(trial, t_warp, t_end), e, (0.0, e) if e <= 0 else (math.inf, e))

    def rank(self, Q: np.ndarray, e: float) -> tuple[float, float]:
        """How a staging that is not free ranks (rows ``Q``, whole excess ``e``): (its
        contact excess [m], 0 when none; ``e``), compared in that order (:func:`_better`).
        An effort the arm cannot hold is the robot's, a sweep through the body laban's: a
        staging that lowers an overload no staging frees by sweeping a hand through the
        body is not better (pib, 1 N m shoulders: `forearm first` takes the overload from
        150 to 79 mm and puts a fingertip 32 mm into the trunk; the straight move has no
        contact). Without the effort check the two are one number: (e, e)."""
        pc = self.st.pc
        if not pc.torque_active:
            return (e, e)
        return (max(0.0, pc.excess(Q, self.mbase, self.m.group, effort=False).depth), e)

    def restore(self) -> None:
        self.tl.warp, self.tl.end = self.st.replan(self.tl.moves)

    def variant(self, name: str, stages) -> list[Move]:
        pc = self.st.pc
        return staged_variant(self.m, name, stages, pc.split[self.m.group], pc.rest, pc.lower, pc.upper, pc.side)

    def fixed(self, k0: int) -> tuple[_Trial | None, tuple | None]:
        """The STRATEGIES in turn: (the free variant that lengthens the gesture least of
        the first FREE_VARIANTS free ones, or None; the least deep (rank, name, stages)
        when none is accepted, else None).

        Each variant is screened on the current timeline (its stages inside the move's
        warped span, the move's own rows); only one free there is retimed and checked
        again. Which variants are free, and so which are retimed and which is accepted,
        does not depend on how deep the colliding ones are: a screen stops at its first
        row with an excess (:class:`_Probe`). How deep they are is measured afterwards
        and only when no variant is accepted (:meth:`least_deep`: the same rows, the same
        order, the same bound as when it was measured during the screen)."""
        m = self.m
        accepted: _Trial | None = None
        n_free = 0
        colliding: list[tuple[str, tuple, np.ndarray]] = []  # (name, stages, rows) in order
        overlay = _Overlay(self.others, m.group, self.st.q_start, sample_times(m.w0, m.w1, self.n))
        probe = _Probe(self.n, k0)
        for name, stages in STRATEGIES:
            sub = self.variant(name, stages)
            if not sub:
                continue
            Q = self.screen_rows(overlay, sub)
            if probe.excess(self.st.pc, Q, self.mbase, m.group) > 0:
                colliding.append((name, stages, Q))
                continue
            trial = self.retimed(name, sub, probe)
            if trial.excess <= 0:
                if accepted is None or trial.timeline.end < accepted.timeline.end - 1e-9:
                    accepted = trial
                n_free += 1
                if trial.timeline.end <= self.tl.end + 1e-9 or n_free >= FREE_VARIANTS:
                    break
            self.restore()  # restore the current times
        if accepted is not None:
            return accepted, None
        return None, self.least_deep(colliding, k0)

    def screen_rows(self, overlay: "_Overlay", sub: list[Move]) -> np.ndarray:
        """The rows of the stages ``sub`` (their times set inside the move's warped span)
        on the current timeline: the move's own rows (the same as its check)."""
        m = self.m
        for x in sub:
            x.w0, x.w1 = self.tl.warp(x.t0), self.tl.warp(x.t1)
        rows = sample_times(m.w0, m.w1, self.n)
        return overlay(sub) if overlay.rows.tolist() == rows.tolist() else \
            positions(self.others + sub, self.st.q_start, rows)

    def least_deep(self, colliding: list[tuple[str, tuple, np.ndarray]], k0: int) -> tuple | None:
        """(rank, name, stages) of the least deep of the variants that collide (their
        screen rows ``colliding``, in STRATEGIES order): each measured with the bound of
        the best before it (a variant that reaches it cannot be better), the first of
        equal ones kept. The times are the current timeline's, as during the screen
        (every retimed trial was restored, none being free)."""
        pc = self.st.pc
        best = None
        for name, stages, Q in colliding:
            if best is not None and pc.torque_active:
                r = self.rank_below(Q, best[0], k0)
                if r is not None:
                    best = (r, name, stages)
                continue
            # the whole excess of each (its rank's second part) when the effort is checked
            stop = best[0][1] if best and not pc.torque_active else np.inf
            e = pc.excess(Q, self.mbase, self.m.group, stop=stop, first=k0).depth
            r = self.rank(Q, e)
            if best is None or _better(r, best[0]):
                best = (r, name, stages)
        return best

    def rank_below(self, Q: np.ndarray, b: tuple[float, float], k0: int) -> tuple[float, float] | None:
        """:meth:`rank` of the rows ``Q`` when it comes before ``b`` (:func:`_better`),
        else None, with the effort checked: the contact part first, measured only until
        it is beyond ``b``'s (then it cannot come before), the whole excess only when the
        contact parts tie, until it reaches ``b``'s, or when it is needed (it comes
        before: measured whole, as :meth:`rank` has it)."""
        pc = self.st.pc
        c = pc.excess(Q, self.mbase, self.m.group, effort=False,
                      stop=math.nextafter(b[0], math.inf) if b[0] > 0 else FIRST_EXCESS).depth
        a0 = max(0.0, c)
        if a0 > b[0]:  # (a stopped check's excess is beyond b[0] already; one that ran is whole)
            return None
        e = pc.excess(Q, self.mbase, self.m.group, stop=b[1] if a0 == b[0] else np.inf, first=k0).depth
        return (a0, e) if a0 < b[0] or e < b[1] else None

    def planned(self, accepted: _Trial | None) -> _Trial | None:
        """The last resort (planner.py): a joint-space path search between the move's
        key poses; its trial if the retimed timeline is free with it, else ``accepted``."""
        from laban.backends.planner import PLANNED, plan_path

        self.restore()  # the current times: the rest of the body as it stands
        sub = plan_path(self.m, self.others, self.st.pc, self.st.q_start, self.tl.warp, self.mbase, self.n)
        trial = self.retimed(PLANNED, sub) if sub else None
        if trial is not None and trial.excess <= 0:
            self.st.unplanned.discard(id(self.m))
            return trial
        self.st.unplanned.add(id(self.m))
        self.restore()
        return accepted

    def screen_rank(self, sub: list[Move], e: float) -> tuple[float, float]:
        """:meth:`rank` of the stages ``sub`` (excess ``e``) on the current timeline's rows."""
        if not self.st.pc.torque_active:
            return (e, e)
        return self.rank(positions(self.others + sub, self.st.q_start, sample_times(self.m.w0, self.m.w1, self.n)), e)

    def stage(self, r0: tuple[float, float], k0: int) -> tuple[Timeline, StagingReport, list[Move] | None]:
        """Returns (timeline, report entry, the stages put in or None); ``r0``: the move's
        rank as it stands (:meth:`rank`), ``k0``: its worst row."""
        m = self.m
        before = m.w1 - m.w0
        accepted, best = self.fixed(k0)
        if accepted is None:  # no fixed staging is free: search a via point; keep it if free or the least deep
            via = via_search(m, self.others, self.st.pc, self.st.q_start, self.tl.warp, self.mbase, self.n)
            if via is not None and (via[0] <= 0 or best is None or _better(self.screen_rank(via[1], via[0]), best[0])):
                trial = self.retimed("via point", via[1])
                if trial.excess <= 0 or best is None or _better(trial.rank, best[0]):
                    accepted = trial
                else:
                    self.restore()
        if accepted is None and best is not None and _better(best[0], r0, 1e-4):
            accepted = self.retimed(best[1], self.variant(best[1], best[2]))
        if self.st.plan and (accepted is None or accepted.excess > 0):  # nothing above frees it: search a path
            accepted = self.planned(accepted)
        if accepted is None:
            return self.tl, StagingReport(m, None, r0[1], before, before), None
        tl = accepted.timeline
        tl.warp, tl.end = self.st.replan(tl.moves)  # the trials after it moved the times
        w0, w1 = _window(accepted.sub)
        # its excess after retiming: the trial's own (the same moves planned again give the
        # same times, so the same rows; a free trial's is 0.0 however it was checked)
        return tl, StagingReport(m, accepted.name, accepted.excess, before, w1 - w0), accepted.sub


def _stage_move(st: Staging, m: Move, tl: Timeline, mbase: dict, r0: tuple[float, float],
                k0: int) -> tuple[Timeline, StagingReport, list[Move] | None]:
    """Staged variants of one colliding move ``m`` (an item of ``tl.moves``; ``r0``: its
    rank, :meth:`_MoveStager.rank`): the timeline kept, the report entry and the moves
    put in (None if nothing)."""
    if m.group in st.pc.split:
        return _MoveStager(st, m, tl, mbase).stage(r0, k0)
    e0 = r0[1]
    before = m.w1 - m.w0
    staged = _arms_aside(st, m, tl, mbase, st.samples(m))
    if staged is not None:
        return staged.timeline, StagingReport(m, staged.strategy, staged.excess, before, m.w1 - m.w0), staged.added
    return tl, StagingReport(m, None, e0, before, before), None


SETTLE_ROUNDS = 3  # re-checks of every staged move on the final timeline


def _checked(pc: PathChecker, originals: list[Move]) -> list[Move]:
    """The moves the path check looks at: arm moves that change the arm noticeably (or
    any arm move while the torso turns under it) and torso turns."""

    def small(x: Move) -> bool:
        return float(np.max(np.abs(x.q1 - x.q0), initial=0.0)) < MIN_MOVE_RAD

    turns = [(x.t0, x.t1) for x in originals if x.group == "torso" and not small(x)]
    out = []
    for m in originals:
        if (m.group not in pc.split and m.group != "torso") or m.t1 - m.t0 <= 1e-9:
            continue  # torso turns: holding arms moved aside (_arms_aside)
        if small(m) and not any(a < m.t1 - 1e-9 and b > m.t0 + 1e-9 for a, b in turns):
            continue  # a small arm move is checked only while the torso turns under it
        out.append(m)
    return out


class _Settler:
    """The sweeps of :func:`avoid_collisions`: per original move, its report entry, what
    made it stage and the moves staging put in for it (by ``id`` of the original move)."""

    def __init__(self, st: Staging, tl: Timeline):
        self.st, self.tl = st, tl
        self.dense_st = replace(st, dense=True)
        self.base: dict | None = None
        self.report: dict[int, StagingReport] = {}
        self.staged_dense: set[int] = set()  # moves staged on the dense rows (the last sweeps) already
        self.first_kind: dict[int, tuple | None] = {}
        self.added: dict[int, list[Move]] = {}
        self.dense_first = True  # the first sweep checks each move on its dense rows first
        self.dense_clean = True  # ... and found every one free there
        self.next: list[Move] = []  # the moves the sweep checks after the one it is at
        if st.span_rows is not None:
            st.span_rows.ahead = self.spans_ahead

    def sweep(self, checked: list[Move]) -> bool:
        """One pass over the checked moves; True if any was (re-)staged."""
        changed = False
        todo = [m for m in checked if not self.settled(m)]  # (only checking m changes whether it is)
        for i, m in enumerate(todo):
            if self.base is None:
                self.base = self.st.pc.base(self.st.q_start)
            self.next = todo[i + 1:]
            changed |= self._check(m)
        self.next = []
        return changed

    def settled(self, m: Move) -> bool:
        """No free variant was found for ``m`` on these rows: nothing new to try."""
        return id(m) in self.report and self.report[id(m)].excess > 0 and \
            (not self.st.dense or id(m) in self.staged_dense)

    def spans_ahead(self, st: Staging) -> list[tuple[float, float, int]]:
        """The spans (w0, w1, rows) :func:`_move_excess` will check, in ``st``'s sampling,
        for the moves the sweep checks next, as the timeline stands (:class:`_SweepRows`)."""
        out = []
        for x in self.next:
            put = self.added.get(id(x)) if x.group in st.pc.split else None
            w0, w1 = _window(put) if put else (x.w0, x.w1)
            out.append((w0, w1, st.samples(x, w1 - w0)))
        return out

    def _check(self, m: Move) -> bool:
        st, tl = self.st, self.tl
        arm = m.group in st.pc.split
        put = self.added.get(id(m))
        if self.dense_first and not put:
            # dense first: a move free on the trajectory's own samples (what the last
            # sweeps check) is free; only one that collides there is checked and staged on
            # the coarse rows. The coarse rows are other times: a contact only they would
            # have seen is one the dense sweeps do not stage either.
            # Until the first move that collides there: staging it will change the
            # timeline, and with it every dense row (then the coarse rows are cheaper).
            # (only whether it is free is asked: the check ends at its first row with an excess)
            if _move_excess(self.dense_st, m, tl.moves, self.base, stop=FIRST_EXCESS)[0].depth <= 0:
                return False
            self.dense_first = self.dense_clean = False
        ex, mbase = _move_excess(st, m, tl.moves, self.base, put if arm else None)
        if ex.depth <= 0:
            return False
        rank = self.rank(m, tl.moves, put if arm else None, ex.depth)
        # A move the coarse rows left sweeping through the body is staged once more on the
        # dense rows: between coarse samples (a hand moves centimetres between them) a via
        # point can look free and not be (Baxter `go`: 0 mm there, 15 mm on the trajectory).
        # Only for contact: an effort is smooth along the move, the coarse rows judge it.
        retry = id(m) in self.report and self.report[id(m)].excess > 0
        if retry:
            self.staged_dense.add(id(m))
            if (ex.kind or ("",))[0] != "contact" and not st.plan:  # the path search looks for holdable ways too
                return False
            kept = (list(tl.moves), tl.warp, tl.end, self.report[id(m)], put)
        self.first_kind.setdefault(id(m), ex.kind)
        if put:  # staged free, but collides on the final timeline: stage anew from the original
            tl.moves = [x for x in tl.moves if not any(x is a for a in put)] + ([m] if arm else [])
            del self.added[id(m)]
            self.report.pop(id(m), None)
            tl.warp, tl.end = st.replan(tl.moves)
            ex2, mbase = _move_excess(st, m, tl.moves, self.base)
            if ex2.depth <= 0:
                return True
            # retried: a staging must beat the one we had (its depth and rank on these rows)
            if retry:
                ex = replace(ex2, depth=ex.depth)
            else:
                ex, rank = ex2, self.rank(m, tl.moves, None, ex2.depth)
        self.tl, entry, put2 = _stage_move(st, m, tl, mbase, rank, ex.row)
        if st.dense:
            self.staged_dense.add(id(m))
        if retry and not _better(self.rank(m, self.tl.moves, put2, entry.excess), rank, 1e-9):
            # no better on the dense rows: the staging we had stays
            self.tl.moves, self.tl.warp, self.tl.end = kept[0], kept[1], kept[2]
            self.report[id(m)] = kept[3]
            if kept[4]:
                self.added[id(m)] = kept[4]
            return False
        self.report[id(m)] = entry
        if put2:
            self.added[id(m)] = put2
        return True

    def rank(self, m: Move, moves: list[Move], subs: list[Move] | None, e: float) -> tuple[float, float]:
        """:meth:`_MoveStager.rank` of ``m`` (or the stages ``subs`` standing for it) on
        the timeline ``moves``, whose excess is ``e``."""
        if not self.st.pc.torque_active:
            return (e, e)
        return (max(0.0, _move_excess(self.st, m, moves, self.base, subs, effort=False)[0].depth), e)

    def final(self, originals: list[Move]) -> list[StagingReport]:
        """The report entries, with what is left measured again on the final timeline."""
        out = []
        for m in originals:
            entry = self.report.get(id(m))
            if entry is None:
                continue
            left = None
            if entry.excess > 0:  # measured again, densely: the depth ROB-W007 reports is the verifier's
                put = self.added.get(id(m)) if m.group in self.st.pc.split else None
                ex = _move_excess(self.st, m, self.tl.moves, self.base, put)[0]
                left = ex.kind
                entry = replace(entry, excess=max(entry.excess, ex.depth))
                if left and left[0] == "effort":
                    entry = replace(entry, contact_left=max(
                        0.0, _move_excess(self.st, m, self.tl.moves, self.base, put, effort=False)[0].depth))
                entry = replace(entry, searched=id(m) in (self.st.unplanned or ()))
            out.append(replace(entry, why=self.first_kind.get(id(m)), left=left))
        return out


def avoid_collisions(robot: Robot, kin, moves: list[Move], q_start: np.ndarray, end: float,
                     vmax: np.ndarray, amax: Any) -> tuple[list[Move], Callable[[float], float], float,
                                                          list[StagingReport]]:
    """Replace colliding arm moves by staged ones (in place of ``moves``' items).

    Staging one move stretches the shared timeline (the retimer's time warp), which shifts
    how the stages of moves staged *earlier* overlap: a move found free can collide again
    on the final timeline. So, after the first sweep, every move is checked again on the
    timeline as it ends up and re-staged from its original form when it collides, until
    nothing changes (at most SETTLE_ROUNDS sweeps).

    Returns (moves, warp, new_end, report): one :class:`StagingReport` per colliding move."""
    pc = path_checker_for(robot, kin)
    if pc is None:
        return (moves, *_replan(moves, end, vmax, amax), [])
    _PLANS.memo = {}
    try:
        return _avoid_collisions(Staging(robot, kin, pc, q_start, end, vmax, amax, span_rows=_SweepRows(q_start)),
                                 moves)
    finally:
        _PLANS.memo = None


def _avoid_collisions(st: Staging, moves: list[Move]) -> tuple[list[Move], Callable[[float], float], float,
                                                               list[StagingReport]]:
    warp, new_end = st.replan(moves)
    pc = st.pc
    settler = _Settler(st, Timeline(moves, warp, new_end))
    originals = sorted(moves, key=lambda x: x.t0)
    checked = _checked(pc, originals)
    changed = False
    for _ in range(1 + SETTLE_ROUNDS):
        swept = settler.sweep(checked)
        settler.dense_first = False  # later rounds re-check on the coarse rows (the timeline changed)
        if not swept:
            break
        changed = True
    # The coarse samples can step over a short sweep through the body that the verifier,
    # checking every 10 ms, finds: every move is checked again on the trajectory's own
    # samples, and one that collides there is staged again, densely. When the first sweep
    # found every move free on those samples and changed nothing, that check is the one
    # just made (the same timeline, the same rows): it is not made again.
    if changed or not settler.dense_clean:
        settler.st = settler.dense_st
        for _ in range(1 + SETTLE_ROUNDS):
            if not settler.sweep(checked):
                break
    _plan_unfreed(settler, checked)
    tl = settler.tl
    tl.warp, tl.end = st.replan(tl.moves)
    return tl.moves, tl.warp, tl.end, settler.final(originals)


def _plan_unfreed(settler: _Settler, checked: list[Move]) -> None:
    """The moves the sweeps left unfree (through the body or past an effort: they would
    be ROB-W007) are staged once more with the path search (planner.py) allowed, on the
    dense rows of the timeline as it ends up, until nothing changes. A gesture whose moves
    all came out free never gets here: its output is the sweeps' own."""
    left = {id(m) for m in checked if id(m) in settler.report and settler.report[id(m)].excess > 0}
    if not left:
        return
    settler.st = replace(settler.dense_st, plan=True, unplanned=set())
    settler.staged_dense -= left
    for _ in range(1 + SETTLE_ROUNDS):
        if not settler.sweep(checked):
            break
