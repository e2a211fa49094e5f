"""The reference tool's three key-frame algorithms: ``naive``, ``parallel``, ``total``.

The project's own implementation of the algorithms of Microsoft's LabanotationSuite
(LabanEditor: ``algnaive.py``, ``algparallel.py``, ``algtotal.py``, ``labanProcessor.py``
and ``tool/``; MIT License), written from reading them step by step. docs/notation.md
lists where it deliberately differs (reference bugs not copied).

The steps, each a small function here:

1. ``fill_gaps``: frames on the capture's nominal frame grid; where the sensor dropped
   frames (a gap of k frame periods) k - 1 linearly interpolated frames are inserted.
2. ``reference_axes``: per frame, x = the normal of the plane through both shoulders
   and spine_mid (forward), y = right -> left shoulder, z = x cross y (up, in that plane).
3. ``spherical`` / ``bins``: each limb segment (upper arm, forearm) as zenith theta and
   azimuth phi in that frame, binned: theta < 22.5 place high, < 67.5 high, < 112.5
   middle, < 157.5 low, else place low; phi in 45-degree sectors centred on forward,
   left forward, left, ... (positive phi = left). These per-frame labels are the
   ``naive`` output, and the directions every method writes at its key frames: the
   reference quantizes the raw (unsmoothed) frames.
4. key frames:

   - ``total_key_frames``: both wrists' positions smoothed (Gaussian, sigma 5 frames,
     window 31), velocity and acceleration by backward differences, per hand the RMS
     over the three axes of each, each series normalized to [0, 1]; the energy is
     a_left + a_right - v_left - v_right (high where the hands brake and stand still);
     key frames are its peaks (alternating peak/valley detection).
   - ``parallel_key_frames``: per segment, the angular speed on the sphere, smoothed
     twice (sigma 3 frames and sigma 1 frame, window 31); valleys of the wide one, at
     most the first and last within a run of frames of one direction label; each valley
     moved to the minimum of the narrow one between the wide curve's inflection points
     around it; the valleys of the four segments merged in windows of 9 frames
     (0.3 s): the first window keeps its earliest valley, the last its latest, the others
     their mean.

5. The last frame closes the score (the reference's duration -1 pose).

Frame counts in the parameters are at the reference's 30 fps; they are scaled by the
capture's frame rate (the reference notes 15 frames for the 9-frame merge at 50 fps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from laban.lang.directions import Direction, Horizontal, Level

__all__ = [
    "REFERENCE_FPS",
    "RefParams",
    "fill_gaps",
    "reference_axes",
    "spherical",
    "bins",
    "gaussian",
    "total_energy",
    "peaks",
    "total_key_frames",
    "angular_speed",
    "parallel_key_frames",
]

REFERENCE_FPS = 30.0

_SECTORS = (
    Horizontal.FORWARD, Horizontal.LEFT_FORWARD, Horizontal.LEFT, Horizontal.LEFT_BACKWARD,
    Horizontal.BACKWARD, Horizontal.RIGHT_BACKWARD, Horizontal.RIGHT, Horizontal.RIGHT_FORWARD,
)


@dataclass(frozen=True)
class RefParams:
    """The reference's parameters, in frames at :data:`REFERENCE_FPS`."""

    half_window: int = 15  # Gaussian window 31
    total_sigma: float = 5.0
    parallel_sigma: float = 3.0
    narrow_sigma: float = 1.0
    merge_frames: int = 9  # 300 ms
    peak_delta: float = 1e-6
    inflection_min: float = 0.1  # |third derivative|, scaled to a range of 10
    quirks: bool = True
    """Reproduce three slips of the reference's ``parallel`` code that shape its output
    (docs/notation.md, "Reference quirks"): the azimuth rate weighted by ``sin`` of the
    zenith angle taken in degrees as if radians (and the azimuth not unwrapped), the
    inflection point of a sign change chosen by the signed rather than the absolute
    second difference, and in the merge, a segment's stop right after one taken into a
    window passed over. ``False`` gives the intended computation."""

    def scaled(self, fps: float) -> "RefParams":
        """The same durations at another frame rate."""
        k = fps / REFERENCE_FPS
        if abs(k - 1.0) < 0.05:
            return self
        return RefParams(max(1, round(self.half_window * k)), self.total_sigma * k, self.parallel_sigma * k,
                         self.narrow_sigma * k, max(1, round(self.merge_frames * k)), self.peak_delta,
                         self.inflection_min, self.quirks)


# ----------------------------------------------------------------------- frames


def fill_gaps(times: np.ndarray, positions: dict[str, np.ndarray]) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """Uniform frames at the median frame spacing; a gap of k spacings gets k - 1 frames
    interpolated linearly between its two ends (the others are the capture's own
    samples, unchanged). Returns times [s], positions and a mask of the filled frames."""
    t = np.asarray(times, dtype=float)
    period = float(np.median(np.diff(t)))
    steps = np.maximum(1, np.rint(np.diff(t) / period).astype(int))
    index = np.concatenate([[0.0], np.cumsum(steps)])  # grid index of each sample
    grid = np.arange(int(index[-1]) + 1, dtype=float)
    filled = ~np.isin(grid, index)
    out = {name: np.stack([np.interp(grid, index, p[:, k]) for k in range(3)], axis=1) for name, p in positions.items()}
    return grid * period, out, filled


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 1e-12, n, 1.0)


def reference_axes(shoulder_left: np.ndarray, shoulder_right: np.ndarray, spine_mid: np.ndarray,
                   left_handed: bool = False) -> np.ndarray:
    """(T, 3, 3) rows = forward, left, up: forward is the normal of the plane through the
    shoulders and spine_mid, left the shoulder line, up their cross product (so up lies
    in the shoulder-spine plane: the reference's body frame)."""
    left = shoulder_left - shoulder_right
    fwd = np.cross(spine_mid - shoulder_right, left)
    if left_handed:
        fwd = -fwd
    up = np.cross(fwd, left) if not left_handed else np.cross(left, fwd)
    return np.stack([_unit(fwd), _unit(left), _unit(up)], axis=1)


def spherical(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Zenith theta [deg, 0 = up] and azimuth phi [deg, (-180, 180], + = left] of (..., 3)
    body-frame vectors."""
    r = np.linalg.norm(v, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        theta = np.degrees(np.arccos(np.clip(v[..., 2] / np.where(r > 0, r, 1.0), -1.0, 1.0)))
    phi = np.degrees(np.arctan2(v[..., 1], v[..., 0]))
    return theta, phi


_LEVELS = (Level.HIGH, Level.MIDDLE, Level.LOW)
# Direction of (band, sector): band 0 place high, 1-3 high / middle / low, 4 place low.
_TABLE = tuple(
    Direction(Horizontal.PLACE, Level.HIGH) if band == 0 else
    Direction(Horizontal.PLACE, Level.LOW) if band == 4 else
    Direction(_SECTORS[sector], _LEVELS[band - 1])
    for band in range(5) for sector in range(8))


def bins(theta: np.ndarray, phi: np.ndarray) -> list[Direction]:
    """The reference's quantization: zenith bands of 45 degrees (the top and bottom
    22.5 degrees are place high / place low), azimuth sectors of 45 degrees."""
    theta = np.asarray(theta, dtype=float).ravel()
    phi = np.asarray(phi, dtype=float).ravel()
    # Sector k covers (45k - 22.5, 45k + 22.5]; forward also takes -22.5 < phi.
    sector = (np.ceil((phi - 22.5) / 45.0).astype(int)) % 8
    band = np.searchsorted([22.5, 67.5, 112.5, 157.5], theta, side="right")
    return [_TABLE[i] for i in (band * 8 + sector).tolist()]


# ---------------------------------------------------------------------- filters


def gaussian(x: np.ndarray, sigma: float, half: int) -> np.ndarray:
    """Gaussian filter along axis 0 with a window of 2 * half + 1 frames, the edges
    padded with the first / last sample."""
    k = np.exp(-0.5 * (np.arange(-half, half + 1) / sigma) ** 2)
    k /= k.sum()
    flat = np.asarray(x, dtype=float).reshape(len(x), -1)
    padded = np.concatenate([np.repeat(flat[:1], half, 0), flat, np.repeat(flat[-1:], half, 0)])
    win = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1, axis=0)
    return (win @ k).reshape(np.shape(x))


def _backward_diff(x: np.ndarray, dt: float) -> np.ndarray:
    d = np.empty_like(x)
    d[1:] = (x[1:] - x[:-1]) / dt
    d[0] = d[1]
    return d


def _normalized(x: np.ndarray) -> np.ndarray:
    lo, hi = float(x.min()), float(x.max())
    return (x - lo) / (hi - lo) if hi > lo else np.zeros_like(x)


# ------------------------------------------------------------------------- total


def total_energy(wrist_left: np.ndarray, wrist_right: np.ndarray, dt: float, p: RefParams = RefParams()) -> np.ndarray:
    """a_left + a_right - v_left - v_right, each the per-frame RMS over x, y, z of the
    smoothed wrist's velocity / acceleration, normalized to [0, 1]."""
    e = np.zeros(len(wrist_left))
    for w in (wrist_left, wrist_right):
        v = _backward_diff(gaussian(w, p.total_sigma, p.half_window), dt)
        a = _backward_diff(v, dt)
        e += _normalized(np.sqrt((a ** 2).mean(axis=1))) - _normalized(np.sqrt((v ** 2).mean(axis=1)))
    return e


def peaks(y: np.ndarray, delta: float) -> list[int]:
    """Peaks of ``y`` by alternating detection: a maximum counts once the curve has
    fallen ``delta`` below it, and the search then looks for the next valley (that
    the curve rises ``delta`` above) before the next peak. The search starts with a
    valley, so a capture that begins at its highest value does not start with a peak;
    a peak at the very end (no fall after it) is not counted."""
    out: list[int] = []
    looking_for_peak = False
    ext, ext_i = float(y[0]), 0
    for i in range(1, len(y)):
        v = float(y[i])
        if looking_for_peak:
            if v > ext:
                ext, ext_i = v, i
            elif v < ext - delta:
                out.append(ext_i)
                looking_for_peak = False
                ext = v
                ext_i = i
        else:
            if v < ext:
                ext, ext_i = v, i
            elif v > ext + delta:
                looking_for_peak = True
                ext = v
                ext_i = i
    return out


def total_key_frames(wrist_left: np.ndarray, wrist_right: np.ndarray, dt: float,
                     p: RefParams = RefParams()) -> list[int]:
    """Peaks of :func:`total_energy`."""
    return peaks(total_energy(wrist_left, wrist_right, dt, p), p.peak_delta)


# ---------------------------------------------------------------------- parallel


def angular_speed(theta: np.ndarray, phi: np.ndarray, quirks: bool = False) -> np.ndarray:
    """Speed on the sphere [deg per frame]: sqrt((dphi sin theta)^2 + dtheta^2) by
    forward differences (the last repeated), dphi wrapped to (-180, 180]. With
    ``quirks`` as the reference computes it: sin of the degree value taken as radians,
    dphi not wrapped."""
    dth = np.diff(theta)
    dph = np.diff(phi)
    if not quirks:
        dph = (dph + 180.0) % 360.0 - 180.0
    dth = np.append(dth, dth[-1])
    dph = np.append(dph, dph[-1])
    weight = np.sin(theta) if quirks else np.sin(np.radians(theta))
    return np.hypot(dph * weight, dth)


def _valleys(y: np.ndarray) -> list[int]:
    """Strict local minima of y in frames 2 .. T-3 (the reference's search range)."""
    d = np.diff(y)
    i = np.flatnonzero((d[1:-2] < 0) & (d[2:-1] > 0)) + 2
    return i.tolist()


def _runs(labels: list) -> list[tuple[int, int]]:
    """[start, end] of the runs of equal labels over frames 0 .. T-2."""
    out = []
    start = 0
    for i in range(1, len(labels) - 1):
        if labels[i] != labels[start]:
            out.append((start, i - 1))
            start = i
    out.append((start, len(labels) - 2))
    return out


def _inflections(y: np.ndarray, min_third: float, quirks: bool = False) -> list[int]:
    """0, the frames where the second difference of y changes sign with a clear third
    difference (scaled to a range of 10), the one of the pair nearer zero (with
    ``quirks``: the first when the difference rises, else the second), and T-1."""
    def der(a):
        d = np.diff(a)
        return np.append(d, d[-1])

    dd = der(der(y))
    ddd = der(dd)
    rng2, rng3 = float(dd.max() - dd.min()), float(ddd.max() - ddd.min())
    dd = 10.0 * dd / rng2 if rng2 > 0 else dd
    ddd = 10.0 * ddd / rng3 if rng3 > 0 else ddd
    out = [0]
    for i in range(len(dd) - 1):
        if dd[i] * dd[i + 1] < 0 and abs(ddd[i]) > min_third:
            first = dd[i] < dd[i + 1] if quirks else abs(dd[i]) < abs(dd[i + 1])
            out.append(i if first else i + 1)
    out.append(len(y) - 1)
    return out


def segment_valleys(speed: np.ndarray, labels: list, p: RefParams = RefParams()) -> list[int]:
    """One segment's stops: valleys of the wide-smoothed speed (first and last within
    a run of one direction label), each moved to the narrow-smoothed speed's minimum
    between the inflection points of the wide curve around it."""
    wide = gaussian(speed, p.parallel_sigma, p.half_window)
    narrow = gaussian(speed, p.narrow_sigma, p.half_window)
    corners = set(_valleys(wide))
    for a, b in _runs(labels):
        inside = sorted(c for c in corners if a <= c <= b)
        corners -= set(inside[1:-1])
    infl = _inflections(wide, p.inflection_min, p.quirks)
    out = []
    for c in sorted(corners):
        k = next(k for k in range(1, len(infl)) if infl[k] > c)
        lo, hi = infl[k - 1], infl[k]
        out.append(lo + int(np.argmin(narrow[lo:hi + 1])))
    return out


def _take(stops: list[int], a: int, b: int, quirks: bool) -> tuple[list[int], list[int]]:
    """(taken, left) of one segment's sorted stops for the window [a, b]. With
    ``quirks`` every second stop of a run inside the window is passed over and stays."""
    taken, left = [], []
    skip = False
    for f in stops:
        if a <= f <= b and not skip:
            taken.append(f)
            skip = quirks
        else:
            left.append(f)
            skip = False
    return taken, left


def merge_valleys(valleys: list[list[int]], n: int, window: int, quirks: bool = False) -> list[int]:
    """Merge the stops of all segments: windows of ``window`` + 1 frames open at a stop
    (each at least ``window`` frames after the previous one's start); a window's stops
    become one key frame: the earliest in the first window, the latest in the last, the
    (truncated) mean elsewhere."""
    marked = np.zeros(n, dtype=bool)
    for v in valleys:
        marked[v] = True
    starts = []
    i = 0
    while i < n:
        if marked[i]:
            starts.append(i)
            i += window
        else:
            i += 1
    left = [sorted(v) for v in valleys]
    out = set()
    for w, a in enumerate(starts):
        group = []
        for s in range(len(left)):
            taken, left[s] = _take(left[s], a, a + window, quirks)
            group += taken
        if not group:
            continue
        if w == 0:
            out.add(min(group))
        elif w == len(starts) - 1:
            out.add(max(group))
        else:
            out.add(int(sum(group) / len(group)))
    return sorted(out)


def parallel_key_frames(speeds: list[np.ndarray], labels: list[list], p: RefParams = RefParams()) -> list[int]:
    """Key frames of the parallel method from each segment's angular speed and per-frame
    direction labels."""
    vs = [segment_valleys(s, lab, p) for s, lab in zip(speeds, labels)]
    return merge_valleys(vs, len(speeds[0]), p.merge_frames, p.quirks)
