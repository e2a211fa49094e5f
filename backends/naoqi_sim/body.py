"""The simulated body: the verifier's MuJoCo model stepped on its own thread.

Every joint follows a :class:`~.interpolation.JointPath` (a hold at the rest posture to
begin with) through the verifier's controller: position actuators, velocity feed-forward
``ctrl = q_ref + (kv + damping) / kp * qdot_ref``, gravity compensation. Commands from
the services replace paths under a lock; the physics thread reads them once a frame.

The clock is the simulation's. ``realtime=True`` paces it to the wall clock (the default
of ``laban naoqi-sim``); ``realtime=False`` steps as fast as it can while something moves
or a caller waits for a time, and stands still when idle, so a test's blocking calls
return as soon as the simulated motion is done.

What the robot did is recorded: ``log()`` returns the commanded and measured joint angles
at every frame (50 Hz) and the calls that arrived, stamped on the simulation clock.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import threading
import time
from typing import Any, Callable

import numpy as np

from .interpolation import JointPath, hold_path
from .joints import JointCatalog

__all__ = ["SimBody", "Event", "FRAME"]

FRAME = 0.02  # [s] one physics frame: the log's sample period and the wall-clock check


@dataclasses.dataclass(frozen=True)
class Event:
    """A call or an event: ``t`` on the simulation clock [s], ``wall`` on the process's
    monotonic clock [s] (when it arrived), ``kind`` ("angleInterpolation", "say",
    "bookmark", ...) and its ``detail``."""

    t: float
    kind: str
    detail: Any
    wall: float


class SimBody:
    """``SimBody("pepper")``: build the model, start the physics thread.

    Thread-safe: ``command(paths, owner)``, ``angles()``, ``wait_until(t)``,
    ``set_stiffness(joint, s)`` may be called from any thread."""

    def __init__(self, robot: Any = "pepper", *, realtime: bool = True) -> None:
        from laban.backends.robots import get_robot
        from laban.backends.simmodel import build_model

        base = get_robot(robot)
        joints = tuple(j for j in base.model_joints if j not in base.mimic)
        # Every joint the URDF has is driven here (NAO's legs too): the verifier's model
        # drives the gesture joints only.
        self.robot = dataclasses.replace(base, joints=joints)
        self.sm = build_model(self.robot)
        self.catalog = JointCatalog.for_robot(self.robot, tuple(self.sm.joints))
        self.realtime = realtime
        import mujoco

        self._mj = mujoco
        self.model = self.sm.model
        self.data = mujoco.MjData(self.model)
        self.rest = {j: self.catalog.clip(j, self.robot.rest.get(j, 0.0)) for j in self.catalog.names}
        self.data.qpos[self.sm.qpos_adr] = [self.rest[j] for j in self.catalog.names]
        mujoco.mj_forward(self.model, self.data)
        self._kp = self.model.actuator_gainprm[:, 0].copy()
        self._bias = self.model.actuator_biasprm[:, :3].copy()
        self.stiffness = {j: 1.0 for j in self.catalog.names}
        self._paths: dict[str, JointPath] = {j: hold_path(j, 0.0, q) for j, q in self.rest.items()}
        self._owner: dict[str, int] = {j: 0 for j in self.catalog.names}
        self._ids = itertools.count(1)
        self._cv = threading.Condition()  # the clock, the paths, the log, the events
        self._step = threading.Lock()  # the MuJoCo model and data while stepping
        self._time = float(self.data.time)
        self._q = self.data.qpos[self.sm.qpos_adr].copy()
        self._waiting = 0
        self._stop = False
        self._log_t: list[float] = []
        self._log_q: list[np.ndarray] = []
        self._log_ref: list[np.ndarray] = []
        self.events: list[Event] = []
        self.lag_max = 0.0
        self.listeners: list[Callable[[str, Any], None]] = []
        self._t_wall0 = time.perf_counter()
        self._thread = threading.Thread(target=self._run, name="naoqi-sim-physics", daemon=True)
        self._thread.start()

    # -- clock and state ----------------------------------------------------------------------
    def now(self) -> float:
        """The simulation clock [s] (the end of the last physics frame)."""
        return self._time

    def angles(self, joints: list[str], use_sensors: bool = True) -> list[float]:
        """Measured (``use_sensors``) or commanded angles [rad]. Reads the last frame's
        snapshot: never waits for the physics thread."""
        if use_sensors:
            q = self._q
            return [float(q[self.catalog.index(j)]) for j in joints]
        t, paths = self._time, self._paths
        return [paths[j].at(t)[0] for j in joints]

    def commanded(self) -> dict[str, float]:
        """The reference angle of every joint now (relative commands start from here)."""
        t, paths = self._time, self._paths
        return {j: p.at(t)[0] for j, p in paths.items()}

    def note(self, kind: str, detail: Any = None) -> float:
        """Record a call or an event on the simulation clock; returns that time."""
        with self._cv:
            t = self._time
            self.events.append(Event(t, kind, detail, time.perf_counter()))
        for f in list(self.listeners):
            f(kind, detail)
        return t

    # -- commands -----------------------------------------------------------------------------
    def command(self, paths: list[JointPath], kind: str = "motion") -> int:
        """Start ``paths`` (replacing what those joints were doing); returns the task id."""
        with self._cv:
            task = next(self._ids)
            new = dict(self._paths)  # copy-on-write: readers take the dict without a lock
            for p in paths:
                new[p.joint] = p
                self._owner[p.joint] = task
            self._paths = new
            # stamped with the paths' start (the clock may have moved on while the call was parsed)
            self.events.append(Event(min(float(p.times[0]) for p in paths), kind,
                                     {"task": task, "joints": [p.joint for p in paths], "end": max(p.end for p in paths)},
                                     time.perf_counter()))
            self._cv.notify_all()
        return task

    def wait_task(self, task: int, joints: list[str], end: float, timeout: float | None = None) -> bool:
        """Block until the simulation clock reaches ``end`` or another call takes one of
        the task's joints (NAOqi kills the older task). True when it ran to its end."""
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._cv:
            self._waiting += 1
            self._cv.notify_all()
            try:
                while not self._stop:
                    if any(self._owner[j] != task for j in joints):
                        return False
                    if self.now() >= end - 1e-9:
                        return True
                    left = None if deadline is None else deadline - time.monotonic()
                    if left is not None and left <= 0:
                        return False
                    self._cv.wait(0.05 if left is None else min(left, 0.05))
                return False
            finally:
                self._waiting -= 1

    def wait_until(self, t: float) -> None:
        with self._cv:
            self._waiting += 1
            self._cv.notify_all()
            try:
                while not self._stop and self.now() < t - 1e-9:
                    self._cv.wait(0.05)
            finally:
                self._waiting -= 1

    def is_active(self, joints: list[str] | None = None) -> bool:
        with self._cv:
            t = self.now()
            return any(self._paths[j].end > t for j in (joints or self.catalog.names))

    def hold(self, joints: list[str]) -> int:
        """Stop those joints where their reference is now (ALMotion.killAll and friends)."""
        now = self.commanded()
        t = self.now()
        return self.command([hold_path(j, t, now[j]) for j in joints], kind="hold")

    def set_stiffness(self, joint: str, s: float) -> None:
        """0 = limp (no actuator torque), 1 = the controller's full gains."""
        i = self.catalog.index(joint)
        s = min(max(float(s), 0.0), 1.0)
        with self._step:
            self.stiffness[joint] = s
            self.model.actuator_gainprm[i, 0] = self._kp[i] * s
            self.model.actuator_biasprm[i, :3] = self._bias[i] * s

    # -- physics ------------------------------------------------------------------------------
    def _active(self) -> bool:
        t = self.now()
        return self._waiting > 0 or any(p.end > t for p in self._paths.values())

    def _run(self) -> None:
        mj, m, d, sm = self._mj, self.model, self.data, self.sm
        dt = float(m.opt.timestep)
        per = max(1, int(round(FRAME / dt)))
        ff = (sm.kv + sm.damping) / sm.kp if sm.controller.velocity_feedforward else np.zeros(len(sm.joints))
        names = self.catalog.names
        wall0, sim0 = time.perf_counter(), self.now()
        self._record(np.array([self._paths[j].at(0.0)[0] for j in names]))
        while True:
            with self._cv:
                if self._stop:
                    return
                if not self.realtime and not self._active():
                    self._cv.wait(0.05)
                    wall0, sim0 = time.perf_counter(), self.now()
                    continue
                paths = dict(self._paths)
                t_start = self.now()
            ctrl = np.empty((per, len(names)))
            ref = None
            for k in range(per):
                t = t_start + (k + 1) * dt
                q, qd = zip(*(paths[j].at(t) for j in names))
                ref = np.asarray(q)
                ctrl[k] = ref + ff * np.asarray(qd)
            with self._step:
                for k in range(per):
                    d.ctrl[:] = ctrl[k]
                    mj.mj_step(m, d)
            with self._cv:
                self._q = d.qpos[sm.qpos_adr].copy()
                self._time = float(d.time)
                self._record(ref)
                self._cv.notify_all()
            if self.realtime:
                ahead = (self.now() - sim0) - (time.perf_counter() - wall0)
                if ahead > 0:
                    time.sleep(ahead)
                else:
                    self.lag_max = max(self.lag_max, -ahead)

    def _record(self, ref: np.ndarray) -> None:
        self._log_t.append(self._time)
        self._log_q.append(self._q)
        self._log_ref.append(ref.copy())

    def log(self) -> dict[str, Any]:
        """``{"joints", "times", "q", "q_ref", "events"}``: arrays on the simulation clock."""
        with self._cv:
            return {"joints": list(self.catalog.names), "times": np.asarray(self._log_t),
                    "q": np.asarray(self._log_q), "q_ref": np.asarray(self._log_ref), "events": list(self.events)}

    def realtime_factor(self) -> float:
        """Simulated seconds per wall second since the last reset of the pacing."""
        return math.nan if not self._log_t else self.now() / max(time.perf_counter() - self._t_wall0, 1e-9)

    def close(self) -> None:
        with self._cv:
            self._stop = True
            self._cv.notify_all()
        self._thread.join(timeout=2.0)
