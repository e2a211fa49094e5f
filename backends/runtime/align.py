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
from typing import Any, Callable, Sequence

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


@dataclass
class _Parts:
    """The alignment as :func:`align` builds it, part by part (``last``: the performance
    clock [s] of the last anchored stroke)."""

    speech_start: float = 0.0
    motion_start: float = 0.0
    breaks: list[float] = field(default_factory=list)
    scales: list[float] = field(default_factory=list)
    anchors: list[tuple[int, int]] = field(default_factory=list)
    strokes: list[float] = field(default_factory=list)
    words_at: list[float] = field(default_factory=list)
    diags: list[Diagnostic] = field(default_factory=list)
    last: float = 0.0


Fastest = Callable[[float, float], "tuple[float, int | None]"]  # segment_min_scale on one trajectory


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
    kfs = traj.keyframes

    def fastest(a: float, b: float) -> tuple[float, int | None]:
        return segment_min_scale(T, V, a, b, vmax, amax)

    p = _Parts()
    prep = _preparation(p, fastest, kfs, stroke_kfs[0], marks, targets[0], rate, joints, max_stretch)
    p.anchors.append((stroke_kfs[0], targets[0]))
    p.last = p.motion_start + prep
    p.strokes.append(p.last)
    p.words_at.append(p.speech_start + marks[targets[0]].start)
    _later_strokes(p, fastest, kfs, stroke_kfs[1:], list(targets[1:]), marks, rate, max_stretch)
    _retraction(p, fastest, traj.duration, marks, wpm, joints, max_stretch)
    return Alignment(p.speech_start, p.motion_start, tuple(p.breaks), tuple(p.scales), tuple(p.anchors),
                     tuple(p.strokes), tuple(p.words_at), p.diags)


def _preparation(p: _Parts, fastest: Fastest, kfs: Sequence[Any], kf: int, marks: Sequence[WordMark], w: int,
                 rate: float, joints: Sequence[str], max_stretch: float) -> float:
    """The preparation's part (start pose -> first stroke ``kf`` on word ``w``); returns
    its duration [s] on the performance clock."""
    s1, o1 = kfs[kf].time, marks[w].start
    if s1 <= 1e-9:
        p.motion_start = o1
        p.breaks, p.scales = [0.0, s1], [1.0]
        return 0.0
    k_lo = max(fastest(0.0, s1)[0], MIN_SCALE)
    lo, hi = k_lo * s1, max_stretch * s1
    if o1 > hi:  # stretched to the bound; the robot waits at its start pose, then moves
        prep = hi
        p.motion_start = o1 - hi
        p.diags.append(_diag("RUN-N005", Severity.NOTE,
                             f"preparation stretched at most {max_stretch:g}x ({hi:.2f} s): the motion starts "
                             f"{p.motion_start:.2f} s into the speech"))
    elif o1 >= lo:  # the whole preparation scaled alike: it keeps its rhythm
        prep = _on_grid(o1, rate, up=False)
        if prep < lo - 1e-9:
            prep = _on_grid(o1, rate, up=True)
            p.speech_start = prep - o1
        else:
            p.motion_start = o1 - prep
    else:  # faster than one scale allows: each move of the preparation as fast as it can go
        return _compressed_preparation(p, fastest, kfs, kf, marks, w, rate, joints)
    p.breaks, p.scales = [0.0, s1], [prep / s1]
    return prep


def _compressed_preparation(p: _Parts, fastest: Fastest, kfs: Sequence[Any], kf: int, marks: Sequence[WordMark],
                            w: int, rate: float, joints: Sequence[str]) -> float:
    """A preparation too short for one scale: each of its moves at its own bound (the
    slowest at theirs, see :func:`_fill`); the speech waits for what is still missing."""
    s1, o1 = kfs[kf].time, marks[w].start
    cuts = sorted({0.0, s1} | {k.time for k in kfs[:kf] if 0.0 < k.time < s1})
    lows = [(max(k, MIN_SCALE), j) for k, j in (fastest(x, y) for x, y in zip(cuts, cuts[1:]))]
    durs = [y - x for x, y in zip(cuts, cuts[1:])]
    quickest = sum(k * d for (k, _), d in zip(lows, durs))
    prep = _on_grid(max(o1, quickest), rate, up=o1 < quickest)
    if prep < quickest - 1e-9:
        prep = _on_grid(quickest, rate, up=True)
    ks = _fill([k for k, _ in lows], durs, prep)
    if prep > o1 + 1e-9:  # the robot cannot get there in time: the speech waits for the shortfall
        p.speech_start = prep - o1
    if p.speech_start > 1.0 / rate:
        j = max(range(len(lows)), key=lambda i: lows[i][0] * durs[i])
        why = f" ({joints[lows[j][1]]})" if lows[j][1] is not None else ""
        p.diags.append(_diag("RUN-N003", Severity.NOTE,
                             f"speech starts {p.speech_start:.2f} s after the motion so the stroke lands on "
                             f"{marks[w].word!r}: the preparation takes {quickest:.2f} s at the "
                             f"fastest{why}, the word comes at {o1:.2f} s"))
    if p.speech_start == 0.0:
        p.motion_start = o1 - prep
    p.breaks, p.scales = cuts, ks
    return prep


def _later_strokes(p: _Parts, fastest: Fastest, kfs: Sequence[Any], stroke_kfs: Sequence[int], cand: list[int],
                   marks: Sequence[WordMark], rate: float, max_stretch: float) -> None:
    """A beat's later strokes, each on the first candidate word of ``cand`` its part can
    reach within its bounds; the first stroke that reaches none ends the anchoring."""
    for kf in stroke_kfs:
        a, b = p.breaks[-1], kfs[kf].time
        if b <= a + 1e-9:
            continue
        k_lo_i = max(fastest(a, b)[0], MIN_SCALE)
        while cand:
            w = cand.pop(0)
            at = p.speech_start + marks[w].start
            gap = _on_grid(at - p.last, rate, up=False) if at > p.last else 0.0
            if gap >= k_lo_i * (b - a) - 1e-9 and gap <= max_stretch * (b - a) + 1e-9 and gap > 0:
                p.breaks.append(b)
                p.scales.append(gap / (b - a))
                p.anchors.append((kf, w))
                p.last += gap
                p.strokes.append(p.last)
                p.words_at.append(at)
                break
        else:
            break


def _retraction(p: _Parts, fastest: Fastest, D: float, marks: Sequence[WordMark], wpm: float,
                joints: Sequence[str], max_stretch: float) -> None:
    """The last stroke -> the end ``D`` [s], stretched to end with the utterance within
    its bounds (RUN-N005 / RUN-N007 say when a bound decides)."""
    a = p.breaks[-1]
    if D - a <= 1e-9:
        return
    R = D - a
    k_lo_r, j_r = fastest(a, D)
    k_lo_r = max(k_lo_r, MIN_SCALE)
    want = (p.speech_start + utterance_end(marks, wpm) - p.last) / R
    k = min(max(want, k_lo_r), max_stretch)
    if want > max_stretch + 1e-9:
        p.diags.append(_diag("RUN-N005", Severity.NOTE,
                             f"retraction stretched at most {max_stretch:g}x ({k * R:.2f} s): the robot is at rest "
                             f"{(want - k) * R:.2f} s before the speech ends"))
    elif want < k_lo_r - 1e-9 and (k_lo_r - want) * R > 0.5:
        why = f" ({joints[j_r]})" if j_r is not None else ""
        p.diags.append(_diag("RUN-N007", Severity.NOTE,
                             f"the retraction takes {k_lo_r * R:.2f} s at the fastest{why}: the motion ends "
                             f"{(k_lo_r - max(want, 0)) * R:.2f} s after the speech"))
    p.breaks.append(D)
    p.scales.append(max(k, 1e-3))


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
