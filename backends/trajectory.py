"""A compiled gesture: timed joint trajectory, key frames, diagnostics and fidelity.

:func:`check_limits` is the gate every trajectory passes before it leaves the compiler
(and that the edge runtime re-runs on what it receives): a position or velocity outside
the robot's limits is an error, never a warning.

No placo/pinocchio here: the runtime can load and check a trajectory without the IK stack.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from typing import Any

from laban.lang.errors import Diagnostic, LabanError, Severity

__all__ = ["Trajectory", "Keyframe", "LimitViolation", "check_limits", "assert_within_limits", "SCHEMA_VERSION"]

SCHEMA_VERSION = 1
POSITION_TOL = 1e-6  # [rad]
VELOCITY_TOL = 1e-6  # relative


@dataclass(frozen=True)
class Keyframe:
    """Joint positions [rad] at a key pose (time [s] after retiming) and the score symbols
    arriving there (``{"column", "value", "line", "col"}``)."""

    time: float
    positions: tuple[float, ...]
    symbols: tuple[dict, ...] = ()

    def to_json(self) -> dict:
        return {"time": round(self.time, 6), "positions": [round(p, 6) for p in self.positions],
                "symbols": list(self.symbols)}


class _Samples:
    """The descriptor of :class:`Trajectory`'s ``times``, ``positions`` and ``velocities``:
    always read as lists of floats, but the compiler may set the float64 numpy array it
    computed instead; the list is made from it (``tolist()``: the same floats) on the first
    read and replaces it. Converting ~150 x 17 samples twice was the report stage's
    largest cost, and many compiles are never read as lists: the edge runtime times and
    checks the arrays (:meth:`Trajectory.sample_arrays`), as does the limit gate."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            raise AttributeError(self.name)  # (for dataclasses: the field has no default)
        v = obj.__dict__[self.name]
        if not isinstance(v, list) and hasattr(v, "tolist"):
            v = obj.__dict__[self.name] = v.tolist()
        return v

    def __set__(self, obj: Any, value: Any) -> None:
        obj.__dict__[self.name] = value


_SAMPLES = ("times", "positions", "velocities")


def _stored(traj: Any, name: str) -> Any:
    """``traj.<name>`` as stored: the list, or the array not yet read as one."""
    d = getattr(traj, "__dict__", None)
    return d[name] if d is not None and name in d else getattr(traj, name)


def _unread(traj: Any) -> tuple[Any, Any, Any] | None:
    """``traj``'s samples as the arrays they were set as, when none was read as a list yet
    (a list once made may have been changed in place: then None)."""
    vals = tuple(_stored(traj, k) for k in _SAMPLES)
    return vals if all(not isinstance(v, list) and hasattr(v, "tolist") for v in vals) else None


@dataclass
class Trajectory:
    """Joint trajectory of one gesture on one robot.

    ``times`` [s] are uniform samples at ``rate`` [Hz] (last sample at the end);
    ``positions[i][j]`` [rad] and ``velocities[i][j]`` [rad/s] are joint ``joints[j]`` at
    ``times[i]``. ``fidelity`` = ``{"mean_deg", "max_deg", "within_floor", "per_symbol":
    [...]}`` measured by forward kinematics of the key frames."""

    robot: str
    gesture: str
    joints: list[str]
    times: list[float]
    positions: list[list[float]]
    velocities: list[list[float]]
    keyframes: list[Keyframe] = field(default_factory=list)
    diagnostics: list[Diagnostic] = field(default_factory=list)
    fidelity: dict = field(default_factory=dict)
    rate: float = 50.0

    times = _Samples()  # (the fields above, stored as lists or as the compiler's arrays)
    positions = _Samples()
    velocities = _Samples()

    @property
    def duration(self) -> float:
        return self.times[-1] if self.times else 0.0

    def sample_arrays(self) -> tuple[Any, Any, Any]:
        """(times [n], positions [n, joints], velocities [n, joints]) as float64 numpy
        arrays: the compiler's own when the lists were never read (shared: do not modify
        them), else converted from the lists."""
        got = _unread(self)
        if got is not None:
            return got
        import numpy as np

        return (np.asarray(self.times, float), np.asarray(self.positions, float),
                np.asarray(self.velocities, float))

    # -- output formats -----------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "schema": SCHEMA_VERSION,
            "robot": self.robot,
            "gesture": self.gesture,
            "rate": self.rate,
            "duration": round(self.duration, 6),
            "joints": list(self.joints),
            "times": [round(t, 6) for t in self.times],
            "positions": [[round(p, 6) for p in row] for row in self.positions],
            "velocities": [[round(v, 6) for v in row] for row in self.velocities],
            "keyframes": [k.to_json() for k in self.keyframes],
            "diagnostics": [_diag_json(d) for d in self.diagnostics],
            "fidelity": self.fidelity,
        }

    def to_json(self, indent: int | None = None) -> str:
        """The documented JSON schema (docs/backends.md)."""
        return json.dumps(self.to_dict(), indent=indent)

    def to_csv(self) -> str:
        """``time`` then one column per joint [rad], one row per sample."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["time", *self.joints])
        for t, row in zip(self.times, self.positions):
            w.writerow([f"{t:.6f}", *(f"{p:.6f}" for p in row)])
        return buf.getvalue()

    def to_naoqi(self) -> dict[str, Any]:
        """``names`` / ``angleLists`` / ``timeLists`` for ``ALMotion.angleInterpolation(names,
        angleLists, timeLists, True)``: per joint, the key frames where it moves (times > 0,
        strictly increasing). ``start`` is the pose to go to before playing."""
        names, angles, times = [], [], []
        for j, name in enumerate(self.joints):
            a_list, t_list = [], []
            last = self.keyframes[0].positions[j] if self.keyframes else 0.0
            for k in self.keyframes:
                if k.time <= 0.0:
                    continue
                a_list.append(round(k.positions[j], 6))
                t_list.append(round(k.time, 6))
                last = k.positions[j]
            if not t_list:
                a_list, t_list = [round(last, 6)], [round(max(self.duration, 0.02), 6)]
            names.append(name)
            angles.append(a_list)
            times.append(t_list)
        start = [round(p, 6) for p in self.keyframes[0].positions] if self.keyframes else []
        return {"names": names, "angleLists": angles, "timeLists": times, "isAbsolute": True,
                "start": dict(zip(self.joints, start))}

    def format(self, fmt: str) -> str:
        if fmt == "json":
            return self.to_json(indent=None)
        if fmt == "csv":
            return self.to_csv()
        if fmt == "naoqi":
            return json.dumps(self.to_naoqi())
        if fmt == "joint-trajectory-json":  # ROS 2 (laban.backends.ros), default topic
            from laban.backends.ros import to_rosbridge_json

            return to_rosbridge_json(self)
        raise LabanError(Diagnostic("ROB-E004", Severity.ERROR, f"unknown output format {fmt!r}",
                                    hint="valid formats: json, csv, naoqi, joint-trajectory-json (rosbag2: laban.backends.ros.write_rosbag2)"))

    @classmethod
    def from_dict(cls, d: dict) -> "Trajectory":
        diags = [Diagnostic(x["code"], Severity(x["severity"]), x["message"]) for x in d.get("diagnostics", [])]
        kfs = [Keyframe(k["time"], tuple(k["positions"]), tuple(k.get("symbols", ()))) for k in d.get("keyframes", [])]
        return cls(d["robot"], d["gesture"], list(d["joints"]), list(d["times"]), [list(r) for r in d["positions"]],
                   [list(r) for r in d["velocities"]], kfs, diags, d.get("fidelity", {}), d.get("rate", 50.0))

    def check_limits(self, robot: Any) -> list["LimitViolation"]:
        """Same as the module's :func:`check_limits` (empty list = within limits)."""
        return check_limits(self, robot)

    def summary(self) -> str:
        f = self.fidelity or {}
        counts: dict[str, int] = {}
        for dg in self.diagnostics:
            counts[dg.code] = counts.get(dg.code, 0) + 1
        diag = ", ".join(f"{c} x{n}" for c, n in sorted(counts.items())) or "none"
        return (f"{self.gesture} on {self.robot}: {self.duration:.2f} s, {len(self.joints)} joints, "
                f"{len(self.keyframes)} key frames, {len(self.times)} samples at {self.rate:g} Hz\n"
                f"fidelity: mean {f.get('mean_deg', float('nan')):.1f} deg, max {f.get('max_deg', float('nan')):.1f} deg "
                f"over {f.get('reachable', 0)} reachable symbols ({f.get('within_floor', 0)} within 1 deg of the robot's "
                f"floor); {f.get('unreachable', 0)} unreachable, {f.get('dropped', 0)} dropped"
                + (f", {f['moved']} moved to the other arm" if f.get("moved") else "") + "\n"
                f"diagnostics: {diag}")


def _diag_json(d: Diagnostic) -> dict:
    out = {"code": d.code, "severity": d.severity.value, "message": d.message,
           "file": d.span.file if d.span else None,
           "line": d.span.line if d.span else None, "col": d.span.col if d.span else None}
    for k, v in d.extra.items():
        if isinstance(v, (str, int, float, bool)) or v is None:
            out[k] = v
    return out


@dataclass(frozen=True)
class LimitViolation:
    kind: str  # "position" | "velocity" | "shape" | "time"
    joint: str
    time: float
    value: float
    limit: float

    def __str__(self) -> str:
        if self.kind in ("shape", "time"):
            return f"{self.kind}: {self.joint}"
        unit = "rad" if self.kind == "position" else "rad/s"
        return f"{self.joint} {self.kind} {self.value:.4f} {unit} beyond {self.limit:.4f} at t={self.time:.3f} s"


def check_limits(traj: Trajectory, robot: Any, *, max_report: int = 20,
                 arrays: tuple[Any, Any, Any] | None = None) -> list[LimitViolation]:
    """Every sample within the robot's position limits and every velocity within its
    velocity limit (and finite); times increasing. Returns the violations (empty = ok).

    ``robot`` is a :class:`laban.backends.robots.Robot` or a robot name. ``arrays``:
    (times, positions, velocities) as float64 numpy arrays whose ``tolist()`` the
    trajectory's lists are (checked without converting the lists back: the same floats);
    by default the arrays the trajectory was made of when its lists were never read
    (:class:`_Samples`)."""
    if isinstance(robot, str):
        from laban.backends.robots import get_robot

        robot = get_robot(robot)
    import numpy as np  # vectorised: ~50x faster than a Python loop over samples

    if arrays is None:
        arrays = _unread(traj)  # the compiler's arrays, never read as lists
    out: list[LimitViolation] = []
    n = len(traj.joints)
    for j in traj.joints:
        if j not in robot.limits:
            out.append(LimitViolation("shape", f"unknown joint {j!r} for {robot.name}", 0.0, 0.0, 0.0))
    if out:
        return out
    lims = [robot.limits[j] for j in traj.joints]
    n_t, n_p, n_v = (len(_stored(traj, k)) for k in _SAMPLES)
    if n_p != n_t or n_v != n_t:
        return [LimitViolation("shape", "times, positions and velocities differ in length", 0.0, 0.0, 0.0)]
    if arrays is not None:
        T, P, V = arrays
        if T.shape != (n_t,) or P.shape != (len(T), n) or V.shape != P.shape:
            arrays = None  # not the trajectory's own: check its lists
    T = np.asarray(traj.times, dtype=float) if arrays is None else T
    # T[1:] > T[:-1] is np.diff(T) > 0 (IEEE: a - b > 0 exactly when a > b, gradual underflow)
    if len(T) > 1 and not (rising := T[1:] > T[:-1]).all():
        i = int(np.argmin(rising)) + 1
        return [LimitViolation("time", f"times not increasing at index {i}", float(T[i]), float(T[i]), float(T[i - 1]))]
    if arrays is None:
        try:
            P = np.asarray(traj.positions, dtype=float).reshape(len(T), n)
            V = np.asarray(traj.velocities, dtype=float).reshape(len(T), n)
        except ValueError:
            return [LimitViolation("shape", "a row has the wrong number of joints", 0.0, 0.0, 0.0)]
    return _beyond(traj.joints, lims, T, P, V, max_report)


def _beyond(joints: list[str], lims: list[Any], T: Any, P: Any, V: Any, max_report: int) -> list[LimitViolation]:
    """The samples of ``P`` and ``V`` (rows at times ``T``) beyond the limits ``lims`` of
    ``joints``, at most ``max_report`` of them."""
    import numpy as np

    lo = np.array([lim.lower for lim in lims]) - POSITION_TOL
    hi = np.array([lim.upper for lim in lims]) + POSITION_TOL
    vm = np.array([lim.velocity for lim in lims]) * (1 + VELOCITY_TOL) + 1e-9
    bad_p = ~(np.isfinite(P) & (P >= lo) & (P <= hi))
    bad_v = ~(np.isfinite(V) & (np.abs(V) <= vm))
    bad = bad_p | bad_v
    out: list[LimitViolation] = []
    if not bad.any():  # (the usual answer: np.nonzero of a 2-D mask costs more than the rest)
        return out
    for i, j in zip(*np.nonzero(bad)):
        if bad_p[i, j]:
            p = float(P[i, j])
            out.append(LimitViolation("position", joints[j], float(T[i]), p,
                                      lims[j].lower if p < lims[j].lower else lims[j].upper))
        if bad_v[i, j]:
            out.append(LimitViolation("velocity", joints[j], float(T[i]), float(V[i, j]), lims[j].velocity))
        if len(out) >= max_report:
            break
    return out


def assert_within_limits(traj: Trajectory, robot: Any, arrays: tuple[Any, Any, Any] | None = None) -> None:
    """Raise LabanError ROB-E005 listing the violations, if any (``arrays``: see
    :func:`check_limits`)."""
    bad = check_limits(traj, robot, arrays=arrays)
    if bad:
        msg = "; ".join(str(b) for b in bad[:5])
        raise LabanError(Diagnostic("ROB-E005", Severity.ERROR,
                                    f"trajectory for {traj.robot} exceeds joint limits: {msg}",
                                    hint="this is a bug in laban's compiler if it came from `laban compile`"))
