"""Joint key frames -> a smooth timed trajectory (minimum jerk), retimed to the limits.

Each joint group (head, each arm, torso) moves from key frame to key frame with a
minimum-jerk profile (zero velocity and acceleration at both ends), during the time the
score's symbols move it, and holds in between. Minimum jerk between two in-limit
positions never leaves the interval between them, so position limits hold by
construction; its peak velocity is 1.875 |dq| / T and peak acceleration 5.7735 |dq| / T^2,
so a move too fast for a joint is detected exactly and the timeline is *slowed* (a
piecewise-linear time warp that stretches the intervals the move spans, so every group
stays in sync) with a ROB-W002 diagnostic.

``amax`` is either one array of per-joint acceleration limits, or a callable
``amax(move) -> array`` giving the limits for that move: the compiler passes
``backends.dynamics.TorqueAwareAccel``, which lowers them where the actuator's torque left
after gravity cannot accelerate the inertia the move carries. The callable sees only the
move's own fields (group, idx, t0, t1, q0, q1), so moves created elsewhere (the staged moves
of ``backends.paths``) get the same treatment.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from functools import partial
from dataclasses import dataclass, field
from typing import Callable, Union

import numpy as np

__all__ = ["Move", "np_sum", "plan_timing", "required_duration", "sample", "evaluate", "positions", "PEAK_VEL", "PEAK_ACC",
           "LIMIT_MARGIN", "AccelLimits"]

PEAK_VEL = 1.875
PEAK_ACC = 5.773502691896258  # 10 / sqrt(3)
LIMIT_MARGIN = 0.995  # retime to 99.5 % of a limit: sampled values stay strictly inside


@dataclass
class Move:
    """Group ``group`` goes from ``q0`` to ``q1`` (values of joint indices ``idx``) during
    [t0, t1] [s]; ``cause`` is the symbol info used by the diagnostic."""

    group: str
    idx: np.ndarray
    t0: float
    t1: float
    q0: np.ndarray
    q1: np.ndarray
    cause: object = None
    w0: float = 0.0  # warped times
    w1: float = 0.0
    slowed_from: float | None = None
    limit_joint: int | None = field(default=None)
    staged: str | None = None  # a stage of a move split to avoid self-collision (backends.paths)


AccelLimits = Union[np.ndarray, Callable[[Move], np.ndarray]]
"""Per-joint acceleration limits [rad/s^2]: one array, or per move (see the module docstring)."""


def required_duration(m: Move, vmax: np.ndarray, amax: AccelLimits) -> tuple[float, int | None]:
    """Shortest duration [s] of ``m`` inside the limits, and the joint that sets it."""
    key = (id(vmax), id(amax))
    hit = m.__dict__.get("_req")
    if hit is not None and hit[0] == key:
        return hit[1]
    out = _required_duration(m, vmax, amax)
    m.__dict__["_req"] = (key, out)
    return out


def _required_duration(m: Move, vmax: np.ndarray, amax: AccelLimits) -> tuple[float, int | None]:
    dq = np.abs(m.q1 - m.q0)
    if not len(dq) or float(dq.max()) < 1e-12:
        return 0.0, None
    if callable(amax):
        amax = amax(m)
    tv = PEAK_VEL * dq / (vmax[m.idx] * LIMIT_MARGIN)
    ta = np.sqrt(PEAK_ACC * dq / (amax[m.idx] * LIMIT_MARGIN))
    t = np.maximum(tv, ta)
    j = int(np.argmax(t))
    return float(t[j]), int(m.idx[j])


def plan_timing(moves: list[Move], end: float, vmax: np.ndarray, amax: AccelLimits) -> tuple[callable, float]:
    """Compute warped times (``w0``/``w1``) for every move; returns (warp function, new end).

    The event times cut the score into intervals; a move too fast for its joints stretches
    the intervals it spans (their ``scale``) until it has its required duration, move after
    move, until no move needs more (at most 60 rounds). Staging retimes every trial timeline
    (~300 times per library sweep on a dozen moves each), so the rounds run on Python floats:
    the same IEEE operations numpy did on the same values (``np.diff``, the products, a
    range's sum as ``np.sum`` forms it: :func:`np_sum`, the sequential ``np.cumsum``),
    without a numpy call per move and round."""
    events = sorted({0.0, float(end), *(float(m.t0) for m in moves), *(float(m.t1) for m in moves)})
    d = [y - x for x, y in zip(events, events[1:])]  # = np.diff(events)
    scale = [1.0] * len(d)
    prepare = getattr(amax, "prepare", None)  # the torque model works out its answers in one batch
    if prepare is not None:
        key = (id(vmax), id(amax))
        prepare([m for m in moves if _asks(m, key)])
    plan = []
    for m in moves:
        a = bisect_left(events, m.t0 - 1e-12)  # = np.searchsorted(ev, m.t0 - 1e-12)
        b = bisect_left(events, m.t1 - 1e-12)
        req, j = required_duration(m, vmax, amax)
        m.limit_joint = j
        if b > a:  # a move spanning no interval is never stretched
            plan.append((m, a, b, req))
    # (the events are distinct and sorted, so every interval d > 0 and a range's base
    # duration sum(d[a:b]) > 0: the old "base <= 0" guard never fired)
    for _ in range(60):
        changed = False
        for m, a, b, req in plan:
            have = np_sum([x * y for x, y in zip(d[a:b], scale[a:b])])
            if req > have * (1 + 1e-12):
                if m.slowed_from is None:
                    m.slowed_from = have
                f = req / have * (1 + 1e-9)
                scale[a:b] = [x * f for x in scale[a:b]]
                changed = True
        if not changed:
            break
    cum_l = [0.0]
    c = 0.0
    for x, y in zip(d, scale):  # = np.cumsum(d * scale), which adds in order (0.0 + x = x: x > 0)
        c += x * y
        cum_l.append(c)
    ev_l = events

    def warp(t: float) -> float:  # = float(np.interp(t, ev, cum)), see _interp
        return _interp(float(t), ev_l, cum_l)

    for m in moves:
        m.w0, m.w1 = warp(m.t0), warp(m.t1)
    return warp, cum_l[-1]


def _asks(m: Move, key: tuple) -> bool:
    """Whether ``required_duration(m, vmax, amax)`` (``key``: their ids) will call ``amax(m)``:
    not remembered on the move, and the move moves (as :func:`_required_duration` tests)."""
    hit = m.__dict__.get("_req")
    if hit is not None and hit[0] == key:
        return False
    dq = np.abs(m.q1 - m.q0)
    return bool(len(dq)) and not float(dq.max()) < 1e-12


def np_sum(x: list[float]) -> float:
    """``float(np.sum(np.array(x)))`` for float64 values: numpy adds to its identity 0.0
    the pairwise sum of the values (``pairwise_sum`` in numpy's loops_utils: in order below
    8 values, eight running sums up to 128, halves beyond). Checked against np.sum on
    random arrays in tests/test_motion.py."""
    return 0.0 + _pairwise(x, 0, len(x))


def _pairwise(x: list[float], lo: int, n: int) -> float:
    if n < 8:
        res = -0.0
        for i in range(lo, lo + n):
            res += x[i]
        return res
    if n <= 128:
        r = x[lo:lo + 8]
        i = 8
        while i < n - n % 8:
            for k in range(8):
                r[k] += x[lo + i + k]
            i += 8
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        for i in range(i, n):
            res += x[lo + i]
        return res
    n2 = n // 2
    n2 -= n2 % 8
    return _pairwise(x, lo, n2) + _pairwise(x, lo + n2, n - n2)


def _interp(x: float, xp: list[float], fp: list[float]) -> float:
    """``float(np.interp(x, xp, fp))`` for one time ``x`` (``xp`` increasing): numpy's
    own steps (its ``arr_interp`` for a scalar: the interval by binary search, ``fp`` at a
    knot, ``slope * (x - xp[j]) + fp[j]`` between, the same IEEE operations in Python
    floats) without building arrays for one number. The time warp of every retiming is
    evaluated some 20 000 times per library sweep, each a numpy call on a short list."""
    if x != x:  # NaN
        return x
    if x < xp[0]:
        return fp[0]
    n = len(xp)
    if x > xp[-1]:
        return fp[-1]
    j = bisect_right(xp, x) - 1  # xp[j] <= x < xp[j + 1]
    if j >= n - 1 or xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    r = slope * (x - xp[j]) + fp[j]
    if r != r:  # numpy: NaN in one direction, try the other
        r = slope * (x - xp[j + 1]) + fp[j + 1]
        if r != r and fp[j] == fp[j + 1]:
            r = fp[j]
    return r


def _minjerk(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    u = np.clip(u, 0.0, 1.0)
    s = u * u * u * (10 - 15 * u + 6 * u * u)
    ds = 30 * u * u * (1 - u) * (1 - u)
    return s, ds


def sample(moves: list[Move], q_start: np.ndarray, end: float, rate: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample every joint at ``rate`` [Hz] from 0 to ``end`` (warped seconds). Returns
    (times [n], positions [n, joints], velocities [n, joints])."""
    n = int(math.floor(end * rate + 1e-9)) + 1
    times = np.arange(n) / rate
    if end - times[-1] > 1e-6:
        times = np.append(times, end)
    Q, V = evaluate(moves, q_start, times)
    return times, Q, V


def evaluate(moves: list[Move], q_start: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities of every joint at the given (warped) times [s]."""
    return _evaluate(moves, q_start, times, True)


def positions(moves: list[Move], q_start: np.ndarray, times: np.ndarray) -> np.ndarray:
    """``evaluate(moves, q_start, times)[0]`` without computing the velocities (the path
    checker's and the retimer's inner loops): the same values."""
    return _evaluate(moves, q_start, times, False)[0]


def _evaluate(moves: list[Move], q_start: np.ndarray, times: np.ndarray,
              velocities: bool) -> tuple[np.ndarray, np.ndarray | None]:
    times = np.asarray(times, dtype=float)
    n = len(times)
    Q = np.empty((n, len(q_start)), dtype=getattr(q_start, "dtype", float))
    Q[:] = q_start  # = np.tile(q_start, (n, 1)), without tile's Python overhead
    V = np.zeros_like(Q) if velocities else None
    tl = times.tolist() if n <= 64 else None
    if n > 1 and not (_ascending(tl) if tl is not None else np.all(times[1:] >= times[:-1])):
        order = np.argsort(times, kind="stable")  # evaluate sorted, then undo the sort
        Qs, Vs = _evaluate(moves, q_start, times[order], velocities)
        Q[order] = Qs
        if velocities:
            V[order] = Vs
        return Q, V
    # The path checker and the retimer call this thousands of times per gesture on a few
    # dozen times: there the index searches run on a Python list (bisect = searchsorted on
    # the same floats); the arithmetic is numpy's, in the same order as ever.
    if tl is not None:
        left = partial(bisect_left, tl)
        right = partial(bisect_right, tl)
    else:  # sampling a whole gesture: numpy's search beats converting the times
        left = lambda x: int(np.searchsorted(times, x, "left"))  # noqa: E731
        right = lambda x: int(np.searchsorted(times, x, "right"))  # noqa: E731
    by_group: dict[str, list[Move]] = {}
    for m in moves:
        by_group.setdefault(m.group, []).append(m)
    # Two passes: the index searches and every move's phase polynomial first (one numpy
    # expression over the samples of all moves: the same operations on the same floats,
    # element by element), then the writes, in the order they always had (per group, by
    # start time: a later move's hold overwrites an earlier one's).
    plan = []  # (move, columns, a, i0, i1)
    segs = []
    last = tl[-1] if tl else (float(times[-1]) if n else -math.inf)
    for ms in by_group.values():
        ms.sort(key=_by_w0)
        for m in ms:
            w0, w1 = m.w0, m.w1
            if w0 - 1e-12 > last and w1 - 1e-12 > last:
                continue  # after the last time: a = n and no sample inside (it writes nothing)
            a = left(w1 - 1e-12)  # times >= w1 - 1e-12
            i0 = i1 = 0
            if w1 - w0 > 1e-12:
                i0 = right(w0)  # times > w0
                i1 = left(w1)  # times < w1
                if i1 > i0:
                    segs.append((i0, i1, w0, w1 - w0))
                else:
                    i1 = i0
            plan.append((m, _columns(m), a, i0, i1))
    if segs:
        if len(segs) == 1:
            i0, i1, w0, T = segs[0]
            u = (times[i0:i1] - w0) / T
        elif tl is not None:  # (t - w0) / T in Python floats: the same IEEE operations
            u = np.array([(t - w0) / T for i0, i1, w0, T in segs for t in tl[i0:i1]])
        else:
            lens = [i1 - i0 for i0, i1, _, _ in segs]
            tt = np.concatenate([times[i0:i1] for i0, i1, _, _ in segs])
            u = (tt - np.repeat([x[2] for x in segs], lens)) / np.repeat([x[3] for x in segs], lens)
        # w0 < t < w1, so 0 < u <= 1 in floating point too (t - w0 <= w1 - w0): the
        # clip of _minjerk changes nothing here; the same expressions as _minjerk's
        s_all = u * u * u * (10 - 15 * u + 6 * u * u)
        ds_all = 30 * u * u * (1 - u) * (1 - u) if velocities else None
    off = 0
    for m, cols, a, i0, i1 in plan:
        if a < n:
            Q[a:, cols] = m.q1
        if i1 <= i0:
            continue
        k = off + i1 - i0
        dq = _dq(m)
        Q[i0:i1, cols] = m.q0 + s_all[off:k, None] * dq  # = np.outer(s, dq): the same products
        if velocities:
            V[i0:i1, cols] = (ds_all[off:k] / (m.w1 - m.w0))[:, None] * dq
        off = k
    return Q, V


def _ascending(tl: list[float]) -> bool:
    """``all(a <= b for a, b in zip(tl, tl[1:]))``: a sorted list is its own sort (a stable
    sort keeps it), and without NaN (a NaN makes the sum NaN) the converse holds; with
    infinities of both signs or NaN, the pairwise test itself."""
    if tl != sorted(tl):
        return False
    total = sum(tl)
    return total == total or all(a <= b for a, b in zip(tl, tl[1:]))


def _dq(m: Move) -> np.ndarray:
    """``m.q1 - m.q0``, remembered on the move for the arrays it has (moves are not
    edited in place: new positions are new arrays)."""
    hit = m.__dict__.get("_dq")
    if hit is not None and hit[0] is m.q0 and hit[1] is m.q1:
        return hit[2]
    dq = m.q1 - m.q0
    m.__dict__["_dq"] = (m.q0, m.q1, dq)
    return dq


def _columns(m: Move):
    """The columns of ``m``'s joints: a slice when they are consecutive (the same
    elements as indexing with ``m.idx``, without numpy's fancy indexing)."""
    hit = m.__dict__.get("_cols")
    if hit is not None and hit[0] is m.idx:
        return hit[1]
    idx = [int(i) for i in m.idx]
    cols = slice(idx[0], idx[-1] + 1) if idx and idx == list(range(idx[0], idx[-1] + 1)) else m.idx
    m.__dict__["_cols"] = (m.idx, cols)
    return cols


def _by_w0(m: Move) -> float:
    return m.w0
