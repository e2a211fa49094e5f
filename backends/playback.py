"""Play a compiled trajectory on the MuJoCo model: the documented controller.

Per driven joint, a position actuator (``kp``, ``kv``) receives

    ctrl = q_ref + (kv / kp) * qdot_ref        (velocity feed-forward)

so its force is ``kp (q_ref - q) + kv (qdot_ref - qdot)``; gravity compensation is added
through the actuator (and clipped with it at the URDF effort), and so is the joint's
dry friction when the URDF declares one (``<dynamics friction>``, MuJoCo's
``frictionloss``), in the direction of the commanded velocity: a position loop tuned to
the link's inertia cannot push through it (Centauro's head pitch, 10 N m of friction on
a 0.06 kg m^2 joint, lagged 3.8 deg behind every move without it), and a joint
controller compensates it as it does gravity. ``q_ref``/``qdot_ref`` are
the trajectory's samples, interpolated at every MuJoCo step with cubic Hermite splines
(positions and velocities of the trajectory: exact for its minimum-jerk segments up to
the sampling). The command held during a step is the reference at the step's *end*
(where the joint should be at the next sample, as a streaming joint controller is given
its next set-point): commanding the step's start instead lags by a whole step, which at
the 4 ms step doubled the tracking error (median RMS 0.26 -> 0.61 deg on Pepper).
The whole run is one ``mujoco.rollout`` call (the stepping loop in C).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from laban.backends.trajectory import Trajectory
from laban.backends.simmodel import SimModel

__all__ = ["SimResult", "simulate", "reference"]


@dataclass
class SimResult:
    """Samples at every MuJoCo step: ``times`` [s] (n,), ``q_ref``/``q`` [rad],
    ``qd_ref``/``qd`` [rad/s], ``tau`` [N m] actuator force at each joint (n, joints),
    in the order of ``SimModel.joints``; ``wall`` [s] spent stepping."""

    times: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    wall: float

    def q_at(self, t: float) -> np.ndarray:
        i = int(np.clip(np.searchsorted(self.times, t), 0, len(self.times) - 1))
        if i > 0 and abs(self.times[i - 1] - t) < abs(self.times[i] - t):
            i -= 1
        return self.q[i]

    @property
    def realtime_factor(self) -> float:
        return float(self.times[-1] / self.wall) if self.wall > 0 and len(self.times) else float("inf")


def _columns(sm: SimModel, traj: Trajectory) -> np.ndarray:
    pos = {j: i for i, j in enumerate(traj.joints)}
    missing = [j for j in sm.joints if j not in pos]
    if missing:
        from laban.lang.errors import Diagnostic, LabanError, Severity

        raise LabanError(Diagnostic("VER-E002", Severity.ERROR,
                                    f"trajectory for {traj.robot} has no joint {missing[0]!r} of the model"))
    return np.array([pos[j] for j in sm.joints], int)


def reference(sm: SimModel, traj: Trajectory, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """q_ref, qdot_ref at ``times`` (cubic Hermite on the trajectory's samples)."""
    cols = _columns(sm, traj)
    T = np.asarray(traj.times, float)
    P = np.asarray(traj.positions, float)[:, cols]
    V = np.asarray(traj.velocities, float)[:, cols]
    if len(T) < 2:
        return np.repeat(P[:1], len(times), 0), np.zeros((len(times), len(cols)))
    t = np.clip(times, T[0], T[-1])
    i = np.clip(np.searchsorted(T, t, side="right") - 1, 0, len(T) - 2)
    h = (T[i + 1] - T[i])[:, None]
    s = ((t - T[i])[:, None]) / h
    p0, p1, v0, v1 = P[i], P[i + 1], V[i] * h, V[i + 1] * h
    s2, s3 = s * s, s * s * s
    q = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * v0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * v1
    qd = ((6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * v0 + (-6 * s2 + 6 * s) * p1 + (3 * s2 - 2 * s) * v1) / h
    return q, qd


FRICTION_VEL = 0.2
"""[rad/s] below this commanded speed the friction feed-forward fades out linearly (no
chatter at a held pose, where the friction holds the joint by itself). MuJoCo's
``frictionloss`` is a soft constraint that reaches its full force only past a small speed:
on Centauro's head pitch the worst error over four gestures was 1.2 deg with 0.02 rad/s,
0.5 with 0.1, 0.2-0.3 with 0.2, 1.9 with 0.5 (Talos's 1 N m joints: the same within
0.05 deg for any of them)."""


def friction_feedforward(sm: SimModel, qd_ref: np.ndarray) -> np.ndarray:
    """[N m] (n, joints): each driven joint's dry friction (the model's ``frictionloss``)
    in the direction of the commanded velocity ``qd_ref`` (n, joints)."""
    fl = np.asarray(sm.model.dof_frictionloss, float)[sm.dof_adr]
    if not fl.any():
        return np.zeros_like(qd_ref)
    return fl * np.clip(qd_ref / FRICTION_VEL, -1.0, 1.0)


def simulate(sm: SimModel, traj: Trajectory, *, settle: float = 0.3) -> SimResult:
    """Play ``traj`` from its first sample (at rest) and ``settle`` [s] beyond its end."""
    import mujoco
    import mujoco.rollout

    m = sm.model
    dt = sm.timestep
    n = int(np.ceil((traj.duration + settle) / dt))
    times = (np.arange(n) + 1) * dt  # state after each step
    # The command during step k is the reference at the step's end (times[k]).
    q_ref_c, qd_ref_c = reference(sm, traj, times)
    ctrl = q_ref_c + (sm.kv / sm.kp) * qd_ref_c if sm.controller.velocity_feedforward else q_ref_c
    ctrl = ctrl + (sm.damping / sm.kp) * qd_ref_c if sm.controller.velocity_feedforward else ctrl
    ctrl = ctrl + friction_feedforward(sm, qd_ref_c) / sm.kp
    d = mujoco.MjData(m)
    d.qpos[sm.qpos_adr] = reference(sm, traj, np.zeros(1))[0][0]
    mujoco.mj_forward(m, d)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state0, spec)
    t0 = time.perf_counter()
    _, sens = mujoco.rollout.rollout(m, d, state0[None, :], ctrl[None, :, :])
    wall = time.perf_counter() - t0
    sens = sens[0]
    k = len(sm.joints)
    q, qd, tau = sens[:, :k], sens[:, k:2 * k], sens[:, 2 * k:3 * k]
    q_ref, qd_ref = reference(sm, traj, times)
    return SimResult(times, q_ref, qd_ref, q, qd, tau, wall)
