"""Timing of a performance: utterance length, word marks, the stroke, time scaling.

Pure functions. Two clocks meet here: the speech clock (word marks from a TTS engine, or
an estimate from words per minute) and the motion clock (the compiled trajectory). The
runtime aligns them with one number, the time scale ``k`` of the trajectory (``k > 1``
slower), and one offset (when the motion starts relative to the speech).

Scaling a compiled trajectory by ``k`` multiplies velocities by ``1/k`` and accelerations
by ``1/k^2``, so the fastest scale a robot allows is known exactly from the trajectory:
:func:`min_scale`. The runtime never goes below it; it slows down instead (RUN-W001).
"""

from __future__ import annotations

import copy
import functools
import math
import re
from bisect import bisect_right
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Sequence

from laban.backends.motion import LIMIT_MARGIN

__all__ = [
    "WordMark", "parse_word_marks", "estimate_utterance", "utterance_end", "count_words", "find_trigger",
    "stroke_pose", "stroke_keyframe", "min_scale", "scale_trajectory", "warp_trajectory", "DEFAULT_WPM", "VELOCITY_MARGIN",
    "ACCELERATION_MARGIN",
]

DEFAULT_WPM = 150.0  # [words/min] a typical conversational TTS rate
VELOCITY_MARGIN = LIMIT_MARGIN  # scaled velocities stay at most 99.5 % of a limit (as the compiler)
ACCELERATION_MARGIN = LIMIT_MARGIN  # peak acceleration estimated from the samples (finite differences)

_WORD = re.compile(r"[A-Za-z0-9\u00C0-\uFFFF]+(?:['\u2019][A-Za-z]+)?")


@dataclass(frozen=True)
class WordMark:
    """A spoken word and when it starts/ends [s] on the speech clock (0 = speech start)."""

    word: str
    start: float
    end: float | None = None


def count_words(text: str) -> int:
    return len(_WORD.findall(text))


def estimate_utterance(text: str, wpm: float = DEFAULT_WPM) -> float:
    """Estimated speaking time [s] of ``text`` at ``wpm`` words per minute (at least one
    word's time, so an empty sentence still gets a short gesture)."""
    return max(1, count_words(text)) * 60.0 / wpm


def parse_word_marks(marks: Any) -> list[WordMark]:
    """Word marks from ``[(word, start[, end]), ...]`` or ``[{"word", "start", "end"?}]``.

    Raises ValueError naming the bad entry (the caller turns it into a LabanError)."""
    if marks is None:
        return []
    if not isinstance(marks, (list, tuple)):
        raise ValueError("word_times must be a list of (word, start[, end]) entries")
    out: list[WordMark] = []
    last = -math.inf
    for i, m in enumerate(marks):
        if isinstance(m, WordMark):
            w, s, e = m.word, m.start, m.end
        elif isinstance(m, dict):
            w, s, e = m.get("word"), m.get("start"), m.get("end")
        elif isinstance(m, (list, tuple)) and len(m) in (2, 3):
            w, s, e = m[0], m[1], (m[2] if len(m) == 3 else None)
        else:
            raise ValueError(f"word_times[{i}]: expected (word, start[, end]), got {m!r}")
        if not isinstance(w, str):
            raise ValueError(f"word_times[{i}].word must be a string")
        for label, v in (("start", s), ("end", e)):
            if v is None and label == "end":
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"word_times[{i}].{label} must be a number >= 0 [s], got {v!r}")
        if s < last:
            raise ValueError(f"word_times[{i}].start {s} is before the previous word's start {last}")
        if e is not None and e < s:
            raise ValueError(f"word_times[{i}].end {e} is before its start {s}")
        last = s
        out.append(WordMark(w, float(s), None if e is None else float(e)))
    return out


def utterance_end(marks: Sequence[WordMark], wpm: float = DEFAULT_WPM) -> float:
    """When the last word ends [s] (its start plus one word's time when no end is given)."""
    if not marks:
        return 0.0
    last = marks[-1]
    return last.end if last.end is not None else last.start + 60.0 / wpm


def find_trigger(marks: Sequence[WordMark], trigger: str | None) -> int | None:
    """Index of the word mark where the trigger word/phrase starts, or None.

    Both sides go through the engine's normaliser, so a trigger ``"can not"`` matches the
    mark ``"cannot"`` and ``"do not like"`` matches ``"don't", "like"``."""
    if not trigger or not marks:
        return None

    want = _normalized(trigger)
    if not want:
        return None
    stream: list[tuple[str, int]] = []
    for i, m in enumerate(marks):
        stream.extend((tok, i) for tok in _normalized(m.word))
    toks = [t for t, _ in stream]
    for j in range(len(toks) - len(want) + 1):
        if toks[j:j + len(want)] == want:
            return stream[j][1]
    for j, t in enumerate(toks):  # a phrase the TTS split differently: its first word
        if t == want[0]:
            return stream[j][1]
    return None


@functools.lru_cache(maxsize=8192)
def _normalized(word: str) -> tuple[str, ...]:
    """The engine's normalised tokens of ``word`` (cached: the same words come back)."""
    from laban.stdlib_gestures.engine.text import normalize

    return tuple(normalize(word).split())


# -- the stroke ----------------------------------------------------------------------------

_EXTENT_COLUMNS = {"right_arm": 1.0, "left_arm": 1.0, "right_forearm": 0.5, "left_forearm": 0.5, "head": 0.25}


def _angle_from_down(v: Iterable[float]) -> float:
    x, y, z = v
    n = math.sqrt(x * x + y * y + z * z) or 1.0
    return math.acos(max(-1.0, min(1.0, -z / n)))


def stroke_pose(score: Any) -> tuple[int, float, float, tuple[tuple[str, int | None, int | None], ...]]:
    """The key pose of greatest extent of a flat IR score.

    Extent = how far the body is from the rest posture (arms hanging): the weighted sum
    over arm, forearm and head segments of the angle [rad] between the segment and
    straight down, plus the torso turn. Ties go to the earliest pose. Returns (index in
    ``key_poses``, time [s] in the score's own timing, extent, the arriving symbols as
    ``(column, line, col)`` to find the same pose in a compiled trajectory)."""
    from laban.compiler import ir
    from laban.compiler.passes.timing import to_seconds

    kps = ir.key_poses(to_seconds(score))
    best = (-1.0, 0, 0.0, ())
    for i, kp in enumerate(kps):
        if kp.time <= 1e-9 and len(kps) > 1:
            continue  # the start pose is where the gesture comes from, not its stroke
        ext = 0.0
        for col, st in kp.targets.items():
            if col == "torso" and isinstance(st.value, ir.Turn):
                ext += math.radians(abs(st.value.degrees)) * 0.5
            elif st.vector is not None and col in _EXTENT_COLUMNS:
                ext += _EXTENT_COLUMNS[col] * _angle_from_down(st.vector)
        if ext > best[0] + 1e-9:
            arriving = tuple((c, st.symbol.span.line if st.symbol and st.symbol.span else None,
                              st.symbol.span.col if st.symbol and st.symbol.span else None)
                             for c, st in kp.targets.items() if st.arriving and st.symbol is not None)
            best = (ext, i, kp.time, arriving)
    ext, i, t, arriving = best
    return i, t, max(ext, 0.0), arriving


def stroke_keyframe(traj: Any, pose_index: int, pose_time: float, arriving: Sequence[tuple], score_duration: float) -> int:
    """Index of the trajectory key frame of the stroke pose.

    By the arriving symbols' source positions first (the compiler copies them into the
    key frames), else by the pose order, else by relative time."""
    kfs = traj.keyframes
    if not kfs:
        return 0
    want = {(c, ln, col) for c, ln, col in arriving if ln is not None}
    if want:
        for i, kf in enumerate(kfs):
            have = {(s.get("column"), s.get("line"), s.get("col")) for s in kf.symbols}
            if want & have:
                return i
    if traj.duration > 0 and score_duration > 0:
        rel = pose_time / score_duration * traj.duration
        return min(range(len(kfs)), key=lambda i: abs(kfs[i].time - rel))
    return min(pose_index, len(kfs) - 1)


# -- time scaling ----------------------------------------------------------------------------


def min_scale(times, velocities, vmax, amax) -> tuple[float, int | None]:
    """The smallest time scale ``k`` keeping every velocity and acceleration within limits
    (``k < 1`` = faster than compiled) and the joint index that sets it.

    ``times`` [n] s, ``velocities`` [n, j] rad/s, ``vmax``/``amax`` [j] rad/s, rad/s^2."""
    import numpy as np

    V = np.abs(np.asarray(velocities, float))
    if V.size == 0:
        return 0.0, None
    kv = V.max(axis=0) / (np.asarray(vmax, float) * VELOCITY_MARGIN)
    T = np.asarray(times, float)
    if len(T) > 2:
        A = np.abs(np.diff(np.asarray(velocities, float), axis=0) / np.diff(T)[:, None])
        ka = np.sqrt(A.max(axis=0) / (np.asarray(amax, float) * ACCELERATION_MARGIN))
    else:
        ka = np.zeros_like(kv)
    k = np.maximum(kv, ka)
    j = int(np.argmax(k))
    return float(k[j]), j


def scale_trajectory(traj: Any, k: float, *, T=None, Q=None, V=None) -> Any:
    """``traj`` played ``k`` times slower (``k < 1`` faster), resampled at its own rate:
    :func:`warp_trajectory` with one segment."""
    if not (k > 0 and math.isfinite(k)):
        raise ValueError(f"time scale must be > 0, got {k}")
    if abs(k - 1.0) < 1e-9:
        out = copy.copy(traj)  # = replace(traj, ...) without reading its samples as lists
        out.diagnostics = list(traj.diagnostics)  # a copy: callers add diagnostics
        return out
    return warp_trajectory(traj, (0.0, traj.duration), (k,), T=T, Q=Q, V=V)


def _time_warp(src: list[float], dst: list[float], ks: list[float]) -> Callable[[float], float]:
    """Source time -> warped time: segment ``j`` starts at ``src[j]``, played ``ks[j]``
    times slower from ``dst[j]`` (bisect on the same floats as ``np.searchsorted`` of the
    arrays, and the same IEEE operations as their numpy scalars)."""

    def warp(t: float) -> float:
        j = min(max(bisect_right(src, t) - 1, 0), len(ks) - 1)
        return float(dst[j] + (t - src[j]) * ks[j])

    return warp


def warp_trajectory(traj: Any, breaks: Sequence[float], scales: Sequence[float], *, T=None, Q=None, V=None) -> Any:
    """``traj`` with its time stretched piecewise: the source interval ``breaks[i] ..
    breaks[i+1]`` [s] played ``scales[i]`` times slower, resampled at the trajectory's rate.

    Positions between samples come from cubic Hermite interpolation of the samples'
    positions and velocities (the compiler's minimum-jerk moves are smooth, so the error
    is far below a milli-radian at 50 Hz); velocities are divided by the segment's scale.
    Key frame times map through the same warp. ``T``/``Q``/``V``: the samples as numpy
    arrays when the caller has them. Breaks fall on key poses, where the compiled moves end
    at rest, so the velocity steps between segments are small."""
    import numpy as np

    from laban.backends.trajectory import Keyframe, Trajectory

    ks = np.asarray(scales, float)
    if len(breaks) != len(ks) + 1 or not np.all(np.isfinite(ks)) or np.any(ks <= 0):
        raise ValueError(f"bad warp: breaks {list(breaks)}, scales {list(scales)}")
    if T is None or Q is None or V is None:
        arrays = traj.sample_arrays()
        T, Q, V = (arrays[i] if x is None else x for i, x in enumerate((T, Q, V)))
    src = np.asarray(breaks, float)
    dst = np.concatenate([[0.0], np.cumsum(np.diff(src) * ks)])  # segment starts on the new clock
    rate = traj.rate
    end = float(dst[-1]) if len(T) else 0.0
    n = int(math.floor(end * rate + 1e-9)) + 1
    t_new = np.arange(n) / rate
    if end - t_new[-1] > 1e-6:
        t_new = np.append(t_new, end)
    # (np.minimum(np.maximum(..)) is np.clip for these bounds, without clip's ~10 us of wrappers)
    seg = np.minimum(np.maximum(np.searchsorted(dst, t_new, side="right") - 1, 0), len(ks) - 1)
    t_src = np.minimum(src[seg] + (t_new - dst[seg]) / ks[seg], T[-1])
    kk = ks[seg][:, None]
    i = np.minimum(np.maximum(np.searchsorted(T, t_src, side="right") - 1, 0), max(len(T) - 2, 0))
    if len(T) < 2:
        Qn, Vn = np.repeat(Q[:1], len(t_new), axis=0), np.zeros((len(t_new), Q.shape[1]))
    else:
        h = (T[i + 1] - T[i])[:, None]
        u = (t_src[:, None] - T[i][:, None]) / h
        u2, u3 = u * u, u * u * u
        q0, q1, v0, v1 = Q[i], Q[i + 1], V[i], V[i + 1]
        Qn = (2 * u3 - 3 * u2 + 1) * q0 + (u3 - 2 * u2 + u) * h * v0 + (-2 * u3 + 3 * u2) * q1 + (u3 - u2) * h * v1
        dq = ((6 * u2 - 6 * u) * q0 + (3 * u2 - 4 * u + 1) * h * v0 + (-6 * u2 + 6 * u) * q1 + (3 * u2 - 2 * u) * h * v1) / h
        Vn = dq / kk
        # Minimum-jerk moves are monotone between samples: clamping to the neighbouring
        # samples removes the Hermite overshoot, so positions never leave the samples'
        # range (and hence the limits the compiler checked them against).
        Qn = np.minimum(np.maximum(Qn, np.minimum(q0, q1)), np.maximum(q0, q1))
        # a hold stays exactly a hold (no interpolation noise where nothing moves)
        still = (np.abs(v0) < 1e-12) & (np.abs(v1) < 1e-12) & (np.abs(q1 - q0) < 1e-12)
        Qn = np.where(still, q0, Qn)
        Vn = np.where(still, 0.0, Vn)
        Vn[0] = V[0] / ks[0]
        Qn[-1], Vn[-1] = Q[-1], V[-1] / ks[-1]

    warp = _time_warp(src.tolist(), dst.tolist(), ks.tolist())
    kfs = [Keyframe(warp(kf.time), kf.positions, kf.symbols) for kf in traj.keyframes]
    # the samples as the arrays (made lists when first read: trajectory._Samples)
    return Trajectory(traj.robot, traj.gesture, list(traj.joints), t_new, Qn, Vn, kfs,
                      list(traj.diagnostics), dict(traj.fidelity), rate)
