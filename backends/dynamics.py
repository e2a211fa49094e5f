"""Rigid-body dynamics of a robot for the retimer: how fast may a move accelerate?

A robot.toml gives one flat acceleration limit per joint. What an actuator can really
deliver for acceleration is its effort *minus what gravity already takes*, and the
acceleration that buys depends on the inertia the joint moves (a torso yaw carrying two
outstretched arms, a shoulder lifting a long arm). The verifier's model (backends/simmodel.py)
clips each position actuator at the URDF effort, with gravity compensation routed through
the same actuator, so a move planned at the flat limit saturates while accelerating
(``laban verify``: reason ``tracking``).

:class:`Dynamics` wraps a fixed-base pinocchio model of ``robot.urdf_text()`` (root link
welded, like the verifier's model): gravity torques (``computeGeneralizedGravity``), the
joint-space inertia (``crba``) and inverse dynamics (``rnea``), plus the armature the
verifier adds (``ControllerConfig.armature_per_kg`` x total mass). :class:`TorqueAwareAccel`
is the ``amax`` the compiler hands to the retimer (``motion.plan_timing``): called with a
move it returns per-joint acceleration limits such that the torque the move needs stays
within ``SAFETY`` of what each actuator has left after gravity. The move's joints share one
minimum-jerk profile, so its torque at phase u is ``g(q(u)) + h(q(u), u) / T^2`` (inertia
and velocity-product terms both scale as 1/T^2): ``h`` is computed by RNEA at nine phases
(the peaks of acceleration and deceleration, the peak velocity and between), at every
actuated joint (also those that do not move: a torso pitch holding the trunk while the
torso yaws), with the rest of the body where the score has it then. Gravity's sign counts: decelerating an arm that rises
into a horizontal pose is *helped* by gravity, so the room is
``SAFETY * (effort - friction - sign(h) g)`` (the URDF's dry friction: the verifier's
controller pushes through it; its joint damping, where at that T it would take the actuator
past its whole effort: ``TorqueAwareAccel._damped``); the shortest T that fits every joint and phase gives
each moving joint its acceleration limit ``PEAK_ACC |dq| / T^2`` (min with the
description's). For a single joint this is ``SAFETY * (effort - |g|) / M_jj``. Joints that
cannot hold the pose at all (effort - |gravity| <= 1 % of the effort) are left to the
description's limit: that is a property of the robot (verify reports ``effort``), and no
slowing would fix it.

Cached per robot and thread (:func:`dynamics_for`): pinocchio data objects are scratch space.
"""

from __future__ import annotations

import math
import threading
from typing import Callable, Sequence

import numpy as np
import pinocchio as pin

from laban.backends.memo import Memo
from laban.backends.motion import PEAK_ACC, Move
from laban.backends.robots.description import Robot

__all__ = ["Dynamics", "TorqueAwareAccel", "TorqueLimit", "dynamics_for", "SAFETY", "HOLD_FLOOR", "HOLD_SHARE"]

SAFETY = 0.7
"""Share of the torque left after gravity a move may use: the rest is the feedback
controller's headroom (other groups moving at the same time, the PD's own transients: its
gains are sized for the rest pose's inertia, so a torso yaw carrying outstretched arms
overshoots the ideal torque by ~1.5x). Measured on Talos (docs/backends.md): 1.0 leaves
open_two_arms saturating (tracking); 0.6-0.8 passed the same 62/92 gestures (at 0.6 a
changed timeline made paths.py stage one thanks move differently: path)."""

M_PER_SHARE = 0.1  # [m] an effort 10 % of a joint's limit beyond HOLD_SHARE weighs like 10 mm of contact
HOLD_SHARE = 0.9
"""A key pose is holdable when gravity takes at most this share of each actuated joint's
URDF effort (keyposes.py): the rest is the controller's headroom to hold it against its
own transients (the verifier fails a pose whose gravity torque exceeds the effort)."""

HOLD_FLOOR = 0.01
"""Joints with less than this share of their effort left after gravity cannot be helped by
slowing down (the pose itself is the problem): their description's limit applies. 5 % left
Talos' thanks saturating: a shoulder at 97 % of its effort still needs a slow move."""
SHARES_MEMO_SIZE = 100_000  # gravity shares remembered per robot (LRU)
TORQUE_MEMO_SIZE = 50_000  # torque-model answers remembered per robot (LRU; the library: ~9000 moves)


class Dynamics:
    """Fixed-base pinocchio model of one robot, in the compiler's joint order
    (``joint_names``: the Kinematics order); not thread-safe, use :func:`dynamics_for`."""

    def __init__(self, robot: Robot, joint_names: Sequence[str], armature_per_kg: float | None = None):
        from laban.backends.simmodel import DEFAULT_CONTROLLER  # cheap: mujoco is imported lazily

        self.robot = robot
        self.model = pin.buildModelFromXML(robot.urdf_text())
        up = np.asarray(robot.root_up, float)
        if not np.allclose(up, (0.0, 0.0, 1.0)):  # robot.toml [frames] root_up: gravity along -up
            self.model.gravity.linear = -9.81 * up / np.linalg.norm(up)
        self.data = self.model.createData()
        self.joint_names = list(joint_names)
        n = len(self.joint_names)
        self._qi = np.full(n, -1, int)
        self._vi = np.full(n, -1, int)
        for k, j in enumerate(self.joint_names):
            jid = self.model.getJointId(j)
            if jid < self.model.njoints and self.model.joints[jid].nq == 1:
                self._qi[k] = self.model.joints[jid].idx_q
                self._vi[k] = self.model.joints[jid].idx_v
        self._mapped = self._vi >= 0
        self._vm = self._vi[self._mapped]
        # compiler order == pinocchio order (every joint known): no copies in the inner loop
        self._identity = (self.model.nq == self.model.nv == n and np.array_equal(self._qi, np.arange(n))
                          and np.array_equal(self._vi, np.arange(n)))
        self._v, self._a = np.zeros(self.model.nv), np.zeros(self.model.nv)
        self.q_fixed = pin.neutral(self.model)  # joints the compiler does not know stay here
        for j, v in robot.rest.items():
            jid = self.model.getJointId(j)
            if jid < self.model.njoints and self.model.joints[jid].nq == 1:
                self.q_fixed[self.model.joints[jid].idx_q] = v
        self.mass = float(sum(i.mass for i in self.model.inertias))
        apk = DEFAULT_CONTROLLER.armature_per_kg if armature_per_kg is None else armature_per_kg
        self.armature = apk * self.mass
        # The verifier drives (and clips at the URDF effort) every output joint but mimics;
        # the others are welded: they take any torque.
        actuated = set(robot.joints) - set(robot.mimic)
        eff = np.full(n, math.inf)
        arm = np.zeros(n)
        for k, j in enumerate(self.joint_names):
            if j in actuated and self._mapped[k]:
                e = float(self.model.effortLimit[self._vi[k]])
                eff[k] = e if e > 0 else math.inf
                arm[k] = self.armature
        self.effort = eff
        # the URDF's dry friction (<dynamics friction>), which the verifier's controller
        # pushes through on every move (backends/playback.py): a moving joint has that much less
        fr = np.zeros(n)
        fr[self._mapped] = np.asarray(self.model.friction, float)[self._vm]
        self.friction = np.where([j in actuated for j in self.joint_names], fr, 0.0)
        # the viscous damping the verifier puts on each driven joint, which its controller
        # feeds forward through the same clipped actuator (b qdot_ref, docs/verify.md)
        self.damping = np.where(arm > 0, DEFAULT_CONTROLLER.damping_per_kg * self.mass, 0.0)
        self._arm = arm
        self.actuated = np.array([j in actuated and self._mapped[k] for k, j in enumerate(self.joint_names)])
        self.usable = self.actuated & np.isfinite(eff)  # joints whose torque is limited
        self.usable_idx = np.flatnonzero(self.usable)
        self._usable_effort = eff[self.usable_idx]  # (effort_shares' denominator)
        self.torque_memo = Memo("torque model", TORQUE_MEMO_SIZE)  # see TorqueAwareAccel._compute_many
        self._shares = Memo("gravity shares", SHARES_MEMO_SIZE)  # configuration -> effort_shares (read-only)

    def _full(self, q: np.ndarray) -> np.ndarray:
        qf = self.q_fixed.copy()
        qf[self._qi[self._mapped]] = np.asarray(q, float)[self._mapped]
        return qf

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Static gravity torque [N m] at each joint (compiler order; 0 for unknown joints)."""
        g = pin.computeGeneralizedGravity(self.model, self.data, self._full(q))
        out = np.zeros(len(self.joint_names))
        out[self._mapped] = g[self._vi[self._mapped]]
        return out

    def effort_shares(self, q: np.ndarray) -> np.ndarray:
        """|gravity torque| / URDF effort of each effort-limited joint (``usable_idx`` order):
        above 1 the joint cannot hold the pose. Remembered per configuration (an LRU kept
        across compiles: the key-pose check asks again for the poses it already judged, and
        gestures share key poses)."""
        q = np.asarray(q, float)
        key = q.tobytes()
        hit = self._shares.get(key)
        if hit is None:
            if self._identity and q.shape == (self.model.nq,):  # gravity(q) is pinocchio's g itself
                g = pin.computeGeneralizedGravity(self.model, self.data, q)[self.usable_idx]
            else:
                g = self.gravity(q)[self.usable_idx]
            hit = np.abs(g) / self._usable_effort
            hit.flags.writeable = False
            self._shares.put(key, hit)
        return hit

    def forget(self) -> None:
        """Drop the remembered gravity shares."""
        self._shares.clear()

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia [kg m^2] (compiler order), with the verifier's armature on the
        actuated joints."""
        M = pin.crba(self.model, self.data, self._full(q))
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        out = np.zeros((len(self.joint_names), len(self.joint_names)))
        v = self._vi[self._mapped]
        out[np.ix_(self._mapped, self._mapped)] = M[np.ix_(v, v)]
        out[np.diag_indices_from(out)] += self._arm
        return out

    def gravity_and_motion(self, q: np.ndarray, idx: np.ndarray, qd: np.ndarray,
                           qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(gravity torque, torque of the motion alone) [N m], compiler order: one model
        configuration for both (the retimer's inner loop: ~15 us on Pepper)."""
        qf = q if self._identity else self._full(q)
        v, a = self._v, self._a
        vi = self._vi[idx]
        v[:] = 0.0
        a[:] = 0.0
        v[vi] = qd
        a[vi] = qdd
        g = pin.computeGeneralizedGravity(self.model, self.data, qf).copy()
        tau = pin.rnea(self.model, self.data, qf, v, a) - g
        if self._identity:
            go, to = g, tau
        else:
            n = len(self.joint_names)
            go, to = np.zeros(n), np.zeros(n)
            go[self._mapped] = g[self._vm]
            to[self._mapped] = tau[self._vm]
        to[idx] += self._arm[idx] * qdd
        return go, to

    def phases_gravity_and_motion(self, bodies: np.ndarray, idx: np.ndarray | None, QD: np.ndarray | None,
                                  QDD: np.ndarray | None, parts: list | None = None,
                                  rows: list | None = None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`gravity_and_motion` at each row of ``bodies`` (one configuration per
        phase; ``QD``/``QDD``: the moving joints' velocities and accelerations, one row per
        phase): (G, H), one row per phase. ``parts``: several moves at once, ``[(idx, QD,
        QDD), ...]``, each on the next ``len(QD)`` rows of ``bodies`` (then ``idx``, ``QD``,
        ``QDD`` are not used). The same calls on the same values, without the per-call
        set-up (the torque model's inner loop: its Python around pinocchio was four fifths
        of its time). ``rows``: a list to which the phases' joint velocity rows (pinocchio
        order, 0 where still) are appended, when that is the compiler's order."""
        parts = [(idx, QD, QDD)] if parts is None else parts
        n = len(bodies)
        if not self._identity:
            G = np.empty((n, len(self.joint_names)))
            H = np.empty_like(G)
            p = 0
            for ix, qd, qdd in parts:
                for r in range(len(qd)):
                    G[p], H[p] = self.gravity_and_motion(bodies[p].copy(), ix, qd[r], qdd[r])
                    p += 1
            return G, H
        V, A, spans = self._phase_rows(parts, n)
        if rows is not None:
            rows.append(V)
        return self._passes(bodies, V, A, spans)

    def _phase_rows(self, parts: list, n: int) -> tuple[np.ndarray, np.ndarray, list]:
        """Every phase's joint velocities and accelerations (pinocchio order, 0 where still):
        the rows the scratch vectors held phase by phase; and each part's (rows, joints, QDD)."""
        nv = self.model.nv
        V = np.zeros((n, nv))
        A = np.zeros((n, nv))
        spans = []
        p = 0
        for ix, qd, qdd in parts:
            spans.append((slice(p, p + len(qd)), ix, qdd))
            V[p:p + len(qd), self._vi[ix]] = qd
            A[p:p + len(qd), self._vi[ix]] = qdd
            p += len(qd)
        return V, A, spans

    def _passes(self, bodies: np.ndarray, V: np.ndarray, A: np.ndarray, spans: list) -> tuple[np.ndarray, np.ndarray]:
        """(G, H) of :meth:`phases_gravity_and_motion` from the rows of :meth:`_phase_rows`
        (compiler order == pinocchio order)."""
        model, data = self.model, self.data
        gravity, rnea = pin.computeGeneralizedGravity, pin.rnea
        n = len(bodies)
        G = np.empty((n, model.nv))
        H = np.empty_like(G)
        for p in range(n):
            q = bodies[p]
            G[p] = gravity(model, data, q)
            H[p] = rnea(model, data, q, V[p], A[p])
        H -= G  # = rnea(...) - g, phase by phase
        for rows, ix, qdd in spans:
            H[rows, ix] += self._arm[ix] * qdd  # the armature, as gravity_and_motion adds it
        return G, H

    def torques(self, q: np.ndarray, idx: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Joint torques [N m] (compiler order) when joints ``idx`` move at velocities ``qd``
        and accelerations ``qdd`` at configuration ``q`` (the others still): inverse
        dynamics (RNEA) with gravity, plus the verifier's armature."""
        v = np.zeros(self.model.nv)
        a = np.zeros(self.model.nv)
        vi = self._vi[idx]
        v[vi] = qd
        a[vi] = qdd
        tau = pin.rnea(self.model, self.data, self._full(q), v, a)
        out = np.zeros(len(self.joint_names))
        out[self._mapped] = tau[self._vi[self._mapped]]
        out[idx] += self._arm[idx] * qdd
        return out


def _minjerk_phase(u: float) -> tuple[float, float, float, float]:
    """(u, s, s', s'') of the minimum-jerk profile at phase u (times T^0, T^-1, T^-2)."""
    return (u, 10 * u**3 - 15 * u**4 + 6 * u**5, 30 * u**2 - 60 * u**3 + 30 * u**4, 60 * u - 180 * u**2 + 120 * u**3)


# Phases where a move's torque is checked: the peaks of acceleration (u = 0.211) and
# deceleration (0.789), where gravity and inertia add up or cancel, those near the peak
# velocity (centrifugal coupling: a torso yaw pulls on the torso pitch), and enough in
# between that the pose of most gravity on the way is among them (an arm swung through
# the horizontal at 92 % of its effort: TALOS `dummy` saturated with four phases).
_PHASES = tuple(_minjerk_phase(u) for u in (0.1, 0.2113, 0.3, 0.4, 0.5, 0.6, 0.7, 0.7887, 0.9))
_PHASE_U = np.array([p[0] for p in _PHASES])
_PHASE_S = np.array([p[1] for p in _PHASES])
_PHASE_DS = np.array([p[2] for p in _PHASES])
_PHASE_DDS = np.array([p[3] for p in _PHASES])


class TorqueLimit:
    """Why a move was torque-limited: ``joint`` (compiler index) needs ``torque`` [N m] of
    inertial torque at the move's peak acceleration over ``duration`` [s]; it has ``effort``
    [N m], of which gravity takes ``gravity`` [N m]."""

    __slots__ = ("joint", "duration", "effort", "gravity")

    def __init__(self, joint: int, duration: float, effort: float, gravity: float):
        self.joint, self.duration, self.effort, self.gravity = joint, duration, effort, gravity


class TorqueAwareAccel:
    """``amax(move) -> per-joint acceleration limits [rad/s^2]`` for ``motion.plan_timing``
    (see the module docstring). ``base``: the description's limits (compiler order);
    ``body_at(t)``: the whole configuration at score time ``t`` (other groups' joints are
    taken from it); ``bodies_at(ts)``, if given: the same for an array of times at once
    (rows of a new array). Results are cached per (joints, times, q0, q1)."""

    def __init__(self, dyn: Dynamics, base: np.ndarray, body_at: Callable[[float], np.ndarray],
                 safety: float = SAFETY, hold_floor: float = HOLD_FLOOR,
                 bodies_at: Callable[[np.ndarray], np.ndarray] | None = None):
        self.dyn = dyn
        self.base = np.asarray(base, float)
        self.body_at = body_at
        self.bodies_at = bodies_at
        self.safety = safety
        self.hold_floor = hold_floor
        self._cache: dict[tuple, tuple[np.ndarray, TorqueLimit | None]] = {}
        self._base_key = self.base.tobytes()
        self._base_list = self.base.tolist()
        # per effort-limited joint: its effort, effort - friction and the hold floor's
        # torque (the same floats _torque's expressions gave per move); None: every column
        cols = dyn.usable_idx
        eff = dyn.effort[cols]
        self._cols = None if np.array_equal(cols, np.arange(len(dyn.effort))) else cols
        self._eff, self._eff_free, self._hold = eff, eff - dyn.friction[cols], hold_floor * eff
        self._damping = dyn.damping[cols]

    def _key(self, m: Move) -> tuple:
        # remembered on the move (for the arrays and times it has: moves are not edited)
        hit = m.__dict__.get("_tkey")
        if hit is not None and hit[0] is m.idx and hit[1] is m.q0 and hit[2] is m.q1 and hit[3] == (m.t0, m.t1):
            return hit[4]
        key = (tuple(int(i) for i in m.idx), round(m.t0, 6), round(m.t1, 6), _rounded(m.q0), _rounded(m.q1))
        m.__dict__["_tkey"] = (m.idx, m.q0, m.q1, (m.t0, m.t1), key)
        return key

    def prepare(self, moves: Sequence[Move]) -> None:
        """Work out at once the answers ``self(m)`` will give, in this order, for the moves
        the retimer is about to ask about (``motion.plan_timing``): the first move of each
        cache key sets its answer, as one call after the other would; the rest of the body
        at all their phases in one call, the torque model of all in one batch."""
        todo: dict[tuple, Move] = {}
        for m in moves:
            key = self._key(m)
            if key not in self._cache and key not in todo:
                todo[key] = m
        if todo:
            for key, hit in zip(todo, self._compute_many(list(todo.values()))):
                self._cache[key] = hit

    def _bodies(self, ts: np.ndarray) -> np.ndarray:
        if self.bodies_at is not None:
            return self.bodies_at(ts)
        bodies = np.empty((len(ts), len(self.base)))
        for p, t in enumerate(ts.tolist()):
            bodies[p] = self.body_at(t)
        return bodies

    def _compute_many(self, ms: list[Move]) -> list[tuple[np.ndarray, TorqueLimit | None]]:
        """The answer for each move; a function of (joints, q0, dq, the body at its phases)
        alone, so remembered across moves and compiles in ``dyn.torque_memo`` (gestures
        repeat moves between the same poses with the body still)."""
        dyn, P = self.dyn, len(_PHASES)
        out: list = [(self.base, None)] * len(ms)
        live = []  # (position, joints, q0, dq) of the moves that move
        for k, m in enumerate(ms):
            q0 = np.asarray(m.q0, float)
            dq = np.asarray(m.q1, float) - q0
            if len(dq) and not float(np.abs(dq).max()) < 1e-12 and len(dyn.usable_idx):
                live.append((k, np.asarray(m.idx, int), q0, dq))
        if not live:
            return out
        # t0 + u * (t1 - t0), phase by phase: the same floats as move by move
        t0 = np.array([ms[k].t0 for k, *_ in live])[:, None]
        span = np.array([ms[k].t1 - ms[k].t0 for k, *_ in live])[:, None]
        bodies = self._bodies((t0 + _PHASE_U * span).ravel())
        todo: dict[bytes, list] = {}  # memo key -> [rows of bodies, joints, dq, positions]
        for j, (k, idx, q0, dq) in enumerate(live):
            B = bodies[j * P:(j + 1) * P]
            B[:, idx] = ms[k].q0 + _PHASE_S[:, None] * dq
            key = (idx.tobytes(), q0.tobytes(), dq.tobytes(), B.tobytes(), self._base_key, self.safety,
                   self.hold_floor)
            hit = dyn.torque_memo.get(key) if key not in todo else None
            if hit is not None:
                out[k] = hit
            else:
                todo.setdefault(key, [B, idx, dq, []])[3].append(k)
        if todo:
            items = list(todo.values())
            for (key, (_, _, _, ks)), hit in zip(todo.items(), self._torque_many(items)):
                dyn.torque_memo.put(key, hit)
                for k in ks:
                    out[k] = hit
        return out

    def _torque_many(self, items: list) -> list[tuple[np.ndarray, TorqueLimit | None]]:
        """The torque model of each ``(bodies, joints, dq, _)``: one pinocchio pass over all
        their phases, the room and durations element by element over all (the same
        operations on the same floats as move by move), the answer move by move."""
        dyn, P = self.dyn, len(_PHASES)
        bodies = items[0][0] if len(items) == 1 else np.concatenate([x[0] for x in items])
        # row p of each move: ds * dq and dds * dq of phase p (the same products as phase by phase)
        parts = [(idx, _PHASE_DS[:, None] * dq, _PHASE_DDS[:, None] * dq) for _, idx, dq, _ in items]
        rows: list = []  # the velocity rows, when in the compiler's columns: ds * dq of the move, 0 elsewhere
        G, H = dyn.phases_gravity_and_motion(bodies, None, None, None, parts=parts, rows=rows)
        V = rows[0] if rows else None
        # H: inertial + velocity-product torque of the move over T = 1 s (both scale as
        # 1/T^2). Gravity helps (opposite signs) or takes from (same signs) what is left.
        cols, eff = self._cols, self._eff
        Gu, Hu = (G, H) if cols is None else (G[:, cols], H[:, cols])
        room = self.safety * (self._eff_free - np.sign(Hu) * Gu)
        aH = np.abs(Hu)
        hopeless = (eff - np.abs(Gu) <= self._hold) | (room <= 0)
        aH[hopeless] = 0.0
        t2 = aH / np.maximum(room, 1e-12)  # T^2 the torque at each joint needs
        if V is not None:  # = the scattered ds * dq below: the same products, +0.0 off the move's joints
            ds = V if cols is None else V[:, cols]
        else:
            ds = np.concatenate([_PHASE_DS[:, None] * _scatter(dq, idx, dyn.usable_idx) for _, idx, dq, _ in items])
        bV = np.abs(ds) * self._damping
        bV[hopeless] = 0.0
        self._damped(t2, aH, room, bV)
        t2 = t2.reshape(len(items), P * len(eff))
        flats = t2.argmax(axis=1).tolist()  # per move: the first largest, as its own argmax
        return [self._answer(idx, dq, float(t2[j, f]), f, G[j * P:(j + 1) * P])
                for j, ((_, idx, dq, _), f) in enumerate(zip(items, flats))]

    def _answer(self, idx: np.ndarray, dq: np.ndarray, T2: float, flat: int,
                G: np.ndarray) -> tuple[np.ndarray, TorqueLimit | None]:
        """The limits of a move whose joints need T^2 = ``T2`` (at phase and column ``flat``)."""
        if T2 <= 1e-12:
            return self.base, None
        p, c = divmod(flat, len(self._eff))
        k = c if self._cols is None else int(self._cols[c])
        # every moving joint of the move at T: its peak acceleration PEAK_ACC |dq| / T^2 where
        # below the description's (np.minimum's choice); element by element in Python floats,
        # the same IEEE products and quotients as the arrays' (a move has a handful of joints)
        out = self.base.copy()
        base, lowered = self._base_list, False
        for i, d in zip(idx.tolist(), dq.tolist()):
            ad = abs(d)
            if ad > 1e-12:
                a = PEAK_ACC * ad / T2
                if a < base[i]:
                    out[i] = a
                    lowered = True
        if not lowered:
            return out, None
        return out, TorqueLimit(k, math.sqrt(T2), float(self.dyn.effort[k]), float(abs(G[p, k])))

    def _damped(self, t2: np.ndarray, aH: np.ndarray, room: np.ndarray, bV: np.ndarray) -> None:
        """Stretch ``t2`` (in place) where the verifier's joint damping, ``bV / T`` at the
        move's velocity (``bV``: over T = 1 s), would take the actuator past its whole
        effort at the duration the inertia alone needs: there T is the one at which inertia
        and damping together fit the room, ``aH / T^2 + bV / T = room``. Below that, the
        headroom SAFETY leaves absorbs it (the bundled robots' trajectories: unchanged).
        ManiSkill's Fetch (a 0.32 N m head pan on a 110 kg robot: 0.22 N m s/rad) saturated
        on fast head turns."""
        T = np.sqrt(t2)
        over = (bV > 0) & (bV > (room / self.safety - room) * T)
        if not over.any():
            return
        a, b, r = aH[over], bV[over], room[over]
        # 1 / T: np.where(a > 1e-12, (sqrt(b^2 + 4 a r) - b) / (2 a), r / b), each branch
        # only where it is chosen (the same element-wise operations; b > 0 where over)
        x = r / b
        quad = a > 1e-12
        if quad.any():
            a, b, r = a[quad], b[quad], r[quad]
            x[quad] = (np.sqrt(b * b + 4 * a * r) - b) / (2 * a)
        t2[over] = np.maximum(t2[over], 1.0 / x ** 2)

    def _get(self, m: Move) -> tuple[np.ndarray, TorqueLimit | None]:
        key = self._key(m)
        hit = self._cache.get(key)
        if hit is None:
            hit = self._compute_many([m])[0]
            self._cache[key] = hit
        return hit

    def __call__(self, m: Move) -> np.ndarray:
        return self._get(m)[0]

    def limit(self, m: Move) -> TorqueLimit | None:
        """The torque limit behind the move's acceleration limits, when it is below the
        description's; None otherwise."""
        return self._get(m)[1]


_CACHE: dict[tuple[int, int], tuple[Robot, Dynamics]] = {}


def _rounded(q) -> bytes:
    """``np.round(q, 5).tobytes()`` (np.round is the array's own ``round``, behind a wrapper)."""
    return q.round(5).tobytes() if type(q) is np.ndarray else np.round(q, 5).tobytes()


def _scatter(dq: np.ndarray, idx: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """The move's ``dq`` (on its joints ``idx``) on the columns ``cols`` (0 elsewhere)."""
    full = np.zeros(int(max(idx.max(initial=-1), cols.max(initial=-1))) + 1)
    full[idx] = dq
    return full[cols]


def dynamics_for(robot: Robot, joint_names: Sequence[str]) -> Dynamics:
    """The cached :class:`Dynamics` of a robot, one per thread."""
    key = (id(robot), threading.get_ident())
    hit = _CACHE.get(key)
    if hit is None or hit[0] is not robot or hit[1].joint_names != list(joint_names):
        hit = (robot, Dynamics(robot, joint_names))
        _CACHE[key] = hit
    return hit[1]
