"""Motion capture -> Labanotation score.

One verb, :func:`notate`. ``method="total" | "parallel" | "naive"`` run the reference
tool's algorithms (:mod:`laban.lang.notation.refnotate`); ``method="stops"`` the
project's own, in this module, in five steps, each a small function:

1. ``clean``: mask untracked / NaN samples and jumps (a joint far from the running
   median of its neighbours), interpolate the gaps, resample to a uniform frame rate.
2. ``smooth``: Gaussian filter on joint positions (sigma in seconds).
3. ``body_frame``: per frame, the performer's own axes from the shoulders and spine
   (x forward, y left, z up), so the subject may stand at any angle to the camera; each
   segment (head, upper arms, forearms) becomes a unit vector in that frame.
4. ``key_frames``: local minima of the summed segment speed (brief stops) that stand
   out from the motion around them.
5. ``quantize`` each segment at each key frame to the nearest of the 26 defined
   directions and build the flat IR score: a symbol wherever a column's direction changes,
   lasting from the previous key frame to this one (it *arrives* at the key frame).

The head column is where the face points: the neck->head line tipped forward by 90
degrees, so an upright head reads ``forward middle`` and a nod ``forward low`` (a depth
camera skeleton cannot see the head turn).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from laban.compiler.ir import Meta, Score, Symbol, Timing, Turn
from laban.lang.directions import WELL_DEFINED_DIRECTIONS, Direction
from laban.lang.errors import Diagnostic, LabanError, Severity

from .capture import INFERRED, NOT_TRACKED, Capture

__all__ = ["METHODS", "SEGMENT_COLUMNS", "Notation", "notate", "quantize", "build_score", "score_name"]

METHODS: tuple[str, ...] = ("total", "parallel", "naive", "stops")
"""``total``, ``parallel``, ``naive``: the reference tool's algorithms
(:mod:`laban.lang.notation.refnotate`); ``stops``: the project's own (this module)."""

SEGMENT_COLUMNS: tuple[str, ...] = ("head", "right_arm", "right_forearm", "left_arm", "left_forearm")
"""The columns notation fills, in the order of :attr:`Notation.vectors`' second axis."""

_SEGMENTS: dict[str, tuple[str, str]] = {
    "head": ("neck", "head"),
    "right_arm": ("shoulder_right", "elbow_right"),
    "right_forearm": ("elbow_right", "wrist_right"),
    "left_arm": ("shoulder_left", "elbow_left"),
    "left_forearm": ("elbow_left", "wrist_left"),
}
# Joints a capture must provide, or one of the fallbacks (first present wins).
_FALLBACKS: dict[str, tuple[tuple[str, ...], ...]] = {
    "neck": (("neck",), ("spine_shoulder",), ("shoulder_left", "shoulder_right")),
    "spine_shoulder": (("spine_shoulder",), ("neck",), ("shoulder_left", "shoulder_right")),
    "spine_base": (("spine_base",), ("hip_left", "hip_right"), ("spine_mid",)),
    "spine_mid": (("spine_mid",), ("spine_base", "spine_shoulder"), ("spine_base", "neck"), ("hip_left", "hip_right")),
}
_REQUIRED = ("head", "shoulder_left", "shoulder_right", "elbow_left", "elbow_right", "wrist_left", "wrist_right")

_DIR_VECTORS = np.array([d.vector() for d in WELL_DEFINED_DIRECTIONS], dtype=float)  # (26, 3)


@dataclass
class Notation:
    """The result of :func:`notate`: the score plus what it was made from (for
    comparison, plotting and tests). Times in seconds from the first frame."""

    score: Score
    times: np.ndarray  # (T,) uniform frame times
    vectors: np.ndarray  # (T, 5, 3) unit segment vectors in the body frame
    speed: np.ndarray  # (T, 5) angular speed per segment [rad/s]
    key_frames: list[int]  # frame indices, first = the start pose
    key_poses: list[dict[str, Direction]]
    turns: list[float]  # torso turn at each key frame [deg, + = left], quantized
    diagnostics: list[Diagnostic] = field(default_factory=list)
    frame_poses: list[dict[str, Direction]] | None = None
    """The directions each frame would be written with, when the method's quantization
    is not :func:`quantize` of :attr:`vectors` (the reference methods)."""

    @property
    def key_times(self) -> list[float]:
        return [float(self.times[i]) for i in self.key_frames]


def quantize(vectors: np.ndarray) -> list[Direction]:
    """Nearest of the 26 defined directions for each row of (N, 3) unit vectors; the same
    as :func:`~laban.lang.directions.nearest_direction`, vectorized (largest dot product =
    smallest geodesic angle)."""
    idx = np.argmax(np.asarray(vectors, dtype=float).reshape(-1, 3) @ _DIR_VECTORS.T, axis=1)
    return [WELL_DEFINED_DIRECTIONS[i] for i in idx]


# ---------------------------------------------------------------------------- clean


def _joint_series(cap: Capture, name: str, diags: list[Diagnostic],
                  keep_inferred: bool = False) -> tuple[np.ndarray, np.ndarray] | None:
    """(T, 3) positions and a (T,) validity mask for one joint, with tracking states
    applied (``keep_inferred``: the sensor's inferred samples count as valid, as the
    reference tool takes them); None when the capture lacks the joint."""
    p = cap.joint(name)
    if p is None:
        return None
    p = p.astype(float, copy=True)
    valid = np.isfinite(p).all(axis=1)
    if cap.state is not None:
        st = cap.state[:, cap.joints.index(name)]
        tracked = valid & (st > INFERRED)
        # Inferred samples are the sensor's guess: use them only when the joint is
        # (almost) never tracked, rather than losing the joint.
        if tracked.sum() >= max(2, 0.2 * len(p)) and not keep_inferred:
            valid = tracked
        else:
            valid = valid & (st > NOT_TRACKED)
    return p, valid


def _resolve(cap: Capture, diags: list[Diagnostic],
             keep_inferred: bool = False) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    missing = []
    for name in _REQUIRED:
        s = _joint_series(cap, name, diags, keep_inferred)
        if s is None or not s[1].any():
            missing.append(name)
        else:
            out[name] = s
    for name, options in _FALLBACKS.items():
        for opt in options:
            series = [_joint_series(cap, j, diags, keep_inferred) for j in opt]
            if all(s is not None and s[1].any() for s in series):
                if len(opt) == 1:
                    out[name] = series[0]  # type: ignore[assignment]
                else:
                    p = np.mean([s[0] for s in series], axis=0)  # type: ignore[index]
                    v = np.logical_and.reduce([s[1] for s in series])  # type: ignore[index]
                    out[name] = (p, v)
                break
        else:
            missing.append(name)
    if missing:
        raise LabanError(Diagnostic(
            "LAB-I210", Severity.ERROR,
            f"{cap.source}: capture has no usable samples of joint(s) {', '.join(missing)}",
            hint="a mapping file must map at least: " + ", ".join(_REQUIRED) + ", spine_base (or hips), neck",
        ))
    return out


def _running_median(p: np.ndarray, valid: np.ndarray, width: int = 7) -> np.ndarray:
    """(T, C) medians for (T, C) samples ``p`` and a (T,) or (T, C) validity mask: the median of the valid samples in a window of ``width`` frames around each frame
    (edges repeat the first / last sample); NaN where a window has none. Sorting puts
    the NaNs last, so the median is taken among the first k of each window (much
    faster than ``np.nanmedian`` on small windows)."""
    q = np.where(valid if valid.ndim == 2 else valid[:, None], p, np.nan)
    h = width // 2
    padded = np.concatenate([np.repeat(q[:1], h, 0), q, np.repeat(q[-1:], h, 0)])
    win = np.sort(np.lib.stride_tricks.sliding_window_view(padded, width, axis=0), axis=2)  # (T, C, width)
    k = np.isfinite(win).sum(axis=2, keepdims=True)
    lo = np.take_along_axis(win, np.maximum(k - 1, 0) // 2, axis=2)
    hi = np.take_along_axis(win, np.minimum(k // 2, width - 1), axis=2)
    med = 0.5 * (lo + hi)[..., 0]
    return np.where(k[..., 0] > 0, med, np.nan)


def clean(cap: Capture, *, jump: float = 0.25, keep_inferred: bool = False,
          resample: bool = True) -> tuple[np.ndarray, dict[str, np.ndarray], list[Diagnostic]]:
    """Uniform frame times and (T, 3) positions per joint with gaps filled.

    ``jump`` [capture units, m]: a sample farther than this from the running median of
    its neighbours is a tracking glitch and is dropped. ``keep_inferred``: see
    :func:`_joint_series`. ``resample=False`` keeps the capture's own frame times (the
    reference methods fill dropped frames themselves)."""
    diags: list[Diagnostic] = []
    if cap.n_frames < 3:
        raise LabanError(Diagnostic("LAB-I211", Severity.ERROR,
                                    f"{cap.source}: only {cap.n_frames} usable frame(s); need at least 3"))
    series = _resolve(cap, diags, keep_inferred)
    t = np.asarray(cap.times, dtype=float)
    n_untracked = 0
    n_nan = 0
    n_jump = 0
    filled: dict[str, np.ndarray] = {}
    # The running medians of all joints in one vectorized pass (columns 3j..3j+2).
    names = list(series)
    all_p = np.concatenate([series[n][0] for n in names], axis=1)
    all_v = np.repeat(np.stack([series[n][1] for n in names], axis=1), 3, axis=1)
    medians = _running_median(all_p, all_v)
    for j, (name, (p, valid)) in enumerate(series.items()):
        n_nan += int((~np.isfinite(p).all(axis=1)).sum())
        n_untracked += int((~valid).sum())
        if valid.sum() >= 5:
            med = medians[:, 3 * j:3 * j + 3]
            dev = np.linalg.norm(np.nan_to_num(p - med, nan=0.0), axis=1)
            bad = valid & (dev > jump)
            if bad.any():
                n_jump += int(bad.sum())
                valid = valid & ~bad
        idx = np.flatnonzero(valid)
        if idx.size == 0:
            raise LabanError(Diagnostic("LAB-I210", Severity.ERROR, f"{cap.source}: joint {name} is never tracked"))
        q = np.empty_like(p)
        for k in range(3):
            q[:, k] = np.interp(t, t[idx], p[idx, k])
        filled[name] = q
    n_untracked -= n_nan
    if n_nan:
        diags.append(Diagnostic("LAB-I203", Severity.WARNING,
                                f"{cap.source}: {n_nan} joint sample(s) with NaN/empty coordinates interpolated"))
    if n_untracked:
        diags.append(Diagnostic("LAB-I204", Severity.WARNING,
                                f"{cap.source}: {n_untracked} joint sample(s) not tracked by the sensor interpolated"))
    if n_jump:
        diags.append(Diagnostic("LAB-I208", Severity.WARNING,
                                f"{cap.source}: {n_jump} joint sample(s) jumping more than {jump:g} m dropped and interpolated"))
    # Resample to a uniform grid at the median frame spacing (Kinect drops frames).
    dt = float(np.median(np.diff(t)))
    if not dt > 0:
        raise LabanError(Diagnostic("LAB-I211", Severity.ERROR, f"{cap.source}: frame times do not advance"))
    if not resample:
        return t, filled, diags
    grid = np.arange(0.0, t[-1] + dt * 0.5, dt)
    if grid.size != t.size or not np.allclose(grid, t, atol=dt * 0.05):
        for name, q in filled.items():
            filled[name] = np.stack([np.interp(grid, t, q[:, k]) for k in range(3)], axis=1)
    return grid, filled, diags


# --------------------------------------------------------------------------- smooth


def smooth(x: np.ndarray, sigma_frames: float) -> np.ndarray:
    """Gaussian filter along axis 0 (edges repeat the first/last sample)."""
    if sigma_frames <= 0:
        return x
    r = max(1, int(math.ceil(3 * sigma_frames)))
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma_frames) ** 2)
    k /= k.sum()
    flat = x.reshape(x.shape[0], -1)
    padded = np.concatenate([np.repeat(flat[:1], r, 0), flat, np.repeat(flat[-1:], r, 0)])
    win = np.lib.stride_tricks.sliding_window_view(padded, 2 * r + 1, axis=0)  # (T, C, K)
    return (win @ k).reshape(x.shape)


# ----------------------------------------------------------------------- body frame


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 1e-12, n, 1.0)


def body_frame(j: dict[str, np.ndarray], left_handed: bool = False, lean: float = 5.0) -> np.ndarray:
    """(T, 3, 3) rows = forward, left, up axes of the torso in capture coordinates.

    Left is the shoulder line itself (right -> left shoulder) and up the spine
    (spine_mid -> neck) made perpendicular to it, so the frame rolls with the shoulders,
    as the reference tool's does. ``lean`` [deg] tips up forward about the left axis:
    a depth camera's spine joints lie along the back, whose line leans back from the
    torso's axis; 5 degrees matched the reference output best on the shared captures
    (docs/notation.md has the figures)."""
    left = _unit(j["shoulder_left"] - j["shoulder_right"])
    up = j["neck"] - j["spine_mid"]
    up = _unit(up - (up * left).sum(-1, keepdims=True) * left)
    fwd = np.cross(left, up)
    if left_handed:
        fwd = -fwd
    if lean:
        c, s = math.cos(math.radians(lean)), math.sin(math.radians(lean))
        fwd, up = c * fwd - s * up, s * fwd + c * up
    return np.stack([fwd, left, up], axis=1)


def _spine_frame(j: dict[str, np.ndarray], axes: np.ndarray) -> np.ndarray:
    up = _unit(j["neck"] - j["spine_mid"])
    left = axes[:, 1]
    left = _unit(left - (left * up).sum(-1, keepdims=True) * up)
    fwd = np.cross(left, up)
    fwd *= np.where((fwd * axes[:, 0]).sum(-1, keepdims=True) < 0, -1.0, 1.0)  # left-handed captures
    return np.stack([fwd, left, up], axis=1)


def segment_vectors(j: dict[str, np.ndarray], axes: np.ndarray) -> np.ndarray:
    """(T, 5, 3) unit vectors of :data:`SEGMENT_COLUMNS` in the body frame."""
    out = np.empty((axes.shape[0], len(SEGMENT_COLUMNS), 3))
    for c, col in enumerate(SEGMENT_COLUMNS):
        a, b = _SEGMENTS[col]
        v = np.einsum("tij,tj->ti", axes, j[b] - j[a])
        if col == "head":
            # Face direction: the neck->head line tipped forward 90 deg. Measured against
            # the spine, not the shoulder line, so a raised shoulder does not tilt the head.
            v = np.einsum("tij,tj->ti", _spine_frame(j, axes), j[b] - j[a])
            v = np.stack([v[:, 2], v[:, 1], -v[:, 0]], axis=1)
        out[:, c, :] = _unit(v)
    return out


def _hips(cap: Capture, times: np.ndarray, sigma_frames: float, diags: list[Diagnostic]):
    """Smoothed (hip_left, hip_right) on the frame times, or None when the capture
    has no usable hips (then no torso turn is notated)."""
    if cap.joint("hip_left") is None or cap.joint("hip_right") is None:
        return None
    hl, hr = _joint_series(cap, "hip_left", diags), _joint_series(cap, "hip_right", diags)
    if hl is None or hr is None or hl[1].sum() < 2 or hr[1].sum() < 2:
        return None

    def fill(s):
        idx = np.flatnonzero(s[1])
        return np.stack([np.interp(times, cap.times[idx], s[0][idx, k]) for k in range(3)], axis=1)

    return smooth(fill(hl), sigma_frames), smooth(fill(hr), sigma_frames)


def torso_turn(j: dict[str, np.ndarray], axes: np.ndarray, hips: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
    """Shoulders' rotation about the spine relative to the hips [deg, + = left]."""
    if hips is None:
        return np.zeros(axes.shape[0])
    h = np.einsum("tij,tj->ti", axes, hips[0] - hips[1])  # hip_left - hip_right in body frame
    # In the body frame the shoulder line is +y; the hip line's heading tells the twist.
    return -np.degrees(np.arctan2(-h[:, 0], h[:, 1]))


# ----------------------------------------------------------------------- key frames


def _local_minima(s: np.ndarray) -> list[int]:
    n = len(s)
    out = []
    i = 1
    while i < n - 1:
        if s[i] < s[i - 1]:
            j = i
            while j + 1 < n and s[j + 1] == s[i]:
                j += 1  # a plateau: its middle
            if j + 1 < n and s[j + 1] > s[i]:
                out.append((i + j) // 2)
            i = j + 1
        else:
            i += 1
    return out


def _prune(s: np.ndarray, mins: list[int], min_gap: int, prominence: float, min_speed: float) -> list[int]:
    """Keep the minima that are real stops: two neighbouring minima must be ``min_gap``
    frames apart and separated by motion, a peak that rises above the higher of the two
    by at least ``prominence`` times the peak and ``min_speed`` [rad/s]; otherwise the
    higher minimum goes. Relative to the local peak, so a small movement of one
    segment between two stops counts as much as a big one of both arms; the absolute
    floor keeps sensor jitter out."""
    mins = sorted(set(mins))
    changed = True
    while changed and len(mins) > 1:
        changed = False
        for k in range(len(mins) - 1):
            a, b = mins[k], mins[k + 1]
            peak = float(s[a:b + 1].max())
            rise = peak - max(s[a], s[b])
            if b - a < min_gap or rise < max(min_speed, prominence * peak):
                mins.pop(k + 1 if s[b] >= s[a] else k)
                changed = True
                break
    return mins


def key_frames(times: np.ndarray, speed: np.ndarray, *, min_gap: float = 0.2, prominence: float = 0.4,
               min_speed: float = 0.3) -> list[int]:
    """Key frame indices of the ``stops`` method (frame 0, the start pose, first; the
    last frame last): the minima of the summed speed of the segments that stand out.

    ``speed`` (T, S) [rad/s] per segment; ``min_gap`` [s] between key frames; a stop
    counts when the motion on both sides of it rises above it by ``prominence`` of that
    motion's peak and by ``min_speed`` [rad/s] (see :func:`_prune`)."""
    n = len(times)
    dt = float(times[1] - times[0]) if n > 1 else 1.0
    gap = max(1, int(round(min_gap / dt)))
    total = speed.sum(axis=1)
    mins = _prune(total, _local_minima(total), gap, prominence, min_speed)
    return [0] + [m for m in mins if gap <= m <= n - 1 - gap] + [n - 1]


# ----------------------------------------------------------------------------- score


def _motion_span(s: np.ndarray, a: int, b: int, rest: float = 0.2) -> tuple[int, int]:
    """Frames [start, end] of the movement between two key frames a < b: where the speed
    ``s`` rises above, and falls back under, ``rest`` of its rise toward the peak between
    them. Before and after lie holds. 0.2 undoes the spread of the smoothing: on random
    synthetic scores the notated durations are then off by -6 ms on average (40 ms
    mean absolute error; 0.1 gives +89 ms, 0.3 gives -72 ms)."""
    if b - a < 2:
        return a, b
    p = a + int(np.argmax(s[a:b + 1]))
    thr_a = s[a] + rest * (s[p] - s[a])
    thr_b = s[b] + rest * (s[p] - s[b])
    i = p
    while i > a and s[i - 1] > thr_a:
        i -= 1
    j = p
    while j < b and s[j + 1] > thr_b:
        j += 1
    return max(a, i - 1), min(b, j + 1)


def build_score(name: str, times: np.ndarray, frames: list[int], poses: list[dict[str, Direction]],
                turns: list[float], meta: Meta, grid_ms: int, speed: np.ndarray | None = None) -> Score:
    """Symbols where a column's direction changes. With ``speed`` (T, 6: the five
    segments then the torso turn) a symbol lasts while the columns that change move
    (the rest of the interval is a hold); without, from key frame to key frame."""
    def ms(i: int) -> int:
        return int(round(float(times[i]) * 1000.0 / grid_ms)) * grid_ms

    initial: dict = dict(poses[0])
    cols: dict[str, list[Symbol]] = {c: [] for c in SEGMENT_COLUMNS}
    prev = dict(poses[0])
    prev_turn = turns[0] if turns else 0.0
    has_turn = any(t != 0 for t in turns)
    if has_turn:
        initial["torso"] = Turn(prev_turn)
        cols["torso"] = []
    last_ms = ms(frames[0])
    for k in range(1, len(frames)):
        t = ms(frames[k])
        if t <= last_ms:
            continue
        changed = [c for c in SEGMENT_COLUMNS if poses[k][c] != prev[c]]
        turned = has_turn and turns[k] != prev_turn
        a_ms, b_ms = last_ms, t
        if speed is not None and (changed or turned):
            idx = [SEGMENT_COLUMNS.index(c) for c in changed] + ([speed.shape[1] - 1] if turned else [])
            i, j = _motion_span(speed[:, idx].sum(axis=1), frames[k - 1], frames[k])
            a_ms, b_ms = max(last_ms, ms(i)), min(t, ms(j))
            if b_ms <= a_ms:
                a_ms, b_ms = last_ms, t
        for c in changed:
            cols[c].append(Symbol(a_ms, b_ms - a_ms, poses[k][c]))
            prev[c] = poses[k][c]
        if turned:
            cols["torso"].append(Symbol(a_ms, b_ms - a_ms, Turn(turns[k])))
            prev_turn = turns[k]
        last_ms = t
    columns = {c: tuple(v) for c, v in cols.items() if v}
    return Score(name, meta, Timing("ms"), initial, columns)


def notate(cap: Capture, *, method: str = "total", name: str | None = None, sigma: float = 0.1,
           min_gap: float = 0.2, prominence: float = 0.4, min_speed: float = 0.3, lean: float = 5.0, turn_step: float = 45.0, grid_ms: int = 10,
           meta: Meta | None = None) -> Notation:
    """Notate a capture. ``sigma`` [s] Gaussian smoothing; ``min_gap`` [s] between key
    frames; ``prominence`` and ``min_speed`` [rad/s] see :func:`key_frames`; ``lean`` see :func:`body_frame`; ``turn_step`` [deg] torso turns are
    rounded to; ``grid_ms`` [ms] key times are rounded to."""
    if method not in METHODS:
        raise LabanError(Diagnostic("LAB-I212", Severity.ERROR, f"unknown key-frame method {method!r}",
                                    hint="choose one of: " + ", ".join(METHODS)))
    if method != "stops":
        from .refnotate import notate_reference

        return notate_reference(cap, method, name=name, grid_ms=grid_ms, meta=meta)
    diags = list(cap.diagnostics)
    times, joints, d2 = clean(cap)
    diags += d2
    dt = float(times[1] - times[0])
    sm = {k: smooth(v, sigma / dt) for k, v in joints.items()}
    axes = body_frame(sm, cap.left_handed, lean)
    vec = segment_vectors(sm, axes)
    # Angular speed by central differences of the unit vectors.
    dv = np.gradient(vec, dt, axis=0)
    speed = np.linalg.norm(dv, axis=2)
    hips = _hips(cap, times, sigma / dt, diags)
    tw = torso_turn(sm, axes, hips)
    # The torso turn's speed [rad/s] joins the segments' for key frames: a turn with the
    # arms still relative to the torso is a movement too.
    turn_speed = np.abs(np.gradient(np.radians(np.unwrap(tw, period=360.0)), dt))
    frames = key_frames(times, np.column_stack([speed, turn_speed]), min_gap=min_gap, prominence=prominence,
                        min_speed=min_speed)
    flat = quantize(vec[frames].reshape(-1, 3))
    ns = len(SEGMENT_COLUMNS)
    poses = [dict(zip(SEGMENT_COLUMNS, flat[k * ns:(k + 1) * ns])) for k in range(len(frames))]
    turns = [float(round(tw[i] / turn_step) * turn_step) + 0.0 if turn_step else 0.0 for i in frames]
    import os

    nm = name or score_name(os.path.basename(cap.source))
    meta = meta or Meta(source=f"{os.path.basename(cap.source)} (skeleton capture)",
                        description=f"notated by laban notate --method {method}")
    score = build_score(nm, times, frames, poses, turns, meta, grid_ms, np.column_stack([speed, turn_speed]))
    if not score.columns:
        diags.append(Diagnostic("LAB-I213", Severity.NOTE,
                                f"{cap.source}: no movement between key frames: the score is only a start pose"))
    return Notation(score, times, vec, speed, frames, poses, turns, diags)


def score_name(stem: str) -> str:
    """A score name from a file name: its stem, lower case, other characters as ``_``."""
    import re

    stem = stem.rsplit(".", 1)[0]
    s = re.sub(r"[^0-9A-Za-z_]+", "_", stem).strip("_").lower() or "gesture"
    if s[0].isdigit():
        s = "g_" + s
    return s
