"""motion.evaluate gives the same samples whatever the order of the query times."""

from __future__ import annotations

import numpy as np

from laban.backends.motion import Move, evaluate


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
