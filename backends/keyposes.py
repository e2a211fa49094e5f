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
   that work, the one nearest the previous key pose is kept.

A tilt past about 22 deg reads as a neighbouring direction: the compiler says so
(ROB-W008) and the symbol's fidelity status is ``blocked``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from laban.backends.dynamics import HOLD_SHARE, dynamics_for
from laban.backends.kinematics import Kinematics
from laban.backends.robots import Robot
from laban.backends.seeds import SeedTable, angle_deg, nearest_index

__all__ = ["FreedPose", "free_key_pose", "KEY_POSE_EXTRA_DEG", "TILT_TIERS_DEG"]

KEY_POSE_EXTRA_DEG = 0.5  # [deg] extra direction error allowed to pick a collision-free key pose
TILT_TIERS_DEG = (5.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0)  # tried in turn, up to the robot's collision_tilt_deg
_RESEEDS = 6  # quasi-random IK starts per arm tried when the table's alternatives all touch
_M_PER_SHARE = 0.1  # ranking only: 10 mm of penetration weighs like 10 % of a joint's effort


@dataclass
class FreedPose:
    """The key pose kept, the columns that left their symbol by more than
    KEY_POSE_EXTRA_DEG ({column: extra degrees}, for ROB-W008) and why, per column: the
    words that end "... off its direction to ...", e.g. "avoid a self-collision"."""

    q: np.ndarray
    moved: dict[str, float] = field(default_factory=dict)
    why: dict[str, str] = field(default_factory=dict)  # {column: reason} for the moved columns


class _PoseCheck:
    """What is wrong with a configuration: contact deeper than the baseline allows [m]
    and gravity torque beyond HOLD_SHARE of a joint's effort [share of the effort]."""

    def __init__(self, robot: Robot, kin: Kinematics, q_base: np.ndarray, contacts: bool):
        from laban.backends.paths import DEPTH_TOL, path_checker_for

        self.robot = robot
        self.tol = DEPTH_TOL
        self.pc = path_checker_for(robot, kin) if contacts else None
        self.base = self.pc.base(q_base) if self.pc is not None else {}
        self.dyn = dynamics_for(robot, kin.joint_names)
        self.names = kin.joint_names
        joint_group = {j: g for g, js in robot.groups.items() for j in js}
        self.joint_group = [joint_group.get(j) for j in kin.joint_names]
        self.usable = self.dyn.usable_idx

    def collision(self, q: np.ndarray, group: str | None = None) -> float:
        if self.pc is None:
            return 0.0
        bg = self.pc.body_groups
        return max([dc - self.tol - self.base.get(pair, 0.0) for pair, dc in self.pc.contacts(q)
                    if group is None or group in bg.get(pair[0], ()) or group in bg.get(pair[1], ())] + [0.0])

    def overload(self, q: np.ndarray, group: str | None = None) -> float:
        if not len(self.usable):
            return 0.0
        sh = self.dyn.effort_shares(q) - HOLD_SHARE
        if group is not None:
            sh = sh[[self.joint_group[i] == group for i in self.usable]]
        return max(float(np.max(sh, initial=0.0)), 0.0)

    def badness(self, q: np.ndarray, group: str | None = None) -> float:
        return max(self.collision(q, group) / _M_PER_SHARE, self.overload(q, group))

    def involved(self, q: np.ndarray) -> set[str]:
        """Groups with a link in a contact, or an overloaded joint."""
        out: set[str] = set()
        if self.pc is not None:
            for pair, dc in self.pc.contacts(q):
                if dc - self.tol - self.base.get(pair, 0.0) > 0.0:
                    out |= self.pc.body_groups.get(pair[0], set()) | self.pc.body_groups.get(pair[1], set())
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
                  q_base: np.ndarray, *, contacts: bool = True) -> FreedPose:
    """The key pose ``q`` (solved for ``targets``), or the nearest one that neither
    self-collides beyond the contact ``q_base`` already has nor needs more than
    HOLD_SHARE of a joint's effort to hold (see the module's docstring). ``contacts=False``:
    only the effort counts (the gesture's start pose, whose contact is tolerated)."""
    check = _PoseCheck(robot, kin, q_base, contacts)
    if check.badness(q) <= 0.0:
        return FreedPose(q)
    cols = list(targets)

    def freed(alt: np.ndarray, extra: np.ndarray) -> FreedPose:
        moved = _moved(cols, extra)
        why = {c: check.why(q, robot.group_of_column(c)) or check.why(q) for c in moved}
        return FreedPose(alt, moved, why)

    def errors(qq):
        kin.set_q(qq)
        return np.array([angle_deg(kin.segment_vector(c), targets[c]) for c in cols])

    err0 = errors(q)
    from laban.backends.seeds import _starts

    for side in ("right", "left"):
        up, fo = f"{side}_arm", f"{side}_forearm"
        arm = table.arms.get(up)
        if arm is None or up not in targets:
            continue
        idx = [kin.index[j] for j in arm.joints]
        u = nearest_index(targets[up])
        if fo in targets and arm.pair_err is not None:
            cands = [np.asarray(c, float) for c in (arm.pair_q.get((u, nearest_index(targets[fo]))) or arm.upper[u])]
        else:
            cands = [np.asarray(c, float) for c in arm.upper[u]]
        cands += [s[idx] for s in _starts(kin, arm.joints, _RESEEDS)[1:]]
        for c in cands:
            if np.max(np.abs(np.where(np.isnan(c), q[idx], c) - q[idx])) < 0.05:
                continue  # the solution we have
            seed = q.copy()
            seed[idx] = np.where(np.isnan(c), q[idx], c)
            alt = kin.solve(seed, targets, fixed=fixed, posture=seed, iterations=8, tol=1e-5, weights=weights)
            if np.all(errors(alt) <= err0 + KEY_POSE_EXTRA_DEG) and check.badness(alt) <= 0.0:
                return FreedPose(alt)
    # Tilted targets (robots that allow it): only the groups in trouble move.
    involved = check.involved(q)
    tiltable = [c for c in cols if c.endswith(("arm", "forearm")) and robot.group_of_column(c) in involved]
    solved = {c: targets[c] for c in cols if robot.group_of_column(c) in involved}
    tiers = [a for a in TILT_TIERS_DEG if a <= robot.collision_tilt_deg + 1e-9]
    kin.set_q(q)
    # tilt about where the segment points: its target, or (a target it cannot reach) its direction now
    axis = {c: targets[c] if err0[cols.index(c)] < 1.0 else kin.segment_vector(c) for c in tiltable}
    groups = sorted({robot.group_of_column(c) for c in tiltable})
    group_idx = {g: [kin.index[j] for j in robot.groups[g]] for g in groups}
    for a in tiers if tiltable else ():
        best_dirs = {}
        works = []  # (joint distance from the previous key pose, pose, extra errors)
        fixes: dict[str, list] = {g: [] for g in groups}  # tilts that put one group right
        for c in tiltable:
            group = robot.group_of_column(c)
            t = axis[c]
            e1 = np.cross(t, [0.0, 0.0, 1.0] if abs(t[2]) < 0.9 else [1.0, 0.0, 0.0])
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(t, e1)
            sa, ca = math.sin(math.radians(a)), math.cos(math.radians(a))
            best = None
            n_dirs = 6 if a <= 20.0 else 12
            for k in range(n_dirs):
                ph = 2.0 * math.pi * k / n_dirs
                d = ca * t + sa * (math.cos(ph) * e1 + math.sin(ph) * e2)
                tg = dict(solved)
                tg[c] = d
                alt = kin.solve(q, tg, fixed=fixed, posture=q, iterations=8, tol=1e-5, weights=weights)
                bad = check.badness(alt)
                err = errors(alt)
                within = bool(np.all(err <= err0 + a + KEY_POSE_EXTRA_DEG))
                dist = float(np.sum((alt - q_prev) ** 2))
                if bad <= 0.0 and within:
                    works.append((dist, alt, err - err0))
                    continue
                bad_group = check.badness(alt, group)
                if bad_group <= 0.0 and within:
                    fixes[group].append((dist, alt))
                key = (bad_group, bad)
                if best is None or key < best[0]:
                    best = (key, d)
            if best is not None:
                best_dirs[c] = best[1]
        if works:  # of the tilts that work, the one that moves least from the previous key pose
            _, alt, extra = min(works, key=lambda f: f[0])
            return freed(alt, extra)
        if len(groups) > 1 and all(fixes.values()):  # each group put right on its own: together
            alt = q.copy()
            for g, found in fixes.items():
                gi = group_idx[g]
                alt[gi] = min(found, key=lambda f: f[0])[1][gi]
            err = errors(alt)
            if check.badness(alt) <= 0.0 and np.all(err <= err0 + a + KEY_POSE_EXTRA_DEG):
                return freed(alt, err - err0)
        tg = dict(solved)
        tg.update(best_dirs)
        alt = kin.solve(q, tg, fixed=fixed, posture=q, iterations=8, tol=1e-5, weights=weights)
        if check.badness(alt) <= 0.0 and np.all((err := errors(alt)) <= err0 + a + KEY_POSE_EXTRA_DEG):
            return freed(alt, err - err0)
    kin.set_q(q)
    return FreedPose(q)


def _moved(cols: list[str], extra: np.ndarray) -> dict[str, float]:
    return {c: float(e) for c, e in zip(cols, extra) if e > KEY_POSE_EXTRA_DEG}
