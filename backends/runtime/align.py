"""Alignment of a compiled gesture to spoken words: strokes on word onsets.

A gesture has a preparation (from its start pose to the stroke), its stroke (the key pose
that carries the concept: the key pose of greatest extent, see
:func:`laban.backends.runtime.timing.stroke_pose`) and a retraction (back to rest). The
aligner stretches or compresses each part on its own, so the stroke arrives on the
trigger word's onset, the preparation fills the time before it and the retraction the
rest of the utterance. A ``beat`` gesture's strokes (its key poses between the first
preparation pose and the final one) fall on stressed words instead.

Each part's time scale stays within ``[k_min, max_stretch]``: ``k_min`` is the fastest
the robot can play that part (peak velocity and acceleration against the limits,
exactly as :func:`~laban.backends.runtime.timing.min_scale`), ``max_stretch`` a bound
against motion so slow it stops reading as a gesture. A preparation that one scale
cannot make short enough is compressed move by move (each move between its key poses
down to its own fastest, the slowest ones first at their bound); when even that is too
slow, the speech waits for the shortfall (RUN-N003) rather than the stroke landing late; a bound that clips a part is said (RUN-N005; RUN-N007 when the retraction
ends well after the speech).

The stroke's new time is put on the trajectory's sample grid, so the sampled trajectory
really is at the key pose at the word's onset (not just between two samples).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

from laban.lang.errors import Diagnostic, Severity

from .timing import ACCELERATION_MARGIN, VELOCITY_MARGIN, WordMark, utterance_end, warp_trajectory

__all__ = ["Alignment", "align", "segment_min_scale", "beat_strokes", "stroke_arrival", "DEFAULT_MAX_STRETCH"]

MIN_SCALE = 0.05  # a hold (no velocity, so no bound from the limits) is compressed at most to 5 %
DEFAULT_MAX_STRETCH = 3.0  # a preparation or retraction slower than 3x its written timing stops reading as a gesture


@dataclass(frozen=True)
class Alignment:
    """Where the gesture goes on the performance clock [s] (0 = ``play`` starts).

    ``breaks``: source times [s] in the compiled trajectory where the parts meet (start,
    each anchored stroke, end); ``scales``: each part's time scale; ``anchors``: (key
    frame index, word index) per anchored stroke; ``stroke_times``: the anchored strokes'
    times on the performance clock; ``words_at``: the anchored words' onsets there."""

    speech_start: float
    motion_start: float
    breaks: tuple[float, ...]
    scales: tuple[float, ...]
    anchors: tuple[tuple[int, int], ...]
    stroke_times: tuple[float, ...]
    words_at: tuple[float, ...]
    diagnostics: list[Diagnostic] = field(default_factory=list)

    @property
    def duration(self) -> float:
        return sum((b - a) * k for a, b, k in zip(self.breaks, self.breaks[1:], self.scales))

    def warp(self, traj: Any, **samples: Any) -> Any:
        return warp_trajectory(traj, self.breaks, self.scales, **samples)


def _diag(code: str, sev: Severity, msg: str, hint: str | None = None) -> Diagnostic:
    return Diagnostic(code, sev, msg, None, hint)


def segment_min_scale(T: Any, V: Any, a: float, b: float, vmax: Any, amax: Any) -> tuple[float, int | None]:
    """The fastest time scale for the samples of ``[a, b]`` [s] (peak velocity over
    ``VELOCITY_MARGIN`` of the limit, sqrt of peak acceleration over the acceleration
    limit) and the joint index that sets it."""
    import numpy as np

    lo = int(np.searchsorted(T, a - 1e-9, side="left"))
    hi = int(np.searchsorted(T, b + 1e-9, side="right"))
    lo, hi = max(lo - 1, 0), min(hi + 1, len(T))  # the samples around the ends belong to the moves too
    if hi - lo < 1:
        return 0.0, None
    Vs = np.abs(V[lo:hi])
    kv = Vs.max(axis=0) / (vmax * VELOCITY_MARGIN)
    if hi - lo > 2:
        A = np.abs(np.diff(V[lo:hi], axis=0) / np.diff(T[lo:hi])[:, None])
        ka = np.sqrt(A.max(axis=0) / (amax * ACCELERATION_MARGIN))
    else:
        ka = np.zeros_like(kv)
    k = np.maximum(kv, ka)
    j = int(np.argmax(k))
    return float(k[j]), j


def beat_strokes(keyframes: Sequence[Any], stroke_index: int, *, moved: float = 0.01) -> list[int]:
    """Key frame indices of a beat gesture's strokes: the poses after the first one
    reached (its preparation) and before the last (its retraction) that move some joint
    more than ``moved`` [rad] from the pose before (a pose the robot holds is no stroke:
    Pepper cannot show a forearm ``place middle``); the pose of greatest extent when
    none does."""
    inner = [i for i in range(2, len(keyframes) - 1)
             if max((abs(a - b) for a, b in zip(keyframes[i].positions, keyframes[i - 1].positions)), default=0.0) > moved]
    return inner or [stroke_index]


def _fill(lows: Sequence[float], durs: Sequence[float], total: float) -> list[float]:
    """Scales ``max(lows[i], c)`` of parts lasting ``durs[i]`` that add up to ``total``
    [s] (``total`` at least the fastest sum): the slowest moves keep their bound, the
    others are compressed alike (bisection on ``c``)."""
    lo, hi = 0.0, max(max(lows), total / max(sum(durs), 1e-12)) + 1.0
    for _ in range(60):
        c = 0.5 * (lo + hi)
        if sum(max(k, c) * d for k, d in zip(lows, durs)) < total:
            lo = c
        else:
            hi = c
    ks = [max(k, hi) for k in lows]
    err = total - sum(k * d for k, d in zip(ks, durs))  # exact total: the last part absorbs the rounding
    ks[-1] += err / durs[-1]
    return ks


def _on_grid(x: float, rate: float, up: bool) -> float:
    f = x * rate
    return (math.ceil(f - 1e-9) if up else math.floor(f + 1e-9)) / rate


def align(cg: Any, marks: Sequence[WordMark], targets: Sequence[int], stroke_kfs: Sequence[int], *,
          vmax: Any, amax: Any, joints: Sequence[str], max_stretch: float = DEFAULT_MAX_STRETCH,
          stressed: Sequence[bool] | None = None, wpm: float = 150.0) -> Alignment:
    """Align the compiled gesture ``cg`` (a :class:`~laban.backends.runtime.edge.CompiledGesture`)
    to ``marks`` (word onsets [s] on the speech clock).

    ``stroke_kfs``: key frame indices of the strokes, in order; ``targets``: candidate word
    indices for them (the trigger word for a single stroke; the stressed words for a
    beat). The first stroke goes on ``targets[0]``; each later one on the first later
    candidate it can reach within its part's bounds (strokes left over are not anchored)."""
    traj = cg.trajectory
    T, V, rate = cg.T, cg.V, traj.rate
    D = traj.duration
    diags: list[Diagnostic] = []
    kfs = traj.keyframes
    s1 = kfs[stroke_kfs[0]].time
    o1 = marks[targets[0]].start
    # -- the preparation -------------------------------------------------------------------
    speech_start = motion_start = 0.0
    if s1 <= 1e-9:
        prep = 0.0
        motion_start = o1
        breaks, scales = [0.0, s1], [1.0]
    else:
        k_lo = max(segment_min_scale(T, V, 0.0, s1, vmax, amax)[0], MIN_SCALE)
        lo, hi = k_lo * s1, max_stretch * s1
        if o1 > hi:  # stretched to the bound; the robot waits at its start pose, then moves
            prep = hi
            motion_start = o1 - hi
            diags.append(_diag("RUN-N005", Severity.NOTE,
                               f"preparation stretched at most {max_stretch:g}x ({hi:.2f} s): the motion starts "
                               f"{motion_start:.2f} s into the speech"))
            breaks, scales = [0.0, s1], [prep / s1]
        elif o1 >= lo:  # the whole preparation scaled alike: it keeps its rhythm
            prep = _on_grid(o1, rate, up=False)
            if prep < lo - 1e-9:
                prep = _on_grid(o1, rate, up=True)
                speech_start = prep - o1
            else:
                motion_start = o1 - prep
            breaks, scales = [0.0, s1], [prep / s1]
        else:  # faster than one scale allows: each move of the preparation as fast as it can go
            cuts = sorted({0.0, s1} | {k.time for k in kfs[:stroke_kfs[0]] if 0.0 < k.time < s1})
            lows = [(max(k, MIN_SCALE), j) for k, j in (segment_min_scale(T, V, x, y, vmax, amax)
                                                         for x, y in zip(cuts, cuts[1:]))]
            durs = [y - x for x, y in zip(cuts, cuts[1:])]
            fastest = sum(k * d for (k, _), d in zip(lows, durs))
            prep = _on_grid(max(o1, fastest), rate, up=o1 < fastest)
            if prep < fastest - 1e-9:
                prep = _on_grid(fastest, rate, up=True)
            ks = _fill([k for k, _ in lows], durs, prep)
            if prep > o1 + 1e-9:  # the robot cannot get there in time: the speech waits for the shortfall
                speech_start = prep - o1
            if speech_start > 1.0 / rate:
                j = max(range(len(lows)), key=lambda i: lows[i][0] * durs[i])
                why = f" ({joints[lows[j][1]]})" if lows[j][1] is not None else ""
                diags.append(_diag("RUN-N003", Severity.NOTE,
                                   f"speech starts {speech_start:.2f} s after the motion so the stroke lands on "
                                   f"{marks[targets[0]].word!r}: the preparation takes {fastest:.2f} s at the "
                                   f"fastest{why}, the word comes at {o1:.2f} s"))
            if speech_start == 0.0:
                motion_start = o1 - prep
            breaks, scales = cuts, ks
    anchors = [(stroke_kfs[0], targets[0])]
    new_t = motion_start + prep  # performance clock of the last anchored stroke
    strokes, words_at = [new_t], [speech_start + o1]
    # -- later strokes (beats) ----------------------------------------------------------------
    cand = list(targets[1:])
    for kf in stroke_kfs[1:]:
        a, b = breaks[-1], kfs[kf].time
        if b <= a + 1e-9:
            continue
        k_lo_i = max(segment_min_scale(T, V, a, b, vmax, amax)[0], MIN_SCALE)
        while cand:
            w = cand.pop(0)
            at = speech_start + marks[w].start
            gap = _on_grid(at - new_t, rate, up=False) if at > new_t else 0.0
            if gap >= k_lo_i * (b - a) - 1e-9 and gap <= max_stretch * (b - a) + 1e-9 and gap > 0:
                breaks.append(b)
                scales.append(gap / (b - a))
                anchors.append((kf, w))
                new_t += gap
                strokes.append(new_t)
                words_at.append(at)
                break
        else:
            break
    # -- the retraction -----------------------------------------------------------------------
    a = breaks[-1]
    if D - a > 1e-9:
        R = D - a
        k_lo_r, j_r = segment_min_scale(T, V, a, D, vmax, amax)
        k_lo_r = max(k_lo_r, MIN_SCALE)
        want = (speech_start + utterance_end(marks, wpm) - new_t) / R
        k = min(max(want, k_lo_r), max_stretch)
        if want > max_stretch + 1e-9:
            diags.append(_diag("RUN-N005", Severity.NOTE,
                               f"retraction stretched at most {max_stretch:g}x ({k * R:.2f} s): the robot is at rest "
                               f"{(want - k) * R:.2f} s before the speech ends"))
        elif want < k_lo_r - 1e-9 and (k_lo_r - want) * R > 0.5:
            why = f" ({joints[j_r]})" if j_r is not None else ""
            diags.append(_diag("RUN-N007", Severity.NOTE,
                               f"the retraction takes {k_lo_r * R:.2f} s at the fastest{why}: the motion ends "
                               f"{(k_lo_r - max(want, 0)) * R:.2f} s after the speech"))
        breaks.append(D)
        scales.append(max(k, 1e-3))
    return Alignment(speech_start, motion_start, tuple(breaks), tuple(scales), tuple(anchors), tuple(strokes),
                     tuple(words_at), diags)


def stroke_arrival(traj: Any, kf_index: int, *, tol: float = 3e-5) -> float:
    """When the sampled trajectory ``traj`` reaches key frame ``kf_index``'s pose [s],
    read from the samples, not from the key frame's time: the first sample after the
    previous key pose at which every joint that moves into this pose is within ``tol``
    [rad] of it (the whole pose when none moves)."""
    import numpy as np

    kfs = traj.keyframes
    q = np.asarray(kfs[kf_index].positions, float)
    prev = np.asarray(kfs[kf_index - 1].positions, float) if kf_index > 0 else np.asarray(traj.positions[0], float)
    moving = np.abs(q - prev) > 1e-3
    if not moving.any():
        moving[:] = True
    T = np.asarray(traj.times, float)
    Q = np.asarray(traj.positions, float)[:, moving]
    t_prev = kfs[kf_index - 1].time if kf_index > 0 else 0.0
    d = np.abs(Q - q[moving]).max(axis=1)
    ok = np.nonzero((d <= tol) & (T >= t_prev - 1e-9))[0]
    if len(ok):
        return float(T[ok[0]])
    win = T >= t_prev - 1e-9
    return float(T[win][np.argmin(d[win])])
