"""NAOqi's argument forms -> per-joint timed keys -> smooth references.

ALMotion takes one joint or a list, a chain name, angles as a scalar, a list of scalars or
a list of lists, times likewise, absolute or relative to the current angles. This module
turns every accepted form into :class:`JointPath` objects (one per joint: the keys on the
simulation clock) and raises :class:`~.joints.NaoqiError` with NAOqi's wording for the
rest (unknown joint, mismatched lengths, non-increasing or non-positive times).

Between keys the reference is a monotone cubic (Fritsch-Carlson tangents, zero velocity at
the first and last key): it passes through every key, never overshoots between two keys,
so a path whose keys are inside the joint's range stays inside it. With the dense keys the
laban driver sends (the compiled trajectory's samples) it reproduces the compiled motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .joints import JointCatalog, NaoqiError

__all__ = ["JointPath", "interpolation_paths", "speed_paths", "hold_path", "MIN_DURATION", "SPEED_PEAK"]

MIN_DURATION = 0.02  # [s] the shortest move ALMotion performs
SPEED_PEAK = 1.5  # peak velocity of a cubic with zero end slopes = 1.5 * |dq| / T


@dataclass(frozen=True)
class JointPath:
    """One joint's reference: ``times`` [s, simulation clock] strictly increasing,
    ``angles`` [rad], ``slopes`` [rad/s] at the keys."""

    joint: str
    times: np.ndarray
    angles: np.ndarray
    slopes: np.ndarray

    @property
    def end(self) -> float:
        return float(self.times[-1])

    def at(self, t: float) -> tuple[float, float]:
        """(q, qdot) at ``t``: the first key's angle before it, the last after it."""
        T, A, S = self.times, self.angles, self.slopes
        if t <= T[0]:
            return float(A[0]), 0.0
        if t >= T[-1]:
            return float(A[-1]), 0.0
        i = int(np.searchsorted(T, t, side="right")) - 1
        h = T[i + 1] - T[i]
        s = (t - T[i]) / h
        s2, s3 = s * s, s * s * s
        q = (2 * s3 - 3 * s2 + 1) * A[i] + (s3 - 2 * s2 + s) * h * S[i] + (-2 * s3 + 3 * s2) * A[i + 1] + (s3 - s2) * h * S[i + 1]
        qd = ((6 * s2 - 6 * s) * A[i] + (3 * s2 - 4 * s + 1) * h * S[i] + (-6 * s2 + 6 * s) * A[i + 1]
              + (3 * s2 - 2 * s) * h * S[i + 1]) / h
        return float(q), float(qd)


def _monotone_slopes(t: np.ndarray, a: np.ndarray) -> np.ndarray:
    n = len(t)
    s = np.zeros(n)
    if n < 3:
        return s
    d = np.diff(a) / np.diff(t)
    for k in range(1, n - 1):
        if d[k - 1] * d[k] > 0:
            h0, h1 = t[k] - t[k - 1], t[k + 1] - t[k]
            w0, w1 = 2 * h1 + h0, h1 + 2 * h0
            s[k] = (w0 + w1) / (w0 / d[k - 1] + w1 / d[k])  # weighted harmonic mean: no overshoot
    return s


def _path(joint: str, t0: float, q0: float, times: Sequence[float], angles: Sequence[float]) -> JointPath:
    t = np.concatenate([[t0], t0 + np.asarray(times, float)])
    a = np.concatenate([[q0], np.asarray(angles, float)])
    return JointPath(joint, t, a, _monotone_slopes(t, a))


def hold_path(joint: str, t0: float, q: float) -> JointPath:
    return JointPath(joint, np.array([t0, t0 + MIN_DURATION]), np.array([q, q]), np.zeros(2))


def _number(v: Any, what: str, method: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise NaoqiError("ALMotion", method, f"{what} must be a finite number, got {v!r}")
    return float(v)


def _per_joint(values: Any, n: int, what: str, method: str) -> list[list[float]]:
    """Scalar, [scalar]*n, or [[...]]*n -> n lists of numbers."""
    if not isinstance(values, (list, tuple)):
        return [[_number(values, what, method)] for _ in range(n)]
    vals = list(values)
    if n == 1 and vals and all(not isinstance(v, (list, tuple)) for v in vals):
        return [[_number(v, what, method) for v in vals]]  # one joint, a list of keys
    if len(vals) != n:
        raise NaoqiError("ALMotion", method, f"{what}: {len(vals)} entries for {n} joints (the sizes must match)")
    out = []
    for v in vals:
        items = v if isinstance(v, (list, tuple)) else [v]
        if not items:
            raise NaoqiError("ALMotion", method, f"{what}: an empty list")
        out.append([_number(x, what, method) for x in items])
    return out


def interpolation_paths(cat: JointCatalog, method: str, names: Any, angle_lists: Any, time_lists: Any,
                        is_absolute: Any, now: float, current: dict[str, float]) -> list[JointPath]:
    """``ALMotion.angleInterpolation(names, angleLists, timeLists, isAbsolute)`` as paths
    starting at ``now`` from the ``current`` angles."""
    joints = cat.expand("ALMotion", method, names)
    if not isinstance(is_absolute, bool):
        raise NaoqiError("ALMotion", method, f"isAbsolute must be a bool, got {is_absolute!r}")
    angles = _per_joint(angle_lists, len(joints), "angleLists", method)
    flat = isinstance(time_lists, (list, tuple)) and all(not isinstance(t, (list, tuple)) for t in time_lists)
    if flat and len(joints) > 1 and time_lists and all(len(a) == len(time_lists) > 1 for a in angles):
        time_lists = [list(time_lists)] * len(joints)  # one time list shared by every joint
    times = _per_joint(time_lists, len(joints), "timeLists", method)
    paths = []
    for j, a, t in zip(joints, angles, times):
        if len(a) != len(t):
            raise NaoqiError("ALMotion", method, f"{j}: {len(a)} angles for {len(t)} times (the sizes must match)")
        if t[0] <= 0 or any(t1 <= t0 for t0, t1 in zip(t, t[1:])):
            raise NaoqiError("ALMotion", method, f"{j}: times must be positive and strictly increasing, got {t}")
        base = 0.0 if is_absolute else current[j]
        keys = [cat.clip(j, base + x) for x in a]
        paths.append(_path(j, now, current[j], t, keys))
    return paths


def speed_paths(cat: JointCatalog, method: str, names: Any, targets: Any, fraction: Any, now: float,
                current: dict[str, float], relative: bool = False) -> list[JointPath]:
    """One key per joint, reached at ``fraction`` of the joints' maximum velocity; all the
    joints of one call arrive together (the slowest sets the time)."""
    joints = cat.expand("ALMotion", method, names)
    f = _number(fraction, "fractionMaxSpeed", method)
    if not 0.0 < f <= 1.0:
        raise NaoqiError("ALMotion", method, f"fractionMaxSpeed must be in ]0, 1], got {f}")
    goals = [v[0] for v in _per_joint(targets, len(joints), "angles", method)]
    if isinstance(targets, (list, tuple)) and any(isinstance(v, (list, tuple)) and len(v) != 1 for v in targets):
        raise NaoqiError("ALMotion", method, "angles: one angle per joint")
    keys = [cat.clip(j, (current[j] if relative else 0.0) + g) for j, g in zip(joints, goals)]
    duration = MIN_DURATION
    for j, k in zip(joints, keys):
        vmax = cat.velocity[cat.index(j)] * f
        duration = max(duration, SPEED_PEAK * abs(k - current[j]) / vmax)
    return [_path(j, now, current[j], [duration], [k]) for j, k in zip(joints, keys)]
