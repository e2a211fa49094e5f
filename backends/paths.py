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
least deep):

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

import copy
import math
import threading
from dataclasses import replace

import numpy as np

from laban.backends.motion import Move, evaluate, plan_timing
from laban.backends.robots import Robot

__all__ = ["PathChecker", "path_checker_for", "avoid_collisions", "MIN_MOVE_RAD", "DEPTH_TOL"]

MIN_MOVE_RAD = 0.25  # [rad] moves whose largest joint change is smaller are not checked (unless the torso turns)
DEPTH_TOL = 0.004  # [m] penetration tolerated (verify tolerates 0.01: margin for tracking)
SAMPLE_DT = 0.04  # [s] between checked configurations of a move, at most
SAMPLE_RAD = 0.1  # [rad] of the move's largest joint change between them, at most
MAX_SAMPLES = 40  # per move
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
M_PER_SHARE = 0.1  # [m] an arm needing 10 % of a joint's effort more than HOLD_SHARE weighs like 10 mm of contact
MEMO_SIZE = 50_000  # remembered contact answers at most (a library gesture needs a few hundred to 2000)
OVERSHOOT = 0.5  # "over": target + 0.5 x the shoulder change; "lift": start - 0.5 x (clipped to the limits)


class PathChecker:
    """Collision queries on the verifier's MuJoCo model, in the compiler's joint order."""

    def __init__(self, robot: Robot, kin):
        from laban.backends.verify.render import select_gl

        select_gl()  # MUJOCO_GL is fixed when mujoco is imported: keep offscreen rendering possible later
        import mujoco

        from laban.backends.verify.model import sim_model_for

        self._mj = mujoco
        self._memo: dict[bytes, tuple] = {}  # configuration -> contacts (see contacts())
        sm = sim_model_for(robot)
        m = copy.copy(sm.model)  # our own copy: contacts enabled, the verifier's left as is
        m.opt.disableflags = int(m.opt.disableflags) & ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        self.m, self.d = m, mujoco.MjData(m)
        self.qpos_adr = np.asarray(sm.qpos_adr)
        self.kin_idx = np.array([kin.index[j] for j in sm.joints])
        self.geom_body = list(sm.geom_body)
        self.rest_depth = dict(sm.rest_depth)
        self.active = m.ngeom > 1
        # bodies moved by each group's joints
        jname = {m.jnt_bodyid[j]: m.joint(j).name for j in range(m.njnt)}
        self.body_groups: dict[str, set[str]] = {}
        gj = {g: set(js) for g, js in robot.groups.items()}
        for b in range(m.nbody):
            name = m.body(b).name
            anc, k = set(), b
            while k > 0:
                for j in range(m.body_jntnum[k]):
                    anc.add(m.joint(m.body_jntadr[k] + j).name)
                k = m.body_parentid[k]
            self.body_groups[name] = {g for g, js in gj.items() if js & anc}
        del jname
        self.split = _split_arm_joints(robot, kin)
        self.rest = kin.rest.copy()
        self.lower, self.upper = np.asarray(kin.lower, float).copy(), np.asarray(kin.upper, float).copy()
        self.side, self.vias = _table_poses(robot, self.split)
        self._torque_setup(robot, kin)

    def _torque_setup(self, robot: Robot, kin) -> None:
        """Gravity torque as a second obstacle: a configuration whose gravity takes more
        than HOLD_SHARE of a joint's effort counts as an excess of (share - HOLD_SHARE) x
        M_PER_SHARE metres. Only on robots where some arm configuration needs that
        (measured at construction on quasi-random arm poses): elsewhere it costs nothing."""
        from laban.backends.dynamics import HOLD_SHARE, dynamics_for

        self.dyn = dynamics_for(robot, kin.joint_names)
        self.t_idx = self.dyn.usable_idx
        self.hold_share = HOLD_SHARE
        joint_group = {j: g for g, js in robot.groups.items() for j in js}
        names = kin.joint_names
        self.t_group = [joint_group.get(names[i]) for i in self.t_idx]
        self.joint_names = list(names)
        self.worst_kind = None
        self.torque_active = False
        if not len(self.t_idx):
            return
        rng = np.random.default_rng(0)
        arm_idx = [kin.index[j] for g in ("right_arm", "left_arm") for j in robot.groups.get(g, ())]
        for _ in range(64):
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
        for pair, dc in self.contacts(q_kin):
            base[pair] = max(base.get(pair, 0.0), dc)
        if self.torque_active:
            for k, sh in enumerate(self.shares(q_kin)):
                key = ("torque", int(self.t_idx[k]))
                base[key] = max(base.get(key, 0.0), float(sh))
        return base

    def contacts(self, q_kin: np.ndarray) -> list[tuple[tuple[str, str], float]]:
        """(link pair, penetration depth [m]) of every contact at ``q_kin`` (compiler order).

        Remembered per configuration until :meth:`forget` (the compiler calls it after
        each gesture): a compile asks for the same configurations again and again (the
        key poses as baselines of every move and check, the rows of a move on a timeline
        that staging did not change, the settle rounds), about 40 % of its queries on the
        library. The answer is a function of the configuration alone, so it is the same."""
        key = q_kin.tobytes()
        hit = self._memo.get(key)
        if hit is not None:
            return list(hit)
        out = self._contacts(q_kin)
        if len(self._memo) >= MEMO_SIZE:
            self._memo.clear()
        self._memo[key] = tuple(out)
        return out

    def forget(self) -> None:
        """Drop the remembered contacts and gravity shares (end of a compile)."""
        self._memo.clear()
        self.dyn.forget()

    def _contacts(self, q_kin: np.ndarray) -> list[tuple[tuple[str, str], float]]:
        mj, m, d = self._mj, self.m, self.d
        d.qpos[self.qpos_adr] = q_kin[self.kin_idx]
        mj.mj_kinematics(m, d)
        mj.mj_collision(m, d)
        n = d.ncon
        if not n:
            return []
        depth = -d.contact.dist[:n]
        geoms = d.contact.geom[:n]
        out = []
        for c in np.nonzero(depth > 0)[0]:
            b1, b2 = self.geom_body[geoms[c, 0]], self.geom_body[geoms[c, 1]]
            out.append(((b1, b2) if b1 <= b2 else (b2, b1), float(depth[c])))
        return out

    def base(self, q_start: np.ndarray) -> dict:
        """Penetration present at rest or at the gesture's start: only deeper counts (as in
        verify); and the gravity shares of the start."""
        return self.add_baseline(dict(self.rest_depth), q_start)

    def excess(self, Q: np.ndarray, base: dict, group: str | None = None, stop: float = np.inf,
               first: int | None = None) -> tuple[float, int]:
        """Largest penetration beyond ``base`` + DEPTH_TOL over the configurations ``Q``,
        counting only contacts that involve a body moved by ``group`` (None: any), and the
        row where it is. Stops early once it reaches ``stop``; row ``first`` is checked first.
        ``worst_kind`` tells what the worst was: ("contact", link pair) or ("effort", joint,
        gravity share of its effort)."""
        self.worst_kind = None
        worst, at = 0.0, -1
        order = range(len(Q)) if first is None else [first, *(k for k in range(len(Q)) if k != first)]
        for k in order:
            for pair, dc in self.contacts(Q[k]):
                e = dc - DEPTH_TOL - base.get(pair, 0.0)
                if e <= worst:
                    continue
                if group is not None and group not in self.body_groups.get(pair[0], ()) \
                        and group not in self.body_groups.get(pair[1], ()):
                    continue
                worst, at = e, k
                self.worst_kind = ("contact", pair)
            if self.torque_active:
                for j, sh in enumerate(self.shares(Q[k])):
                    if group is not None and self.t_group[j] != group:
                        continue
                    e = (sh - max(self.hold_share, base.get(("torque", int(self.t_idx[j])), 0.0))) * M_PER_SHARE
                    if e > worst:
                        worst, at = e, k
                        self.worst_kind = ("effort", self.joint_names[int(self.t_idx[j])], float(sh))
            if worst >= stop:
                break
        return worst, at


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
    """Cached per robot and thread (MjData is scratch space); None when the model has no shapes."""
    key = (id(robot), threading.get_ident())
    hit = _CACHE.get(key)
    if hit is None or hit[0] is not robot:
        # A model MuJoCo rejects is a located error (ROB-E013, exit 2), not a silently
        # skipped path check.
        with _LOCK:  # building the shared MuJoCo model is not re-entrant
            pc = PathChecker(robot, kin)
        hit = (robot, pc if pc is not None and pc.active and pc.split else None)
        _CACHE[key] = hit
    return hit[1]


def _staged(m: Move, name: str, stages, split, rest: np.ndarray, lower: np.ndarray, upper: np.ndarray,
            side: dict | None = None) -> list[Move]:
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


def _times(w0: float, w1: float, n: int) -> np.ndarray:
    return w0 + (w1 - w0) * (np.arange(1, n + 1) / (n + 1))


def _n_samples(m: Move) -> int:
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


def _arms_aside(robot: Robot, kin, pc: PathChecker, m: Move, moves: list[Move], q_start: np.ndarray, end: float,
                vmax: np.ndarray, amax: np.ndarray, mbase: dict, n: int, warp):
    """A torso (or head) move that sweeps an arm through the body: the arms that hold
    during it move their upper arm out to the side (the seed table's `left low` /
    `right low` shoulder solution) over its first half and back over its second half.
    One arm at a time, then both; returns (moves, warp, new_end, strategy, excess, added
    moves) for the first free variant, else None."""
    holding = []
    for g in pc.split:
        if g not in pc.side or any(x.group == g and x.t0 < m.t1 - 1e-9 and x.t1 > m.t0 + 1e-9 for x in moves):
            continue
        holding.append(g)
    if not holding:
        return None
    tries = [[g] for g in holding] + ([holding] if len(holding) > 1 else [])
    T = m.t1 - m.t0
    tm = m.t0 + 0.5 * T
    for gs in tries:
        sub = []
        for g in gs:
            idx = np.array([kin.index[j] for j in robot.groups[g]])
            S = pc.split[g][0]
            q_hold, _ = evaluate(moves, q_start, np.array([m.w0]))
            q_hold = q_hold[0][idx[S]]
            q_side = min(pc.side[g], key=lambda c: float(np.sum((c - q_hold) ** 2)))
            q_side = np.clip(q_side, pc.lower[idx[S]], pc.upper[idx[S]])
            sub.append(Move(g, idx[S], m.t0, tm, q_hold.copy(), q_side.copy(), m.cause, staged="arm aside"))
            sub.append(Move(g, idx[S], tm, m.t1, q_side.copy(), q_hold.copy(), m.cause, staged="arm aside"))
        trial = moves + sub
        t_warp, t_end = _replan(trial, end, vmax, amax)
        Q, _ = evaluate(trial, q_start, _times(t_warp(m.t0), t_warp(m.t1), n))
        e, _ = pc.excess(Q, mbase, None)
        if e <= 0:
            return trial, t_warp, t_end, "arms aside" if len(gs) > 1 else f"{gs[0]} aside", e, sub
    warp, _ = _replan(moves, end, vmax, amax)  # restore the current times
    # Last resort: a searched via point for each holding arm in turn (_via_search), the
    # arm leaving its held pose and coming back to it across the turn.
    trial, sub = list(moves), []
    for g in holding:
        idx = np.array([kin.index[j] for j in robot.groups[g]])
        q_hold = evaluate(moves, q_start, np.array([m.w0]))[0][0][idx]
        hold = Move(g, idx, m.t0, m.t1, q_hold.copy(), q_hold.copy(), m.cause)
        hold.w0, hold.w1 = m.w0, m.w1
        found = _via_search(hold, trial, pc, q_start, warp, mbase, n)
        if found is None:
            continue
        Q, _ = evaluate(trial, q_start, _times(m.w0, m.w1, n))
        e_now, _ = pc.excess(Q, mbase, g)
        if found[0] < e_now - 1e-4:
            trial += found[1]
            sub += found[1]
    if sub:
        t_warp, t_end = _replan(trial, end, vmax, amax)
        Q, _ = evaluate(trial, q_start, _times(t_warp(m.t0), t_warp(m.t1), n))
        e, _ = pc.excess(Q, mbase, None)
        if e <= 0:
            return trial, t_warp, t_end, "via point", e, sub
        _replan(moves, end, vmax, amax)
    return None


def _move_excess(pc: PathChecker, m: Move, moves: list[Move], q_start: np.ndarray, base: dict,
                 subs: list[Move] | None = None) -> tuple[float, int, dict]:
    """Excess penetration [m] on the current timeline over ``m``'s warped span (or the
    span of the stages ``subs`` standing for it), counting contacts of ``m``'s group (any,
    for a torso move), beyond what the span's two end poses already have (a key pose that
    collides, ROB-W005, is the key pose's); the row where it is and that baseline."""
    w0, w1 = _window(subs) if subs else (m.w0, m.w1)
    n = _n_samples(m)
    Q, _ = evaluate(moves, q_start, np.concatenate([[w0], _times(w0, w1, n), [w1]]))
    mbase = dict(base)
    for q in (Q[0], Q[-1]):
        pc.add_baseline(mbase, q)
    e, k = pc.excess(Q[1:-1], mbase, m.group if m.group in pc.split else None)
    return e, k, mbase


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
        self.Q, _ = evaluate(self.rest, q_start, rows)
        self.rest_cols = set().union(*(map(int, x.idx) for x in self.rest)) if self.rest else set()

    def __call__(self, sub: list[Move]) -> np.ndarray:
        own = self.same + sub
        cols = sorted(set().union(*(map(int, x.idx) for x in own))) if own else []
        if self.rest_cols.intersection(cols) or self.times != [(x.w0, x.w1) for x in self.rest]:
            return evaluate(self.others + sub, self.q_start, self.rows)[0]
        Qg, _ = evaluate(own, self.q_start, self.rows)
        Q = self.Q.copy()
        Q[:, cols] = Qg[:, cols]
        return Q


VIA_ROUNDS = 4  # cross-entropy rounds of the via-point search
VIA_SAMPLES = 16  # candidate via points per round
VIA_ELITE = 4


def _via_search(m: Move, others: list[Move], pc: PathChecker, q_start: np.ndarray, warp, mbase: dict,
                n: int) -> tuple[float, list[Move]] | None:
    """The last resort for an arm move no fixed staging frees: a via point for all of the
    arm's joints, found by a small cross-entropy search (seeded, so compiles repeat
    exactly). The arm goes to the via point over the first half of the span and on to its
    target over the second, both minimum-jerk, inside the joint limits. The first
    candidates are the midpoint, the side pose (`left low` / `right low`) and the seed
    table's poses that hold the hand clear of the body (_table_poses); then the search
    spreads around the best with a quarter of each joint's range; each round keeps the
    least colliding few (then the nearest to the straight move among the free ones). Returns (excess, stages) of the
    best candidate, or None."""
    lo, hi = pc.lower[m.idx], pc.upper[m.idx]
    mid = 0.5 * (m.q0 + m.q1)
    S = pc.split[m.group][0]
    starts = [mid]
    for c in pc.side.get(m.group, ()):
        v = mid.copy()
        v[S] = c
        starts.append(v)
    starts += [np.clip(c, lo, hi) for c in pc.vias.get(m.group, ())]
    rng = np.random.default_rng(len(m.idx) * 7919 + int(round(1000 * (m.t1 - m.t0))))
    mean = starts[0]
    sigma = np.minimum(0.25 * (hi - lo), 0.8)
    tm = m.t0 + 0.5 * (m.t1 - m.t0)

    def stages(v: np.ndarray) -> list[Move]:
        sub = [Move(m.group, m.idx, m.t0, tm, m.q0.copy(), v.copy(), m.cause, staged="via point"),
               Move(m.group, m.idx, tm, m.t1, v.copy(), m.q1.copy(), m.cause, staged="via point")]
        for x in sub:
            x.w0, x.w1 = warp(x.t0), warp(x.t1)
        return sub

    rows = _times(m.w0, m.w1, n)
    overlay = _Overlay(others, m.group, q_start, rows)
    best: tuple[float, float, np.ndarray] | None = None  # (excess, detour, via)
    for rnd in range(VIA_ROUNDS):
        cands = list(starts) if rnd == 0 else []
        cands += [np.clip(mean + sigma * rng.standard_normal(len(m.idx)), lo, hi) for _ in range(VIA_SAMPLES)]
        scored = []
        for v in cands:
            Q = overlay(stages(v))
            e, _ = pc.excess(Q, mbase, m.group, stop=best[0] if best and best[0] > 0 else np.inf)
            detour = float(np.linalg.norm(v - mid))
            scored.append((e, detour, v))
        scored.sort(key=lambda x: (max(x[0], 0.0), x[1]))
        if best is None or (max(scored[0][0], 0.0), scored[0][1]) < (max(best[0], 0.0), best[1]):
            best = scored[0]
        elite = np.array([x[2] for x in scored[:VIA_ELITE]])
        mean = elite.mean(axis=0)
        sigma = np.maximum(elite.std(axis=0), 0.02)
        if best[0] <= 0 and rnd >= 1:
            break
    if best is None:
        return None
    return best[0], stages(best[2])


def _stage_move(robot: Robot, kin, pc: PathChecker, m: Move, moves: list[Move], q_start: np.ndarray, end: float,
                vmax: np.ndarray, amax: np.ndarray, warp, new_end: float, mbase: dict, e0: float, k0: int):
    """Staged variants of one colliding move ``m`` (an item of ``moves``). Returns
    (moves, warp, new_end, report entry, added) where the entry is (m, strategy or None,
    residual excess, duration before, after) and ``added`` the moves put in: the stages
    that replace an arm move, the arms-aside moves beside a torso move; None if nothing."""
    n = _n_samples(m)
    before = m.w1 - m.w0
    if m.group not in pc.split:
        staged = _arms_aside(robot, kin, pc, m, moves, q_start, end, vmax, amax, mbase, n, warp)
        if staged is not None:
            moves, warp, new_end, name, e, added = staged
            return moves, warp, new_end, (m, name, e, before, m.w1 - m.w0), added
        return moves, warp, new_end, (m, None, e0, before, before), None
    others = [x for x in moves if x is not m]

    def retimed(sub: list[Move]):
        """The timeline with ``sub`` in place of ``m``, retimed; excess over the stages' span."""
        trial = others + sub
        t_warp, t_end = _replan(trial, end, vmax, amax)
        Q, _ = evaluate(trial, q_start, _times(*_window(sub), n))
        return pc.excess(Q, mbase, m.group)[0], trial, t_warp, t_end

    best = None  # (excess, name, stages)
    accepted = None
    n_free = 0
    overlay = _Overlay(others, m.group, q_start, _times(m.w0, m.w1, n))
    for name, stages in STRATEGIES:
        sub = _staged(m, name, stages, pc.split[m.group], pc.rest, pc.lower, pc.upper, pc.side)
        if not sub:
            continue
        # screen the variant on the current timeline (the stages inside the move's
        # warped span); only a variant that passes is retimed and checked again
        for x in sub:
            x.w0, x.w1 = warp(x.t0), warp(x.t1)
        Q = overlay(sub) if overlay.rows.tolist() == _times(m.w0, m.w1, n).tolist() else \
            evaluate(others + sub, q_start, _times(m.w0, m.w1, n))[0]  # the same rows as the check
        e, _ = pc.excess(Q, mbase, m.group, stop=best[0] if best else np.inf, first=k0)
        if e <= 0:
            e, trial, t_warp, t_end = retimed(sub)
            if e <= 0:
                if accepted is None or t_end < accepted[4] - 1e-9:
                    accepted = (name, sub, trial, t_warp, t_end)
                n_free += 1
                if t_end <= new_end + 1e-9 or n_free >= FREE_VARIANTS:
                    break
            warp, new_end = _replan(moves, end, vmax, amax)  # restore the current times
            continue
        if best is None or e < best[0]:
            best = (e, name, stages)
    if accepted is None:  # no fixed staging is free: search a via point; keep it if free or the least deep
        via = _via_search(m, others, pc, q_start, warp, mbase, n)
        if via is not None and (via[0] <= 0 or best is None or via[0] < best[0]):
            sub = via[1]
            e, trial, t_warp, t_end = retimed(sub)
            if e <= 0 or best is None or e < best[0]:
                accepted = ("via point", sub, trial, t_warp, t_end)
            else:
                warp, new_end = _replan(moves, end, vmax, amax)
    if accepted is None and best is not None and best[0] < e0 - 1e-4:
        e, name, stages = best
        sub = _staged(m, name, stages, pc.split[m.group], pc.rest, pc.lower, pc.upper, pc.side)
        _, trial, t_warp, t_end = retimed(sub)
        accepted = (name, sub, trial, t_warp, t_end)
    if accepted is None:
        return moves, warp, new_end, (m, None, e0, before, before), None
    name, sub, moves, warp, new_end = accepted
    warp, new_end = _replan(moves, end, vmax, amax)  # the trials after it moved the times
    w0, w1 = _window(sub)
    Q, _ = evaluate(moves, q_start, _times(w0, w1, n))
    e, _ = pc.excess(Q, mbase, m.group)  # after retiming
    return moves, warp, new_end, (m, name, e, before, w1 - w0), sub


SETTLE_ROUNDS = 3  # re-checks of every staged move on the final timeline


def avoid_collisions(robot: Robot, kin, moves: list[Move], q_start: np.ndarray, end: float,
                     vmax: np.ndarray, amax: np.ndarray):
    """Replace colliding arm moves by staged ones (in place of ``moves``' items).

    Staging one move stretches the shared timeline (the retimer's time warp), which shifts
    how the stages of moves staged *earlier* overlap: a move found free can collide again
    on the final timeline. So, after the first sweep, every move is checked again on the
    timeline as it ends up and re-staged from its original form when it collides, until
    nothing changes (at most SETTLE_ROUNDS sweeps).

    Returns (moves, warp, new_end, report) where ``report`` lists, per colliding move,
    (original move, strategy name or None when no variant helped, residual excess depth
    [m] (0 = free), warped duration before, warped duration after [s], what made it stage,
    what is left (``PathChecker.worst_kind``; None when free))."""
    pc = path_checker_for(robot, kin)
    if pc is None:
        return (moves, *_replan(moves, end, vmax, amax), [])
    _PLANS.memo = {}
    try:
        return _avoid_collisions(robot, kin, pc, moves, q_start, end, vmax, amax)
    finally:
        _PLANS.memo = None
        pc.forget()  # the gesture's configurations (key poses included) are of no use to the next one


def _avoid_collisions(robot: Robot, kin, pc: PathChecker, moves: list[Move], q_start: np.ndarray, end: float,
                      vmax: np.ndarray, amax: np.ndarray):
    warp, new_end = _replan(moves, end, vmax, amax)
    base = None
    report: dict[int, tuple] = {}  # id(original move) -> its report entry
    first_kind: dict[int, tuple | None] = {}  # id(original move) -> what made it stage (PathChecker.worst_kind)
    added: dict[int, list[Move]] = {}  # id(original move) -> the moves staging put in for it
    originals = sorted(moves, key=lambda x: x.t0)

    def small(x: Move) -> bool:
        return float(np.max(np.abs(x.q1 - x.q0), initial=0.0)) < MIN_MOVE_RAD

    turns = [(x.t0, x.t1) for x in originals if x.group == "torso" and not small(x)]
    for rnd in range(1 + SETTLE_ROUNDS):
        changed = False
        for m in originals:
            if (m.group not in pc.split and m.group != "torso") or m.t1 - m.t0 <= 1e-9:
                continue  # torso turns: holding arms moved aside (_arms_aside)
            if small(m) and not any(a < m.t1 - 1e-9 and b > m.t0 + 1e-9 for a, b in turns):
                continue  # a small arm move is checked only while the torso turns under it
            if id(m) in report and report[id(m)][2] > 0:
                continue  # no free variant was found for it: nothing new to try
            if base is None:
                base = pc.base(q_start)
            arm = m.group in pc.split
            put = added.get(id(m))
            e0, k0, mbase = _move_excess(pc, m, moves, q_start, base, put if arm else None)
            if e0 <= 0:
                continue
            first_kind.setdefault(id(m), pc.worst_kind)
            changed = True
            if put:  # staged free, but collides on the final timeline: stage anew from the original
                moves = [x for x in moves if not any(x is a for a in put)] + ([m] if arm else [])
                del added[id(m)]
                report.pop(id(m), None)
                warp, new_end = _replan(moves, end, vmax, amax)
                e0, k0, mbase = _move_excess(pc, m, moves, q_start, base)
                if e0 <= 0:
                    continue
            moves, warp, new_end, entry, put = _stage_move(robot, kin, pc, m, moves, q_start, end, vmax, amax,
                                                           warp, new_end, mbase, e0, k0)
            report[id(m)] = entry
            if put:
                added[id(m)] = put
        if not changed:
            break
    warp, new_end = _replan(moves, end, vmax, amax)
    out = []
    for m in originals:
        if id(m) not in report:
            continue
        entry = report[id(m)]
        left = None
        if entry[2] > 0:  # what is left: measured again on the final timeline
            _move_excess(pc, m, moves, q_start, base, added.get(id(m)) if m.group in pc.split else None)
            left = pc.worst_kind
        out.append((*entry, first_kind.get(id(m)), left))
    return moves, warp, new_end, out
