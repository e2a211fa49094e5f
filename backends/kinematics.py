"""The placo model of a robot: forward kinematics of segments and the axis-align IK solve.

One :class:`Kinematics` per robot (cached by :func:`kinematics_for`). The floating base is
masked at identity, so world = the model root; segment targets are given in the Laban frame
of the torso and turned into world vectors through the torso frame's current pose.

Design notes (see ``docs/backends.md`` and the measurements in ROBOTICS_NOTES):
- a segment is aligned with ``add_axisalign_task(carrier, axis_local, target_world)``; the
  carrier is the deepest frame that rigidly holds both end points of the segment (found from
  the model tree); when no frame does (Unitree G1's offset shoulder axes), ``axis_local`` is
  re-measured before each QP step;
- every joint is clamped into its limits before solving (an out-of-limit joint makes the QP
  infeasible) and a target exactly parallel or antiparallel to the current axis is nudged
  (the task's Jacobian is singular there);
- the forearm task is weighted below the upper arm (0.05 vs 1): the upper arm symbol is met
  first, the elbow then does what it can for the forearm.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np
import placo

from laban.backends.geometry import angle_deg, cross_norm
from laban.backends.robots.description import SEGMENT_COLUMNS, Robot

__all__ = ["Kinematics", "kinematics_for", "COLUMN_WEIGHTS", "POSTURE_WEIGHT", "UNREACHABLE_FOREARM_WEIGHT"]

COLUMN_WEIGHTS: Mapping[str, float] = {
    "head": 1.0, "right_arm": 1.0, "left_arm": 1.0, "right_forearm": 0.05, "left_forearm": 0.05,
}
UNREACHABLE_FOREARM_WEIGHT = 0.002
"""Forearm weight when the (upper arm, forearm) pair is out of reach: the forearm still
gets as close as it can, without dragging the upper arm off its symbol."""
KEY_POSE_ITERATIONS = 8  # IK iterations of a key-pose solve (seeded near the answer: the table, the previous pose)
KEY_POSE_TOL = 1e-5  # [rad] step below which a key-pose solve stops
POSTURE_WEIGHT = 1e-5
"""Weak tie-breaker toward the previous key pose (the notes: >= 1e-3 visibly moves optima)."""
HEAD_TILT_FREE_DEG = 10.0  # [deg] head roll off upright that costs nothing (Kinematics.head_cost)
HEAD_TILT_COST = 1.0  # [deg of direction error per deg of roll beyond it]


@dataclass
class _SegmentModel:
    column: str
    carrier: str
    axis_local: np.ndarray
    dynamic: bool  # re-measure axis_local before each step (no rigid carrier)
    origin: str | None
    end: str | None
    facing: np.ndarray | None


class Kinematics:
    """placo robot + solver for one :class:`Robot`; not thread-safe: use
    :func:`kinematics_for`, which keeps one per thread."""

    def __init__(self, robot: Robot):
        self.robot = robot
        self.wrapper = placo.RobotWrapper("", placo.Flags.ignore_collisions, robot.urdf_text())
        self.model = self.wrapper.model
        names = list(self.wrapper.joint_names())
        self.joint_names = names
        self.offset = {j: self.wrapper.get_joint_offset(j) for j in names}
        self.lower = np.array([robot.limits[j].lower if j in robot.limits else -math.pi for j in names])
        self.upper = np.array([robot.limits[j].upper if j in robot.limits else math.pi for j in names])
        self.index = {j: i for i, j in enumerate(names)}
        self.idx = np.array([self.offset[j] for j in names])
        self.rest = np.array([robot.rest.get(j, 0.0) for j in names])
        self.rest = np.clip(self.rest, self.lower, self.upper)
        # Laban -> torso rotation: columns are forward, left, up expressed in the torso frame.
        self.R_tl = np.array(robot.laban_axes, dtype=float).T
        self.driven = [j for j in names if j in set(robot.driven_joints)]
        self.solver = placo.KinematicsSolver(self.wrapper)
        self.solver.mask_fbase(True)
        self.solver.enable_joint_limits(True)
        self.solver.enable_velocity_limits(False)  # timing, not IK, enforces velocities
        self._masked: set[str] = set()
        self._movable: frozenset[str] | None = None
        self._weights: dict[str, float] = {}
        self._parked: set[str] = set()  # untargeted tasks aimed at _PARKED_AXIS
        self.last_iterations = 0
        # What the current configuration's kinematics give, computed once per configuration
        # (a solve and its checks ask for the same frames again and again: the torso's for
        # every segment, the elbow as the upper arm's end and the forearm's origin, each
        # target's axis three times at the start of a solve); emptied by _moved() whenever
        # update_kinematics runs. Same calls on the same state: the same floats.
        self._frames: dict[str, np.ndarray] = {}
        self._axes: dict[int, np.ndarray] = {}
        self._torso_R: np.ndarray | None = None
        for j in names:
            if j not in self.driven:
                self.solver.mask_dof(j)
                self._masked.add(j)
        self.set_q(self.rest)
        self.segments: dict[str, _SegmentModel] = {}
        self.tasks: dict[str, object] = {}
        for col in SEGMENT_COLUMNS:
            seg = robot.segments.get(col)
            if seg is None:
                continue
            sm = self._segment_model(seg)
            self.segments[col] = sm
            task = self.solver.add_axisalign_task(sm.carrier, sm.axis_local.copy(), self._current_axis(sm))
            task.configure(f"align_{col}", "soft", 0.0)
            self.tasks[col] = task
        self.posture = self.solver.add_joints_task()
        self.posture.configure("posture", "soft", POSTURE_WEIGHT)
        # The head's left-right axis in its own frame (the torso's left axis at rest, the
        # head upright), to measure how far a pose cocks the head (head_tilt_deg).
        self._head_left: np.ndarray | None = None
        head = self.segments.get("head")
        if head is not None and head.facing is not None:
            R = self.wrapper.get_T_world_frame(head.carrier)[:3, :3]
            self._head_left = R.T @ (self.torso_rotation() @ np.array([0.0, 1.0, 0.0]))

    # -- configuration ------------------------------------------------------------------
    def set_q(self, q: np.ndarray) -> None:
        """Set the actuated joints (model order of ``joint_names``), clamped into limits."""
        full = self.wrapper.state.q.copy()
        full[:7] = (0, 0, 0, 0, 0, 0, 1)
        full[self.idx] = np.clip(q, self.lower, self.upper)
        self.wrapper.state.q = full
        self.wrapper.update_kinematics()
        self._moved()

    def _moved(self) -> None:
        """The configuration changed: forget its frames."""
        self._frames.clear()
        self._axes.clear()
        self._torso_R = None

    def _frame(self, name: str) -> np.ndarray:
        """``get_T_world_frame(name)`` of the current configuration (read-only)."""
        T = self._frames.get(name)
        if T is None:
            T = self._frames[name] = self.wrapper.get_T_world_frame(name)
        return T

    def get_q(self) -> np.ndarray:
        return self.wrapper.state.q[self.idx]  # (fancy indexing: a new array)

    # -- frames -------------------------------------------------------------------------
    def torso_rotation(self) -> np.ndarray:
        """World <- Laban rotation at the current configuration."""
        return self._torso().copy()

    def _torso(self) -> np.ndarray:
        R = self._torso_R
        if R is None:
            R = self._torso_R = self._frame(self.robot.torso_frame)[:3, :3] @ self.R_tl
        return R

    def segment_vector(self, column: str) -> np.ndarray:
        """Current direction of a segment, unit vector in the Laban frame."""
        sm = self.segments[column]
        v = self._current_axis(sm)
        return self._torso().T @ v

    def _current_axis(self, sm: _SegmentModel) -> np.ndarray:
        """The segment's unit axis in the world frame, at the current configuration (read-only)."""
        v = self._axes.get(id(sm))
        if v is not None:
            return v
        if sm.facing is not None:
            T = self._frame(sm.carrier)
            v = T[:3, :3] @ sm.facing
        else:
            a = self._frame(sm.origin)[:3, 3]
            b = self._frame(sm.end)[:3, 3]
            v = b - a
        v = v / math.sqrt(float(v @ v))
        self._axes[id(sm)] = v
        return v

    def _segment_model(self, seg) -> _SegmentModel:
        if seg.is_axis:
            return _SegmentModel(seg.column, seg.frame, np.asarray(seg.facing, float), False, None, None,
                                 np.asarray(seg.facing, float))
        m = self.model
        f = m.frames[m.getFrameId(seg.end)]
        jid = f.parentJoint
        # The end point is fixed in its parent joint's frame; when it is that joint's origin it
        # does not move with that joint, so the carrier is one joint up the tree.
        if np.linalg.norm(f.placement.translation) < 1e-9:
            jid = m.parents[jid]
        carrier = m.names[jid]
        sm = _SegmentModel(seg.column, carrier, np.zeros(3), False, seg.origin, seg.end, None)
        sm.axis_local = self._measure_axis(sm)
        # Rigid check: the local axis must not change with the chain's joints.
        q0 = self.get_q()
        rng = np.random.default_rng(0)
        ok = True
        # Only the joints IK moves for this segment matter: the others stay where they are.
        group = self.robot.groups.get(self.robot.group_of_column(seg.column), ())
        gi = np.array([self.index[j] for j in group], dtype=int)
        for _ in range(3):
            q = q0.copy()
            q[gi] = self.lower[gi] + (self.upper[gi] - self.lower[gi]) * rng.random(len(gi))
            self.set_q(q)
            if np.linalg.norm(self._measure_axis(sm) - sm.axis_local) > 1e-6:
                ok = False
                break
        self.set_q(q0)
        sm.axis_local = self._measure_axis(sm)
        sm.dynamic = not ok
        return sm

    def _measure_axis(self, sm: _SegmentModel) -> np.ndarray:
        R = self._frame(sm.carrier)[:3, :3]
        return R.T @ self._current_axis(sm)

    def head_tilt_deg(self) -> float:
        """How far the head is rolled off upright at the current configuration [deg]: the
        angle of its left-right axis out of the torso's horizontal plane (0 for a head
        column that is not a frame's axis)."""
        if self._head_left is None:
            return 0.0
        R = self._frame(self.segments["head"].carrier)[:3, :3]
        up = self._torso() @ np.array([0.0, 0.0, 1.0])
        return math.degrees(math.asin(min(1.0, abs(float((R @ self._head_left) @ up)))))

    def head_cost(self, target: np.ndarray) -> float:
        """Direction error of the head [deg] plus HEAD_TILT_COST per degree of roll beyond
        HEAD_TILT_FREE_DEG: a Labanotation head direction is where the face points with the
        head upright, not a licence to cock it (a 3-DOF neck such as iCub's faces higher than
        its pitch limit by rolling 70 deg, which reads as another gesture)."""
        err = self.errors_deg({"head": target})["head"]
        return err + HEAD_TILT_COST * max(0.0, self.head_tilt_deg() - HEAD_TILT_FREE_DEG)

    # -- IK -----------------------------------------------------------------------------
    def solve(
        self,
        q_seed: np.ndarray,
        targets: Mapping[str, np.ndarray],
        *,
        fixed: Iterable[str] = (),
        posture: np.ndarray | None = None,
        iterations: int = 12,
        tol: float = 1e-5,
        weights: Mapping[str, float] | None = None,
        upright: bool = True,
    ) -> np.ndarray:
        """Refine ``q_seed`` so each column's segment points at ``targets[column]`` (unit
        vectors in the Laban frame). Joints in ``fixed`` and joints of groups without a
        target keep their seed value. Returns the new joint vector (model order).

        A redundant neck (more than two joints) that the solve rolled more than
        HEAD_TILT_FREE_DEG off upright is solved again with each neck joint held at its
        rest value in turn; the pose of least ``head_cost`` is kept (``upright=False``:
        the plain solve)."""
        fixed = list(fixed)
        q = self._solve(q_seed, targets, fixed, posture, iterations, tol, weights)
        head = self.robot.groups.get("head", ())
        if not upright or "head" not in targets or len(head) <= 2 or self._head_left is None:
            return q
        self.set_q(q)
        if self.head_tilt_deg() <= HEAD_TILT_FREE_DEG:
            return q
        best = (self.head_cost(targets["head"]), q)
        for j in head:
            if j in fixed:
                continue
            seed = q.copy()
            seed[self.index[j]] = self.rest[self.index[j]]
            alt = self._solve(seed, targets, [*fixed, j], posture, iterations, tol, weights)
            self.set_q(alt)
            c = self.head_cost(targets["head"])
            if c < best[0] - 1e-6:
                best = (c, alt)
        self.set_q(best[1])
        return best[1]

    def _solve(self, q_seed: np.ndarray, targets: Mapping[str, np.ndarray], fixed: Iterable[str],
               posture: np.ndarray | None, iterations: int, tol: float,
               weights: Mapping[str, float] | None) -> np.ndarray:
        self.set_q(q_seed)
        Rwl = self.torso_rotation()
        targets = self._drop_settled(targets, Rwl)
        if not targets:
            return np.clip(q_seed, self.lower, self.upper)
        active_groups = {self.robot.group_of_column(c) for c in targets}
        movable = {j for g in active_groups for j in self.robot.groups.get(g, ())} - set(fixed)
        self._mask_only(movable)
        self._aim_tasks(targets, Rwl, weights)
        ref = np.asarray(posture if posture is not None else q_seed, float).tolist()  # = float(ref[i])
        index = self.index
        self.posture.set_joints({j: ref[index[j]] for j in movable})
        q_prev = self.get_q()
        # (segment, target, weight) per targeted column, for every cost of this solve
        terms = [(self.segments[c], np.asarray(t, float),
                  weights.get(c, COLUMN_WEIGHTS[c]) if weights else COLUMN_WEIGHTS[c]) for c, t in targets.items()]
        Rlw = Rwl.T  # the torso does not move during a solve (its joints are fixed or masked)
        dynamic = any(sm.dynamic for sm, _, _ in terms)
        best_q, best_cost = q_prev, self._cost_terms(terms, Rlw)
        state_q = q_prev
        self.last_iterations = 0
        for it in range(iterations):
            self.last_iterations = it + 1
            self._prepare_tasks(targets, first=it == 0)
            try:
                self.solver.solve(True)
            except RuntimeError:
                self._moved()  # (the solver may have left the state changed)
                break  # infeasible QP: keep the best configuration so far
            self.wrapper.update_kinematics()
            self._moved()
            q = self.get_q()
            state_q = q
            step = float(np.abs(q - q_prev).max()) if len(q) else 0.0
            # a finite step is a finite q (q_prev is finite or the step is not): the
            # whole-vector check only when the step is not (methods, not np.all/np.max:
            # their dispatch was a tenth of a seed table)
            if not math.isfinite(step) and not np.isfinite(q).all():
                break
            q_prev = q
            if dynamic or step < tol or it == iterations - 1:
                # rigid carriers: a proper Gauss-Newton step, check the last iterate only
                cost = self._cost_terms(terms, Rlw)
                if cost < best_cost:
                    best_q, best_cost = q, cost
            if step < tol:
                break
        # Keep the best iterate: with a re-measured (non-rigid) axis the task's Jacobian is
        # only approximate, and a step from an optimum can make things worse.
        if best_q is not state_q:
            self.set_q(best_q)
        return np.clip(best_q, self.lower, self.upper)

    def _aim_tasks(self, targets: Mapping[str, np.ndarray], Rwl: np.ndarray,
                   weights: Mapping[str, float] | None) -> None:
        """Point each targeted segment's task at its target (world frame) with its weight;
        the others get weight 0 and a parked axis."""
        for col, task in self.tasks.items():
            w = (weights.get(col, COLUMN_WEIGHTS[col]) if weights else COLUMN_WEIGHTS[col]) if col in targets else 0.0
            if col in targets:
                tw = Rwl @ np.asarray(targets[col], float)
                task.targetAxis_world = tw / math.sqrt(float(tw @ tw))
                self._parked.discard(col)
            elif col not in self._parked:
                # A weight-0 task still enters the QP, and an axis exactly on its (stale)
                # target has a NaN error (0 x NaN is NaN): park it on a direction no
                # segment points at exactly.
                task.targetAxis_world = _PARKED_AXIS
                self._parked.add(col)
            if self._weights.get(col) != w:  # configure() only when the weight changes
                task.configure(f"align_{col}", "soft", w)
                self._weights[col] = w

    def _drop_settled(self, targets: Mapping[str, np.ndarray], Rwl: np.ndarray) -> Mapping[str, np.ndarray]:
        """``targets`` without the segments that are already exactly on their target and
        are the only targeted segment of their group: that group holds (its joints are not
        moved). Solving for them would put a NaN in the QP and fail the whole solve (the
        usual case: the head at `forward middle` from its rest pose)."""
        drop = []
        groups = [self.robot.group_of_column(c) for c in targets]
        for (col, t), group in zip(targets.items(), groups):
            if groups.count(group) > 1:  # another targeted segment of its group
                continue
            cur = self._current_axis(self.segments[col])
            tw = Rwl @ np.asarray(t, float)
            tw = tw / math.sqrt(float(tw @ tw))
            if cross_norm(cur, tw) < 1e-7 and float(np.dot(cur, tw)) > 0:
                drop.append(col)
        return {c: t for c, t in targets.items() if c not in drop} if drop else targets

    def _cost_terms(self, terms: list, Rlw: np.ndarray) -> float:
        """Sum over (segment, target, weight) of weight x (1 - cos): the solve's cost."""
        c = 0.0
        axis = self._current_axis
        for sm, t, w in terms:
            d = float((Rlw @ axis(sm)) @ t)
            c += w * (1.0 - max(-1.0, min(1.0, d)))
        return c

    def _prepare_tasks(self, targets: Mapping[str, np.ndarray], first: bool) -> None:
        for col in targets:
            sm = self.segments[col]
            task = self.tasks[col]
            if sm.dynamic:
                task.axis_frame = self._measure_axis(sm)
            if not first:
                continue
            cur = self._current_axis(sm)
            tw = np.asarray(task.targetAxis_world)
            if cross_norm(cur, tw) < 1e-7:
                # exactly (anti)parallel: the task's Jacobian is singular (NaN, infeasible
                # QP); nudge the target off the singularity (a lone segment already on its
                # target was dropped by _drop_settled)
                perp = np.cross(tw, [0.0, 0.0, 1.0] if abs(tw[2]) < 0.9 else [1.0, 0.0, 0.0])
                perp /= np.linalg.norm(perp)
                nudged = tw + 1e-4 * perp if np.dot(cur, tw) > 0 else tw + 1e-2 * perp
                task.targetAxis_world = nudged / np.linalg.norm(nudged)

    def _mask_only(self, movable: set[str]) -> None:
        key = frozenset(movable)
        if key == self._movable:
            return
        self._movable = key
        for j in self.joint_names:
            want_masked = j not in movable
            if want_masked and j not in self._masked:
                self.solver.mask_dof(j)
                self._masked.add(j)
            elif not want_masked and j in self._masked:
                self.solver.unmask_dof(j)
                self._masked.discard(j)

    def errors_deg(self, targets: Mapping[str, Sequence[float]]) -> dict[str, float]:
        """Angle [deg] between each segment's current direction and its Laban-frame target."""
        out = {}
        for col, t in targets.items():
            v = self.segment_vector(col)
            t = np.asarray(t, float)
            out[col] = angle_deg(v, t)
        return out


_PARKED_AXIS = np.array([0.267261, -0.534522, 0.801784])  # (1, -2, 3) / sqrt(14): off every axis and diagonal


_CACHE: dict[tuple[int, int], tuple[Robot, Kinematics]] = {}


def kinematics_for(robot: Robot) -> Kinematics:
    """The cached :class:`Kinematics` of a robot, one per thread (a placo solver holds
    state: concurrent compiles, e.g. in the gesture service, must not share one)."""
    key = (id(robot), threading.get_ident())
    hit = _CACHE.get(key)
    if hit is None or hit[0] is not robot:
        hit = (robot, Kinematics(robot))
        _CACHE[key] = hit  # holding the robot keeps its id unique
    return hit[1]
