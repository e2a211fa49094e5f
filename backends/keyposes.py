"""Key poses the robot can take: free of self-collision and holdable within its effort.

The IK (kinematics.py) points each segment where the score says, with no idea of the
body around it or of the actuators: crossed forearms pass through each other, a hand on
the belly goes into it, and on a robot with weak shoulders (TALOS: 22.3 N m at
``arm_*_2_joint``, 27.6 N m needed to hold a straight arm level) an arm held out sags as
soon as the controller saturates. Such a key pose must not leave the compiler as it is:
on a real robot it is the arm pressed into the body, or a motor at its limit.

:func:`free_key_pose` checks a solved key pose on the verifier's collision model (beyond
the contact the gesture's start or the rest pose already has) and against the static
gravity torque of every actuated joint (pinocchio, ``dynamics.py``; a pose is holdable
when gravity takes at most ``HOLD_SHARE`` of each joint's URDF effort). When something is
wrong it tries, in order:

1. the other solutions of the arms' (upper arm, forearm) direction pairs (the seed
   table's alternatives, then a few re-seeded IK solves), kept if no direction error
   grows by more than ``KEY_POSE_EXTRA_DEG``;
2. on robots whose description allows it (``[reach] collision_tilt_deg``), targets tilted
   5 / 10 / 15 / 20 / 30 / 45 / 60 deg off their symbols (six directions around the
   target up to 20 deg, twelve beyond; a target the arm cannot reach is tilted about
   where the arm points), one segment at a time and then each segment's most helpful
   tilt together, smallest tilt first. Only the groups with a link in the contact or an
   overloaded joint move (an arm that holds keeps its values); of the tilts of one size
   that work, the one nearest the previous key pose is kept. The head is tilted like an
   arm (a head looking down into a torso column or a raised arm); a torso turn is not:
   it is a joint value, not a direction, and the arms it carries are tilted instead.

A tilt past about 22 deg reads as a neighbouring direction: the compiler says so
(ROB-W008) and the symbol's fidelity status is ``blocked``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from laban.backends.contact import DEPTH_TOL, excess
from laban.backends.dynamics import HOLD_SHARE, M_PER_SHARE, dynamics_for
from laban.backends.geometry import cross3
from laban.backends.memo import MemoPerOwner
from laban.backends.kinematics import KEY_POSE_ITERATIONS, KEY_POSE_TOL, Kinematics
from laban.backends.robots import Robot
from laban.backends.seeds import SeedTable, angle_deg, ik_starts, nearest_index

__all__ = ["FreedPose", "free_key_pose", "KEY_POSE_EXTRA_DEG", "TILT_TIERS_DEG"]

KEY_POSE_EXTRA_DEG = 0.5  # [deg] extra direction error allowed to pick a collision-free key pose
TILT_TIERS_DEG = (5.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0)  # tried in turn, up to the robot's collision_tilt_deg
_RESEEDS = 6  # quasi-random IK starts per arm tried when the table's alternatives all touch
SAME_SOLUTION_RAD = 0.05  # [rad] an alternative within this of the solution we have is that solution
REACHED_DEG = 1.0  # [deg] a target solved within this is tilted about itself, else about where the segment points
TILTABLE = ("head", "right_arm", "right_forearm", "left_arm", "left_forearm")  # the columns a tilt may move


@dataclass
class FreedPose:
    """The key pose kept, the columns that left their symbol by more than
    KEY_POSE_EXTRA_DEG ({column: extra degrees}, for ROB-W008) and why, per column: the
    words that end "... off its direction to ...", e.g. "avoid a self-collision"."""

    q: np.ndarray
    moved: dict[str, float] = field(default_factory=dict)
    why: dict[str, str] = field(default_factory=dict)  # {column: reason} for the moved columns


_GROUPS: "dict[tuple[int, int, int], tuple[Robot, object, list, list, list, list]]" = {}


def _joint_groups(robot: Robot, names: list[str], dyn) -> tuple[list, list]:
    """Per joint (``names`` order) its group, and the group of each effort-limited joint
    (``dyn.usable_idx`` order): what depends on the robot alone, built once per robot
    instead of once per key pose."""
    key = (id(robot), id(names), id(dyn))  # (dynamics_for: one per robot and thread; names: the model's list)
    hit = _GROUPS.get(key)
    if hit is None or hit[0] is not robot or hit[1] is not dyn or hit[4] is not names or hit[5] != names:
        joint_group = {j: g for g, js in robot.groups.items() for j in js}
        per_joint = [joint_group.get(j) for j in names]
        hit = (robot, dyn, per_joint, [per_joint[i] for i in dyn.usable_idx], names, list(names))
        _GROUPS[key] = hit
    return hit[2], hit[3]


# the contact baseline of a key pose's check per base configuration (every key pose of a
# gesture is judged against its start's): read-only dicts, per path checker
_bases = MemoPerOwner("key-pose baselines", 256)


def _baseline(pc, q_base: np.ndarray) -> dict:
    """``pc.base(q_base)``, remembered on the configuration's bytes (callers only read it)."""
    memo = _bases(pc)
    key = np.asarray(q_base, float).tobytes()
    hit = memo.get(key)
    if hit is None:
        hit = pc.base(q_base)
        memo.put(key, hit)
    return hit


class _PoseCheck:
    """What is wrong with a configuration: contact deeper than the baseline allows [m]
    and gravity torque beyond HOLD_SHARE of a joint's effort [share of the effort]."""

    def __init__(self, robot: Robot, kin: Kinematics, q_base: np.ndarray):
        from laban.backends.paths import path_checker_for

        self.robot = robot
        self.tol = DEPTH_TOL
        self.pc = path_checker_for(robot, kin)
        self.base = _baseline(self.pc, q_base) if self.pc is not None else {}
        self.dyn = dynamics_for(robot, kin.joint_names)
        self.names = kin.joint_names
        self.joint_group, self.usable_groups = _joint_groups(robot, kin.joint_names, self.dyn)
        self.usable = self.dyn.usable_idx

    def collision(self, q: np.ndarray, group: str | None = None) -> float:
        """The deepest excess over ``q``'s contacts (of pairs ``group`` moves), else 0.0:
        ``max([excesses] + [0.0])``, as a running maximum (the same float)."""
        if self.pc is None:
            return 0.0
        cm, base, tol = self.pc.contact, self.base, self.tol
        c = 0.0
        for pair, dc in self.pc.contacts(q):
            if group is None or cm.moves_with(pair, group):
                e = excess(dc, pair, base, tol)
                if e > c:
                    c = e
        return c

    def overload(self, q: np.ndarray, group: str | None = None) -> float:
        """The largest gravity share beyond HOLD_SHARE (of ``group``'s joints), else 0.0:
        ``max(np.max(shares - HOLD_SHARE, initial=0.0), 0.0)`` on floats (the same float)."""
        if not len(self.usable):
            return 0.0
        o = 0.0
        for sh, g in zip(self.dyn.effort_shares(q).tolist(), self.usable_groups):
            if group is None or g == group:
                d = sh - HOLD_SHARE
                if d > o:
                    o = d
        return o

    def badness(self, q: np.ndarray, group: str | None = None) -> float:
        return max(self.collision(q, group) / M_PER_SHARE, self.overload(q, group))

    def badness_of(self, q: np.ndarray, group: str) -> tuple[float, float]:
        """``(badness(q, group), badness(q))`` in one pass over ``q``'s contacts and
        gravity shares (the same floats: running maxima of the same differences)."""
        cg = cw = og = ow = 0.0
        if self.pc is not None:
            cm, base, tol = self.pc.contact, self.base, self.tol
            for pair, dc in self.pc.contacts(q):
                e = excess(dc, pair, base, tol)
                if e > cw:
                    cw = e
                if e > cg and cm.moves_with(pair, group):
                    cg = e
        if len(self.usable):
            for sh, g in zip(self.dyn.effort_shares(q).tolist(), self.usable_groups):
                d = sh - HOLD_SHARE
                if d > ow:
                    ow = d
                if d > og and g == group:
                    og = d
        return max(cg / M_PER_SHARE, og), max(cw / M_PER_SHARE, ow)

    def involved(self, q: np.ndarray) -> set[str]:
        """Groups with a link in a contact, or an overloaded joint."""
        out: set[str] = set()
        if self.pc is not None:
            bg = self.pc.body_groups
            for pair, dc in self.pc.contacts(q):
                if excess(dc, pair, self.base, self.tol) > 0.0:
                    out |= bg.get(pair[0], set()) | bg.get(pair[1], set())
        if len(self.usable):
            for i, s in zip(self.usable, self.dyn.effort_shares(q)):
                if s > HOLD_SHARE and self.joint_group[i]:
                    out.add(self.joint_group[i])
        return out

    def why(self, q: np.ndarray, group: str | None = None) -> str:
        """What is wrong with ``q`` (with the links / joints of ``group``, if given)."""
        parts = []
        if self.collision(q, group) > 0.0:
            parts.append("avoid a self-collision")
        if self.overload(q, group) > 0.0:
            sh = self.dyn.effort_shares(q)
            if group is not None:
                sh = np.where([self.joint_group[i] == group for i in self.usable], sh, -1.0)
            k = int(np.argmax(sh))
            i = self.usable[k]
            parts.append(f"hold it within {self.names[i]}'s effort ({sh[k] * self.dyn.effort[i]:.1f} N m "
                         f"needed, {self.dyn.effort[i]:.1f} N m)")
        return " and ".join(parts)


def free_key_pose(robot: Robot, kin: Kinematics, table: SeedTable, targets: dict[str, np.ndarray],
                  q: np.ndarray, q_prev: np.ndarray, fixed: list[str], weights,
                  q_base: np.ndarray) -> FreedPose:
    """The key pose ``q`` (solved for ``targets``), or the nearest one that neither
    self-collides beyond the contact ``q_base`` already has nor needs more than
    HOLD_SHARE of a joint's effort to hold (see the module's docstring). The gesture's
    start pose, whose contact is tolerated, is its own ``q_base``: only its effort is
    freed, and no deeper into the body than it is."""
    check = _PoseCheck(robot, kin, q_base)
    if check.badness(q) <= 0.0:
        return FreedPose(q)
    search = _Search(robot, kin, table, targets, q, q_prev, fixed, weights, check)
    found = search.alternatives() or search.tilted()
    if found is not None:
        return found
    kin.set_q(q)
    return FreedPose(q)


# candidate solves remembered per kinematic model (the library: ~700)
_solve_memo = MemoPerOwner("freeing solves", 4096)


class _Search:
    """The search of :func:`free_key_pose` for one key pose ``q``."""

    def __init__(self, robot: Robot, kin: Kinematics, table: SeedTable, targets: dict[str, np.ndarray],
                 q: np.ndarray, q_prev: np.ndarray, fixed: list[str], weights, check: _PoseCheck):
        self.robot, self.kin, self.table, self.targets = robot, kin, table, targets
        self.q, self.q_prev, self.fixed, self.weights, self.check = q, q_prev, fixed, weights, check
        self.cols = list(targets)
        self.err0 = self.errors(q)

    def errors(self, qq: np.ndarray) -> np.ndarray:
        """Each column's direction error [deg] at ``qq``: ``angle_deg(segment_vector(c),
        target)``, on floats (Kinematics.errors_deg: the same bits,
        tests/test_backends_kinematics_floats.py)."""
        self.kin.set_q(qq)
        return np.array(list(self.kin.errors_deg(self.targets).values()))

    def solve(self, seed: np.ndarray, targets: dict[str, np.ndarray], posture: np.ndarray) -> np.ndarray:
        """The IK solve of a candidate, remembered per kinematic model on everything it reads
        (a key pose freed again from another pose seeds the table's alternatives the same
        way: ``hungry`` solved 12 of its 156 candidates twice). A hit leaves the model where
        it was: every caller sets the configuration it measures."""
        key = (seed.tobytes(), tuple((c, np.asarray(t, float).tobytes()) for c, t in targets.items()),
               posture.tobytes(), tuple(self.fixed), None if self.weights is None else tuple(self.weights.items()))
        memo = _solve_memo(self.kin)
        alt = memo.get(key)
        if alt is None:
            alt = self.kin.solve(seed, targets, fixed=self.fixed, posture=posture, iterations=KEY_POSE_ITERATIONS,
                                 tol=KEY_POSE_TOL, weights=self.weights)
            memo.put(key, alt.copy())
            return alt
        return alt.copy()

    def freed(self, alt: np.ndarray, extra: np.ndarray) -> FreedPose:
        moved = _moved(self.cols, extra)
        check, q = self.check, self.q
        why = {c: check.why(q, self.robot.group_of_column(c)) or check.why(q) for c in moved}
        return FreedPose(alt, moved, why)

    # -- 1. the other solutions of the arms' direction pairs -------------------------------
    def _candidates(self, side: str) -> tuple[list[int], list[np.ndarray]] | None:
        up, fo = f"{side}_arm", f"{side}_forearm"
        arm = self.table.arms.get(up)
        if arm is None or up not in self.targets:
            return None
        idx = [self.kin.index[j] for j in arm.joints]
        u = nearest_index(self.targets[up])
        if fo in self.targets and arm.pair_err is not None:
            pair = arm.pair_q.get((u, nearest_index(self.targets[fo])))
            cands = [np.asarray(c, float) for c in (pair or arm.upper[u])]
        else:
            cands = [np.asarray(c, float) for c in arm.upper[u]]
        cands += [s[idx] for s in ik_starts(self.kin, arm.joints, _RESEEDS)[1:]]
        return idx, cands

    def alternatives(self) -> FreedPose | None:
        q = self.q
        for side in ("right", "left"):
            found = self._candidates(side)
            if found is None:
                continue
            idx, cands = found
            for c in cands:
                if np.max(np.abs(np.where(np.isnan(c), q[idx], c) - q[idx])) < SAME_SOLUTION_RAD:
                    continue  # the solution we have
                seed = q.copy()
                seed[idx] = np.where(np.isnan(c), q[idx], c)
                alt = self.solve(seed, self.targets, seed)
                # (free first: most alternatives touch too, and then their errors do not matter)
                if self.check.badness(alt) <= 0.0 and np.all(self.errors(alt) <= self.err0 + KEY_POSE_EXTRA_DEG):
                    return FreedPose(alt)
        return None

    # -- 2. tilted targets (robots that allow it): only the groups in trouble move ---------
    def tilted(self) -> FreedPose | None:
        robot, kin, q, targets = self.robot, self.kin, self.q, self.targets
        involved = self.check.involved(q)
        # every segment column: the arms, and the head (a head looking down into a torso
        # column is tilted up like an arm out of the belly)
        self.tiltable = [c for c in self.cols if c in TILTABLE and robot.group_of_column(c) in involved]
        self.solved = {c: targets[c] for c in self.cols if robot.group_of_column(c) in involved}
        tiers = [a for a in TILT_TIERS_DEG if a <= robot.collision_tilt_deg + 1e-9]
        kin.set_q(q)
        # tilt about where the segment points: its target, or (a target it cannot reach) its direction now
        self.axis = {c: targets[c] if self.err0[self.cols.index(c)] < REACHED_DEG else kin.segment_vector(c)
                     for c in self.tiltable}
        self.groups = sorted({robot.group_of_column(c) for c in self.tiltable})
        self.group_idx = {g: [kin.index[j] for j in robot.groups[g]] for g in self.groups}
        for a in tiers if self.tiltable else ():
            found = self._tier(a)
            if found is not None:
                return found
        return None

    def _within(self, err: np.ndarray, a: float) -> bool:
        return bool(np.all(err <= self.err0 + a + KEY_POSE_EXTRA_DEG))

    def _tier(self, a: float) -> FreedPose | None:
        """Tilts of ``a`` degrees: the one that works nearest the previous key pose; else
        each group's own fix together; else every segment's most helpful tilt together."""
        best_dirs = {}
        works = []  # (joint distance from the previous key pose, pose, extra errors)
        fixes: dict[str, list] = {g: [] for g in self.groups}  # tilts that put one group right
        for c in self.tiltable:
            best = self._tilt_column(c, a, works, fixes)
            if best is not None:
                best_dirs[c] = best
        if works:  # of the tilts that work, the one that moves least from the previous key pose
            _, alt, extra = min(works, key=lambda f: f[0])
            return self.freed(alt, extra)
        if len(self.groups) > 1 and all(fixes.values()):  # each group put right on its own: together
            alt = self.q.copy()
            for g, found in fixes.items():
                gi = self.group_idx[g]
                alt[gi] = min(found, key=lambda f: f[0])[1][gi]
            err = self.errors(alt)
            if self.check.badness(alt) <= 0.0 and self._within(err, a):
                return self.freed(alt, err - self.err0)
        tg = dict(self.solved)
        tg.update(best_dirs)
        alt = self.solve(self.q, tg, self.q)
        if self.check.badness(alt) <= 0.0 and self._within(err := self.errors(alt), a):
            return self.freed(alt, err - self.err0)
        return None

    def _tilt_column(self, c: str, a: float, works: list, fixes: dict[str, list]) -> np.ndarray | None:
        """Column ``c``'s target tilted ``a`` deg in 6 (12 beyond 20 deg) directions
        around its axis: the poses that work go to ``works``, those that put its group
        right to ``fixes``; returns the direction of least (group, whole) badness."""
        group = self.robot.group_of_column(c)
        t = self.axis[c]
        e1 = cross3(t, (0.0, 0.0, 1.0) if abs(t[2]) < 0.9 else (1.0, 0.0, 0.0))  # = np.cross
        e1 /= np.linalg.norm(e1)
        e2 = cross3(t, e1)
        sa, ca = math.sin(math.radians(a)), math.cos(math.radians(a))
        best = None
        n_dirs = 6 if a <= 20.0 else 12
        for k in range(n_dirs):
            ph = 2.0 * math.pi * k / n_dirs
            d = ca * t + sa * (math.cos(ph) * e1 + math.sin(ph) * e2)
            tg = dict(self.solved)
            tg[c] = d
            alt = self.solve(self.q, tg, self.q)
            bad_group, bad = self.check.badness_of(alt, group)
            # the direction errors only where they decide something (a pose that works
            # or fixes its group): the same answers, without measuring every failed tilt
            err = self.errors(alt) if bad <= 0.0 else None
            if err is not None and self._within(err, a):
                works.append((float(np.sum((alt - self.q_prev) ** 2)), alt, err - self.err0))
                continue
            if bad_group <= 0.0:
                err = self.errors(alt) if err is None else err
                if self._within(err, a):
                    fixes[group].append((float(np.sum((alt - self.q_prev) ** 2)), alt))
            key = (bad_group, bad)
            if best is None or key < best[0]:
                best = (key, d)
        return None if best is None else best[1]


def _moved(cols: list[str], extra: np.ndarray) -> dict[str, float]:
    return {c: float(e) for c, e in zip(cols, extra) if e > KEY_POSE_EXTRA_DEG}
