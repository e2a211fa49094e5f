"""motion.evaluate gives the same samples whatever the order of the query times."""

from __future__ import annotations

import numpy as np

from laban.backends.motion import Move, _ascending, _interp, np_sum, evaluate, plan_timing, required_duration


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


def test_np_sum_is_numpys():
    """np_sum(x) is float(np.sum(np.array(x))) to the bit: lengths below 8 (in order), up to
    128 (eight running sums) and beyond (halves), values over 16 orders of magnitude."""
    rng = np.random.default_rng(3)
    for trial in range(3000):
        n = int(rng.integers(0, 20 if trial % 2 else 300))
        x = rng.standard_normal(n) * 10.0 ** rng.integers(-8, 8, n)
        if trial % 3 == 0:
            x = np.abs(x)
        assert np_sum(x.tolist()) == float(np.sum(x)), x
    assert str(np_sum([])) == str(float(np.sum(np.zeros(0))))


def _plan_reference(moves, end, vmax, amax):
    """plan_timing as it was written on numpy arrays (before its rounds ran on floats)."""
    events = sorted({0.0, end, *(m.t0 for m in moves), *(m.t1 for m in moves)})
    ev = np.array(events)
    d = np.diff(ev)
    scale = np.ones(len(d))
    ranges, reqs = [], []
    for m in moves:
        ranges.append((int(np.searchsorted(ev, m.t0 - 1e-12)), int(np.searchsorted(ev, m.t1 - 1e-12))))
        req, j = required_duration(m, vmax, amax)
        reqs.append(req)
        m.limit_joint = j
    for _ in range(60):
        changed = False
        for m, (a, b), req in zip(moves, ranges, reqs):
            have = float(np.sum(d[a:b] * scale[a:b]))
            if req > have * (1 + 1e-12) and b > a:
                if float(np.sum(d[a:b])) <= 0:
                    continue
                if m.slowed_from is None:
                    m.slowed_from = have
                scale[a:b] *= req / have * (1 + 1e-9)
                changed = True
        if not changed:
            break
    cum = np.concatenate([[0.0], np.cumsum(d * scale)])
    for m in moves:
        m.w0, m.w1 = float(np.interp(m.t0, ev, cum)), float(np.interp(m.t1, ev, cum))
    return float(cum[-1]), (ev, cum)


def test_plan_timing_is_the_numpy_rounds():
    """Random timelines of overlapping moves (many slowed, some instantaneous, on a grid so
    that event times coincide): the same warped times, slowed_from, limit joints and end,
    to the bit, as the rounds on numpy arrays."""
    rng = np.random.default_rng(4)
    vmax, amax = np.full(3, 1.5), np.full(3, 4.0)
    slowed = 0
    for trial in range(300):
        spec = []
        for _ in range(int(rng.integers(1, 14))):
            t0 = float(np.round(rng.uniform(0.0, 3.0), 1 if trial % 2 else 6))
            t1 = t0 + float(np.round(rng.choice([0.0, rng.uniform(0.05, 1.5)]), 2))
            idx = np.sort(rng.choice(3, int(rng.integers(1, 4)), replace=False))
            spec.append((idx, t0, t1, rng.uniform(-2, 2, len(idx)), rng.uniform(-2, 2, len(idx))))
        end = max(t1 for _, _, t1, _, _ in spec) + float(rng.choice([0.0, 0.3]))
        a = [Move("g", i, t0, t1, q0, q1) for i, t0, t1, q0, q1 in spec]
        b = [Move("g", i, t0, t1, q0, q1) for i, t0, t1, q0, q1 in spec]
        warp, e = plan_timing(a, end, vmax, amax)
        e_ref, ref = _plan_reference(b, end, vmax, amax)
        assert e == e_ref
        slowed += any(x.slowed_from is not None for x in a)
        for x, y in zip(a, b):
            assert (x.w0, x.w1, x.slowed_from, x.limit_joint) == (y.w0, y.w1, y.slowed_from, y.limit_joint)
        ev, cum = ref
        assert [warp(t) for t in np.linspace(-0.2, end + 0.2, 23).tolist()] == [
            float(np.interp(t, ev, cum)) for t in np.linspace(-0.2, end + 0.2, 23).tolist()]
    assert slowed > 150  # the rounds were exercised


def test_ascending_is_the_pairwise_test():
    """_ascending(tl) == all(a <= b for consecutive a, b): sorted, unsorted, ties, -0.0,
    infinities and NaN anywhere."""
    rng = np.random.default_rng(6)
    pool = [0.0, -0.0, 1.0, 2.0, float("inf"), float("-inf"), float("nan"), 0.5]
    for trial in range(4000):
        n = int(rng.integers(0, 7))
        tl = [pool[int(i)] for i in rng.integers(0, len(pool), n)]
        if trial % 2:
            tl.sort(key=lambda x: (x != x, x))
        assert _ascending(tl) == all(a <= b for a, b in zip(tl, tl[1:])), tl
