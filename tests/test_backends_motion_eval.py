"""motion.evaluate gives the same samples whatever the order of the query times."""

from __future__ import annotations

import numpy as np

from laban.backends.motion import Move, _interp, evaluate


def test_unsorted_times_match_sorted():
    idx = np.array([0, 2])
    moves = [Move("arm", idx, 0.0, 1.0, np.array([0.0, 0.0]), np.array([1.0, -0.5]), w0=0.0, w1=1.0),
             Move("arm", idx, 1.0, 1.5, np.array([1.0, -0.5]), np.array([0.2, 0.3]), w0=1.0, w1=1.5),
             Move("head", np.array([1]), 0.2, 0.9, np.array([0.0]), np.array([0.4]), w0=0.2, w1=0.9)]
    q0 = np.zeros(3)
    times = np.linspace(-0.1, 1.7, 37)
    Qs, Vs = evaluate(moves, q0, times)
    perm = np.random.default_rng(0).permutation(len(times))
    Qp, Vp = evaluate(moves, q0, times[perm])
    assert np.allclose(Qp, Qs[perm]) and np.allclose(Vp, Vs[perm])
    assert np.allclose(Qs[-1], [0.2, 0.4, 0.3]) and np.allclose(Vs[0], 0)


def _reference(moves, q_start, times):
    """Move by move, as the evaluation was written before its phase polynomials were batched."""
    Q = np.tile(q_start, (len(times), 1))
    V = np.zeros_like(Q)
    groups: dict[str, list] = {}
    for m in moves:
        groups.setdefault(m.group, []).append(m)
    for ms in groups.values():
        for m in sorted(ms, key=lambda x: x.w0):
            T = m.w1 - m.w0
            a = int(np.searchsorted(times, m.w1 - 1e-12, "left"))
            Q[a:, m.idx] = m.q1
            if T <= 1e-12:
                continue
            i0, i1 = int(np.searchsorted(times, m.w0, "right")), int(np.searchsorted(times, m.w1, "left"))
            if i1 <= i0:
                continue
            u = (times[i0:i1] - m.w0) / T
            s = u * u * u * (10 - 15 * u + 6 * u * u)
            ds = 30 * u * u * (1 - u) * (1 - u)
            Q[i0:i1, m.idx] = m.q0 + s[:, None] * (m.q1 - m.q0)
            V[i0:i1, m.idx] = (ds / T)[:, None] * (m.q1 - m.q0)
    return Q, V


def test_batched_phases_are_the_same_floats():
    """Overlapping stages on consecutive and scattered columns, an instantaneous move, a
    hold: the same bits as move-by-move evaluation, on short (bisect) and long time lists."""
    rng = np.random.default_rng(1)
    arm, upper, fore = np.array([1, 2, 3, 4]), np.array([1, 2]), np.array([4, 3])
    moves = [Move("arm", upper, 0.0, 0.6, rng.normal(size=2), rng.normal(size=2), w0=0.05, w1=0.63),
             Move("arm", fore, 0.2, 1.0, rng.normal(size=2), rng.normal(size=2), w0=0.21, w1=1.07),
             Move("arm", arm, 1.2, 1.2, rng.normal(size=4), rng.normal(size=4), w0=1.3, w1=1.3),
             Move("head", np.array([0]), 0.1, 0.9, np.array([0.3]), np.array([-0.2]), w0=0.11, w1=0.93),
             Move("torso", np.array([6, 5]), 0.5, 1.5, rng.normal(size=2), rng.normal(size=2), w0=0.52, w1=1.61)]
    q0 = rng.normal(size=7)
    # the last two: rows that end before most moves start (those are passed over), and a
    # last row exactly at an instantaneous move (its hold is written there)
    for times in (np.sort(rng.uniform(0.0, 1.8, 40)), np.linspace(0.0, 1.8, 300),
                  np.sort(rng.uniform(0.0, 0.3, 12)), np.array([0.4, 1.3]), np.array([1.3 - 1e-13])):
        Q, V = evaluate(moves, q0, times)
        Qr, Vr = _reference(moves, q0, times)
        assert np.array_equal(Q, Qr) and np.array_equal(V, Vr)


def test_interp_is_numpys():
    """The retimer's warp: _interp(x, xp, fp) is float(np.interp(x, xp, fp)) to the bit, at
    the knots, between them, outside them, on flat stretches and for NaN."""
    rng = np.random.default_rng(2)
    for trial in range(400):
        xp = np.unique(np.round(rng.uniform(0.0, 5.0, int(rng.integers(2, 25))), 3 if trial % 2 else 9))
        if len(xp) < 2:
            continue
        fp = np.cumsum(np.diff(xp, prepend=0.0) * rng.choice([0.0, 0.7, 1.0, 2.5], len(xp)))
        xs = [*rng.uniform(-0.5, 5.5, 20).tolist(), *xp.tolist(), float(np.nextafter(xp[1], 0.0)), -1e-300]
        xl, fl = xp.tolist(), fp.tolist()
        for x in xs:
            assert _interp(x, xl, fl) == float(np.interp(x, xp, fp)), (x, xl, fl)
    assert np.isnan(_interp(float("nan"), [0.0, 1.0], [0.0, 2.0]))
