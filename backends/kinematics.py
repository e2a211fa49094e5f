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
  first, the elbow then does what it can for the forearm;
- the IK loop's own arithmetic on 3-vectors (segment axes, a re-measured local axis, the
  cost) runs on Python floats in numpy's summation order, the same bits without numpy's
  per-call overhead (tests/test_backends_kinematics_floats.py; docs/robots.md, issue 12).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np
import placo

from laban.backends.geometry import cross_norm
from laban.backends.memo import Memo
from laban.backends.robots.description import SEGMENT_COLUMNS, Robot

try:  # np.clip is this ufunc behind two Python layers (a few us a call, tens of thousands of calls a table)
    from numpy._core.umath import clip as _clip
except ImportError:  # pragma: no cover - numpy < 2
    _clip = np.clip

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


def _load_wrapper(robot: Robot) -> "placo.RobotWrapper":
    """placo's model of ``robot``'s URDF text. Loaded from text, a relative mesh path
    resolves nowhere: a located error (exit 2), not placo's ValueError (exit 3)."""
    try:
        return placo.RobotWrapper("", placo.Flags.ignore_collisions, robot.urdf_text())
    except ValueError as e:
        text = str(e)
        if not any(m in text for m in ("could not be found", "Could not load resource", "Unable to open file")):
            raise
        from laban.lang.errors import Diagnostic, LabanError, Severity

        said = next((ln.split("message:", 1)[1].strip() for ln in text.splitlines() if "message:" in ln),
                    text.strip().splitlines()[-1] if text.strip() else "a mesh could not be loaded")
        raise LabanError(Diagnostic("ROB-E003", Severity.ERROR, f"{robot.urdf_path}: {said}",
                                    hint="set `strip_meshes = true` in robot.toml (laban loads the URDF's text, "
                                         "where a relative mesh path resolves nowhere), or make the paths "
                                         "absolute or package://")) from None


class Kinematics:
    """placo robot + solver for one :class:`Robot`; not thread-safe: use
    :func:`kinematics_for`, which keeps one per thread."""

    def __init__(self, robot: Robot):
        self.robot = robot
        self.wrapper = _load_wrapper(robot)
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
        self._aimed: dict[str, np.ndarray] = {}  # column -> the read-only world target its task holds
        self.last_iterations = 0
        self._state = self.wrapper.state
        self._template = self._q_template()
        self._init_caches()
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

    def _init_caches(self) -> None:
        """The solver's caches, empty."""
        # What the current configuration's kinematics give, computed once per configuration
        # (a solve and its checks ask for the same frames again and again: the torso's for
        # every segment, the elbow as the upper arm's end and the forearm's origin, each
        # target's axis three times at the start of a solve); renewed by _moved() whenever
        # update_kinematics runs (or those of a configuration come back to: _recall). Same
        # calls on the same state: the same floats.
        self._frames: dict[str, np.ndarray] = {}
        self._axes: dict[int, np.ndarray] = {}
        self._rows: dict[str, list[list[float]]] = {}  # _frames as rows of floats
        self._xyz: dict[int, tuple[float, float, float]] = {}  # _axes as floats
        self._torso_R: np.ndarray | None = None
        self._state_key: bytes | None = None  # bytes of the q that set_q last gave the model (None: moved since)
        self._plans: dict[tuple, tuple] = {}  # (target columns, fixed) -> (movable joints, with their indices)
        self._alones: dict[tuple, list[str]] = {}  # target columns -> those alone in their group
        self._configs = Memo("kinematic frames", 16)  # q bytes -> its frames and axes (_recall)
        self._posture_key: tuple | None = None  # what the posture task was last set to (_set_posture)
        self._aims = Memo("world targets", 8192)  # (torso rotation, target) bytes -> _world_targets' entry

    # -- configuration ------------------------------------------------------------------
    def set_q(self, q: np.ndarray) -> None:
        """Set the actuated joints (model order of ``joint_names``), clamped into limits.
        Setting the configuration the model is already in changes nothing (and keeps its
        frames: a seed-table build sets each solve's answer again to measure it)."""
        if self._template is not None:  # every position is the floating base's or an actuated joint's
            full = self._template.copy()
        else:
            full = self._state.q.copy()
            full[:7] = (0, 0, 0, 0, 0, 0, 1)
        full[self.idx] = _clip(q, self.lower, self.upper)
        key = full.tobytes()
        if key == self._state_key:
            return
        self._state.q = full
        self.wrapper.update_kinematics()
        self._recall(key)

    def _recall(self, key: bytes) -> None:
        """The model is now at the configuration whose q has the bytes ``key``: its frames
        and axes as they were read the last times it was there (a function of the
        configuration alone: the same arrays; a freeing seeds each of its candidates at the
        same pose), else none read yet, remembered from now on."""
        hit = self._configs.get(key)
        if hit is None:
            self._moved()
            self._configs.put(key, (self._frames, self._axes, self._rows, self._xyz))
        else:
            self._frames, self._axes, self._rows, self._xyz = hit
            self._torso_R = None
        self._state_key = key

    def _recall_here(self, key: bytes) -> None:
        """The model is at the configuration of ``key`` with the frames read so far: remember them."""
        if self._configs.get(key) is None:
            self._configs.put(key, (self._frames, self._axes, self._rows, self._xyz))
        self._state_key = key

    def _moved(self) -> None:
        """The configuration changed: forget its frames (new containers: those of a
        configuration _recall remembers are kept there)."""
        self._frames, self._axes, self._rows, self._xyz = {}, {}, {}, {}
        self._torso_R = None
        self._state_key = None

    def _frame(self, name: str) -> np.ndarray:
        """``get_T_world_frame(name)`` of the current configuration (read-only)."""
        T = self._frames.get(name)
        if T is None:
            T = self._frames[name] = self.wrapper.get_T_world_frame(name)
        return T

    def get_q(self) -> np.ndarray:
        return self._state.q[self.idx]  # (fancy indexing copies)

    def _q_template(self) -> np.ndarray | None:
        """The model's q with the floating base at identity, when its other positions are
        exactly the actuated joints' (set_q then writes them all); else None."""
        q = np.array(self._state.q)
        if len(q) != 7 + len(self.idx) or sorted(self.idx.tolist()) != list(range(7, len(q))):
            return None
        q[:7] = (0, 0, 0, 0, 0, 0, 1)
        return q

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
        # ``self._torso().T @ v`` on floats: each sum from 0.0, first to last, as numpy
        # computes it for these 3-vectors (the same bits, tests/test_backends_kinematics_floats.py)
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._torso().tolist()
        a0, a1, a2 = self._axis_xyz(self.segments[column])
        return np.array((0.0 + r00 * a0 + r10 * a1 + r20 * a2, 0.0 + r01 * a0 + r11 * a1 + r21 * a2,
                         0.0 + r02 * a0 + r12 * a1 + r22 * a2))

    def _current_axis(self, sm: _SegmentModel) -> np.ndarray:
        """The segment's unit axis in the world frame, at the current configuration (read-only)."""
        v = self._axes.get(id(sm))
        if v is not None:
            return v
        if sm.facing is not None:
            T = self._frame(sm.carrier)
            v = T[:3, :3] @ sm.facing
            v = v / math.sqrt(float(v @ v))
        else:
            v = np.array(self._axis_xyz(sm))
        self._axes[id(sm)] = v
        return v

    def _frame_rows(self, name: str) -> list[list[float]]:
        """``_frame(name)`` as rows of Python floats (read-only)."""
        T = self._rows.get(name)
        if T is None:
            F = self._frames.get(name)
            T = self._rows[name] = (F if F is not None else self.wrapper.get_T_world_frame(name)).tolist()
        return T

    def _axis_xyz(self, sm: _SegmentModel) -> tuple[float, float, float]:
        """``_current_axis`` as three floats. A point-to-point segment's is computed on Python
        floats in the order numpy computes it (``b - a``, then ``v / sqrt(v @ v)``: its
        3-vector dot sums from 0.0, first to last), so the numbers are the same, bit for
        bit, at a fifth of the cost: the IK loop measures every segment at every step."""
        v = self._xyz.get(id(sm))
        if v is None:
            if sm.facing is not None:
                v = tuple(self._current_axis(sm).tolist())
            else:
                a, b = self._frame_rows(sm.origin), self._frame_rows(sm.end)
                x, y, z = b[0][3] - a[0][3], b[1][3] - a[1][3], b[2][3] - a[2][3]
                n = math.sqrt(0.0 + x * x + y * y + z * z)
                v = (x / n, y / n, z / n)
            self._xyz[id(sm)] = v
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

    def _measure_axis_fast(self, sm: _SegmentModel) -> np.ndarray:
        """``_measure_axis`` on Python floats: ``R.T @ v`` (R a view into the 4x4 frame)
        sums each row from 0.0, first to last, as numpy does: the same numbers."""
        (r00, r01, r02, _), (r10, r11, r12, _), (r20, r21, r22, _), _ = self._frame_rows(sm.carrier)
        a0, a1, a2 = self._axis_xyz(sm)
        return np.array((0.0 + r00 * a0 + r10 * a1 + r20 * a2, 0.0 + r01 * a0 + r11 * a1 + r21 * a2,
                         0.0 + r02 * a0 + r12 * a1 + r22 * a2))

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
        Rwl = self._torso()  # (read only: torso_rotation() is a copy for callers)
        aims = self._world_targets(Rwl, targets)  # {column: (world unit vector, its floats, Laban floats)}
        tws = {c: a[0] for c, a in aims.items()}  # targets, world frame
        targets = self._drop_settled(targets, aims)
        if not targets:
            return _clip(q_seed, self.lower, self.upper)
        movable, joint_idx, pos = self._plan(tuple(targets), tuple(fixed))
        self._mask_only(movable)
        self._aim_tasks(targets, tws, weights)
        self._set_posture(posture if posture is not None else q_seed, joint_idx)
        terms = [(self.segments[c], aims[c][2], weights.get(c, COLUMN_WEIGHTS[c]) if weights else COLUMN_WEIGHTS[c])
                 for c in targets]
        # the torso does not move during a solve (its joints are fixed or masked)
        return _clip(self._iterate(terms, aims, Rwl.T.tolist(), iterations, tol, pos), self.lower, self.upper)

    def _set_posture(self, ref: np.ndarray, joint_idx: list[tuple[str, int]]) -> None:
        """The posture task's reference: ``ref``'s values of the joints ``joint_idx``. The
        same joints and values as the last time are the task as it is (set_joints is
        idempotent): not set again (placo looks each joint up by name; the candidates of a
        key pose's freeing share one posture)."""
        ref = np.asarray(ref, float)
        key = (id(joint_idx), ref.tobytes())
        if key == self._posture_key:
            return
        r = ref.tolist()  # (the same floats as float(ref[i]))
        self.posture.set_joints({j: r[i] for j, i in joint_idx})
        self._posture_key = key

    def _world_targets(self, Rwl: np.ndarray, targets: Mapping[str, np.ndarray]) -> dict[str, tuple]:
        """Per target column: its unit vector in the world frame (``_unit(Rwl @ t)``, read-only),
        that vector's floats and the target's own floats. Remembered on the bytes of the torso
        rotation and of the target (and its stride: the same numpy call on the same input
        gives the same floats): a library asks for a few hundred distinct ones, ~1000 times."""
        memo = self._aims
        rkey = Rwl.tobytes()
        out = {}
        for c, t in targets.items():
            ta = np.asarray(t, float)
            key = (rkey, ta.tobytes(), ta.strides)
            hit = memo.get(key)
            if hit is None:
                tw = _unit(Rwl @ ta)
                tw.flags.writeable = False
                hit = (tw, tuple(tw.tolist()), tuple(ta.tolist()))
                memo.put(key, hit)
            out[c] = hit
        return out

    def _iterate(self, terms: list, aims: Mapping[str, tuple], Rlw: list[list[float]], iterations: int,
                 tol: float, pos: tuple[int, ...]) -> np.ndarray:
        """The QP steps of a solve (tasks aimed): the best iterate by ``_terms_cost``. A
        step's size is the largest change of a joint the solve moves (``pos``: their places
        in the model's q): the masked ones keep their bits (tests/test_backends_kinematics_floats.py)."""
        dynamic = [(sm, self.tasks[sm.column]) for sm, _t, _w in terms if sm.dynamic]
        state, idx = self._state, self.idx
        full = state.q
        prev = full.tolist()
        if not math.isfinite(sum(prev)):  # a seed that is not finite: the whole vector's step, as it was
            pos = tuple(int(i) for i in idx)
        best_q, best_cost = full[idx], self._terms_cost(terms, Rlw)
        best_cur, best_it, last_it, failed = None, -1, -1, False
        self.last_iterations = 0
        for it in range(iterations):
            self.last_iterations = it + 1
            for sm, task in dynamic:
                task.axis_frame = self._measure_axis_fast(sm)
            if it == 0:
                self._unsingular(terms, aims)
            try:
                self.solver.solve(True)
            except RuntimeError:
                self._moved()  # (the solver may have left the state changed)
                failed = True
                break  # infeasible QP: keep the best configuration so far
            self.wrapper.update_kinematics()
            self._moved()
            full = state.q
            cur = full.tolist()
            step = _step(cur, prev, pos)  # (NaN or inf when q is not finite)
            last_it = it
            if not math.isfinite(step) and not np.isfinite(full[idx]).all():
                break
            prev = cur
            if dynamic or step < tol or it == iterations - 1:
                # rigid carriers: a proper Gauss-Newton step, check the last iterate only
                cost = self._terms_cost(terms, Rlw)
                if cost < best_cost:
                    best_cur, best_it, best_cost = cur, it, cost  # (state.q may be a view: its floats kept)
            if step < tol:
                break
        if best_cur is not None:
            best_q = np.array(best_cur)[idx]
        # Keep the best iterate: with a re-measured (non-rigid) axis the task's Jacobian is
        # only approximate, and a step from an optimum can make things worse.
        if best_it != last_it:
            self.set_q(best_q)
        elif last_it >= 0 and not failed:
            # the model is at best_q (set_q of it again: nothing to do); ``full`` is the state's q
            # read after that last step (nothing has moved the model since)
            self._recall_here(full.tobytes())
        return best_q

    def _plan(self, cols: tuple[str, ...], fixed: tuple[str, ...]) -> tuple[frozenset[str], list[tuple[str, int]],
                                                                            tuple[int, ...]]:
        """The joints a solve for ``cols`` moves (their groups' less ``fixed``), each with its
        index, and their places in the model's q (cached: a seed table asks for the same few
        plans thousands of times)."""
        hit = self._plans.get((cols, fixed))
        if hit is None:
            groups = {self.robot.group_of_column(c) for c in cols}
            movable = frozenset({j for g in groups for j in self.robot.groups.get(g, ())} - set(fixed))
            ji = [(j, self.index[j]) for j in movable]
            hit = self._plans[(cols, fixed)] = (movable, ji, tuple(int(self.idx[i]) for _j, i in ji))
        return hit

    def _aim_tasks(self, targets: Mapping[str, np.ndarray], tws: Mapping[str, np.ndarray],
                   weights: Mapping[str, float] | None) -> None:
        """Point each targeted segment's task at its target (``tws``: world frame, unit) with
        its weight; the others get weight 0 and a parked axis."""
        for col, task in self.tasks.items():
            w = (weights.get(col, COLUMN_WEIGHTS[col]) if weights else COLUMN_WEIGHTS[col]) if col in targets else 0.0
            if col in targets:
                tw = tws[col]
                # the task holds this very (read-only) array's values already: setting them
                # again changes nothing (a freeing's candidates share all targets but one)
                if self._aimed.get(col) is not tw:
                    task.targetAxis_world = tw
                    self._aimed[col] = tw
                self._parked.discard(col)
            elif col not in self._parked:
                self._aimed.pop(col, None)
                # A weight-0 task still enters the QP, and an axis exactly on its (stale)
                # target has a NaN error (0 x NaN is NaN): park it on a direction no
                # segment points at exactly.
                task.targetAxis_world = _PARKED_AXIS
                self._parked.add(col)
            if self._weights.get(col) != w:  # configure() only when the weight changes
                task.configure(f"align_{col}", "soft", w)
                self._weights[col] = w

    def _drop_settled(self, targets: Mapping[str, np.ndarray], aims: Mapping[str, tuple]) -> Mapping[str, np.ndarray]:
        """``targets`` without the segments that are already exactly on their target and
        are the only targeted segment of their group: that group holds (its joints are not
        moved). Solving for them would put a NaN in the QP and fail the whole solve (the
        usual case: the head at `forward middle` from its rest pose). (The dot's sign on
        floats: where the cross product is below 1e-7 the unit vectors' dot is +-1, far
        from the rounding that could flip it.)"""
        drop = []
        for col in self._alone(tuple(targets)):
            cur = self._axis_xyz(self.segments[col])
            tw = aims[col][1]
            if cross_norm(cur, tw) < 1e-7 and cur[0] * tw[0] + cur[1] * tw[1] + cur[2] * tw[2] > 0:
                drop.append(col)
        return {c: t for c, t in targets.items() if c not in drop} if drop else targets

    def _alone(self, cols: tuple[str, ...]) -> list[str]:
        """The columns of ``cols`` that are the only one of their group (cached)."""
        hit = self._alones.get(cols)
        if hit is None:
            g = [self.robot.group_of_column(c) for c in cols]
            hit = self._alones[cols] = [c for c, gc in zip(cols, g) if g.count(gc) == 1]
        return hit

    def _terms_cost(self, terms: list, Rlw: list[list[float]]) -> float:
        """Sum of weight x (1 - cos) over ``terms`` (segment, Laban-frame target as 3 floats,
        weight): ``v = Rlw @ axis; d = v @ t`` on Python floats, each sum from 0.0, first to
        last, as numpy computes them for these 3-vectors (Rlw, given as rows, the transpose
        of a C-ordered 3 x 3)."""
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = Rlw
        c = 0.0
        for sm, (t0, t1, t2), w in terms:
            a0, a1, a2 = self._axis_xyz(sm)
            v0 = 0.0 + r00 * a0 + r01 * a1 + r02 * a2
            v1 = 0.0 + r10 * a0 + r11 * a1 + r12 * a2
            v2 = 0.0 + r20 * a0 + r21 * a1 + r22 * a2
            d = 0.0 + v0 * t0 + v1 * t1 + v2 * t2
            c += w * (1.0 - max(-1.0, min(1.0, d)))
        return c

    def _unsingular(self, terms: list, aims: Mapping[str, tuple]) -> None:
        """Before the first step: a target exactly (anti)parallel to its segment makes the
        task's Jacobian singular (NaN, infeasible QP); nudge it off the singularity (a lone
        segment already on its target was dropped by _drop_settled)."""
        for sm, _t, _w in terms:
            cur = self._axis_xyz(sm)
            tw_, tw_xyz, _ = aims[sm.column]
            if cross_norm(cur, tw_xyz) < 1e-7:
                tw = np.array(tw_)
                task = self.tasks[sm.column]
                perp = np.cross(tw, [0.0, 0.0, 1.0] if abs(tw[2]) < 0.9 else [1.0, 0.0, 0.0])
                perp /= np.linalg.norm(perp)
                nudged = tw + 1e-4 * perp if np.dot(cur, tw) > 0 else tw + 1e-2 * perp
                task.targetAxis_world = nudged / np.linalg.norm(nudged)
                self._aimed.pop(sm.column, None)

    def _mask_only(self, movable: frozenset[str]) -> None:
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
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._torso().tolist()
        out = {}
        for col, t in targets.items():
            # angle_deg(segment_vector(col), t) on floats: the torso's transpose @ the axis,
            # each sum from 0.0, first to last, as numpy computes it (the same bits)
            a0, a1, a2 = self._axis_xyz(self.segments[col])
            v = (0.0 + r00 * a0 + r10 * a1 + r20 * a2, 0.0 + r01 * a0 + r11 * a1 + r21 * a2,
                 0.0 + r02 * a0 + r12 * a1 + r22 * a2)
            t0, t1, t2 = np.asarray(t, float).tolist()
            out[col] = math.degrees(math.atan2(cross_norm(v, (t0, t1, t2)), 0.0 + v[0] * t0 + v[1] * t1 + v[2] * t2))
        return out


def _step(cur: list[float], prev: list[float], pos: tuple[int, ...]) -> float:
    """``max |cur - prev|`` over the places ``pos`` (0.0 for none), NaN when one is NaN: what
    ``np.abs(cur - prev).max()`` gives, on the few joints a solve moves."""
    step = 0.0
    for p in pos:
        d = abs(cur[p] - prev[p])
        if d > step:
            step = d
        elif d != d:
            return math.nan
    return step


def _unit(v: np.ndarray) -> np.ndarray:
    return v / math.sqrt(float(v @ v))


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
