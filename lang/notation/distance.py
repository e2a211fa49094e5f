"""Score distance: the published measure used to cluster the gesture library.

The distance between two scores is the sum, over aligned key poses and over the five
limb columns (head, upper arms, forearms), of the geodesic angle [rad] between the two
segments' directions on the sphere.

Alignment, two choices:

- ``resample`` (default): both scores are sampled at the same ``n`` instants spread
  evenly over their own duration (time normalized to [0, 1]); at each instant every
  column is where the score puts it: the arrived direction, the start pose, or, while a
  symbol is in progress, the spherical interpolation toward it (the semantics of
  :func:`laban.compiler.ir.key_poses`). Every pair is then compared on the same number
  of poses, so distances between long and short scores are comparable, the matrix is
  one vectorized computation (the whole library in milliseconds), and it is a true
  metric on the sampled poses (symmetric, triangle inequality), which average-linkage
  clustering expects.
- ``dtw``: dynamic time warping over the two key-pose sequences themselves (local cost
  = the summed angle of one pose pair). It tolerates a gesture whose parts are
  performed at different relative speeds, but its path length varies with the pair
  (from max(n, m) to n + m - 1 pose pairs), so totals of different pairs are less
  comparable, it is not a metric, and it costs O(n m) per pair.

Columns a score never mentions count as the rest pose (head forward middle, arms and
forearms place low). ``place middle`` has no vector: it is 0 from itself and pi/2 from
any direction. The torso turn is not part of the published distance and is ignored.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from laban.compiler import ir
from laban.lang.directions import Direction

__all__ = ["DISTANCE_COLUMNS", "REST", "METHODS", "pose_samples", "poses_at", "key_pose_vectors", "distance", "distance_matrix"]

DISTANCE_COLUMNS: tuple[str, ...] = ir.LIMB_COLUMNS
METHODS: tuple[str, ...] = ("resample", "dtw")
REST: dict[str, Direction] = {
    "head": Direction.parse("forward middle"),
    "right_arm": Direction.parse("place low"),
    "right_forearm": Direction.parse("place low"),
    "left_arm": Direction.parse("place low"),
    "left_forearm": Direction.parse("place low"),
}
DEFAULT_SAMPLES = 16


def _vec(v) -> tuple[float, float, float]:
    if isinstance(v, Direction):
        return v.vector() or (0.0, 0.0, 0.0)  # place middle: no direction
    return (0.0, 0.0, 0.0)


def _slerp(a, b, u: float):
    if not any(a) or not any(b):
        return b if u >= 1.0 else a
    return ir.slerp(a, b, u)


def pose_samples(score: ir.Score, n: int = DEFAULT_SAMPLES) -> np.ndarray:
    """(n, 5, 3) segment vectors of :data:`DISTANCE_COLUMNS` at n instants evenly spread
    over the score's duration (zero vectors for ``place middle``)."""
    dur = score.timing.to_seconds(score.duration)
    ts = [dur * k / (n - 1) for k in range(n)] if n > 1 else [dur]
    return poses_at(score, ts)


def poses_at(score: ir.Score, ts: Sequence[float], ease=None) -> np.ndarray:
    """(len(ts), 5, 3) segment vectors at the times ``ts`` [s] (sorted ascending). While a
    symbol is in progress the segment is interpolated on the sphere by the elapsed
    fraction u, or by ``ease(u)`` when given (e.g. smoothstep for natural motion)."""
    tm = score.timing
    out = np.zeros((len(ts), len(DISTANCE_COLUMNS), 3))
    for c, col in enumerate(DISTANCE_COLUMNS):
        start = _vec(score.initial.get(col, REST[col]))
        segs = []
        prev = start
        for s in score.columns.get(col, ()):
            a, b = tm.to_seconds(s.start), tm.to_seconds(s.end)
            to = _vec(s.value)
            segs.append((a, b, prev, to))
            prev = to
        j = 0
        cur = start
        for k, t in enumerate(ts):
            while j < len(segs) and segs[j][1] <= t + 1e-9:
                cur = segs[j][3]
                j += 1
            v = cur
            if j < len(segs) and segs[j][0] < t - 1e-9:
                a, b, frm, to = segs[j]
                u = (t - a) / (b - a)
                v = _slerp(frm, to, ease(u) if ease else u)
            out[k, c] = v
    return out


def key_pose_vectors(score: ir.Score) -> np.ndarray:
    """(K, 5, 3) vectors at the score's key poses (start pose and every symbol end)."""
    from laban.compiler.passes.timing import to_seconds

    poses = ir.key_poses(to_seconds(score))
    if not poses:
        poses = [ir.KeyPose(0.0, {})]
    out = np.zeros((len(poses), len(DISTANCE_COLUMNS), 3))
    for k, p in enumerate(poses):
        for c, col in enumerate(DISTANCE_COLUMNS):
            tgt = p.targets.get(col)
            if tgt is None:
                out[k, c] = _vec(REST[col])
            elif tgt.vector is not None:
                out[k, c] = tgt.vector
    return out


def _angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Geodesic angles between vectors along the last axis; zero vectors: 0 between two,
    pi/2 against a direction."""
    dots = np.clip((a * b).sum(-1), -1.0, 1.0)
    ang = np.arccos(dots)
    za = ~a.any(-1)
    zb = ~b.any(-1)
    return np.where(za & zb, 0.0, ang)


def _dtw(a: np.ndarray, b: np.ndarray) -> float:
    cost = _angles(a[:, None], b[None, :]).sum(-1)  # (n, m)
    n, m = cost.shape
    acc = np.full((n + 1, m + 1), math.inf)
    acc[0, 0] = 0.0
    for i in range(1, n + 1):
        row, prev = acc[i], acc[i - 1]
        ci = cost[i - 1]
        for j in range(1, m + 1):
            row[j] = ci[j - 1] + min(prev[j], row[j - 1], prev[j - 1])
    return float(acc[n, m])


def distance(a: ir.Score, b: ir.Score, *, method: str = "resample", n: int = DEFAULT_SAMPLES) -> float:
    """The score distance [rad] (see the module docstring)."""
    if method == "resample":
        return float(_angles(pose_samples(a, n), pose_samples(b, n)).sum())
    if method == "dtw":
        return _dtw(key_pose_vectors(a), key_pose_vectors(b))
    from laban.lang.errors import Diagnostic, LabanError, Severity

    raise LabanError(Diagnostic("LAB-I240", Severity.ERROR, f"unknown alignment {method!r}",
                                hint="choose one of: " + ", ".join(METHODS)))


def distance_matrix(scores: Sequence[ir.Score], *, method: str = "resample", n: int = DEFAULT_SAMPLES) -> np.ndarray:
    """Symmetric (S, S) matrix of :func:`distance` between all pairs."""
    S = len(scores)
    if method == "resample":
        V = np.stack([pose_samples(s, n) for s in scores]) if S else np.zeros((0, n, 5, 3))
        flat = V.reshape(S, -1, 3)  # (S, n*5, 3)
        dots = np.clip(np.einsum("ikx,jkx->ijk", flat, flat), -1.0, 1.0)
        ang = np.arccos(dots)
        z = ~flat.any(-1)  # (S, n*5)
        both = z[:, None, :] & z[None, :, :]
        one = z[:, None, :] ^ z[None, :, :]
        ang = np.where(both, 0.0, np.where(one, math.pi / 2, ang))
        D = ang.sum(-1)
        np.fill_diagonal(D, 0.0)
        return (D + D.T) / 2
    kp = [key_pose_vectors(s) for s in scores]
    D = np.zeros((S, S))
    for i in range(S):
        for j in range(i + 1, S):
            D[i, j] = D[j, i] = _dtw(kp[i], kp[j])
    return D
