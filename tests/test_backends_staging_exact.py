"""The staging search's shortcuts give the answers of the full search (paths.py).

`_MoveStager.fixed` decides each variant free or not at its first row with an excess and
measures the colliding ones' depth only when none is accepted; `via_search` measures a
candidate only as far as the round's elite can see it. Here both run beside the full
search they replace (the code as it was, kept below as the reference) on real staging
problems, every call of a compile: Pepper `think_d_low_l` (four colliding arm moves, each
freed by a fixed variant) and Romeo `sorry2` (crossed arms: no fixed variant is free, the
least deep and the via-point search decide)."""

from __future__ import annotations

import numpy as np
import pytest

from laban.backends import paths
from laban.backends.compile import compile_gesture
from laban.backends.motion import positions
from laban.backends.robots import get_robot


def _fixed_reference(stager: paths._MoveStager, k0: int):
    """`_MoveStager.fixed` before the shortcuts: every screen measured to its depth (bounded
    by the best so far), every retimed trial measured whole."""
    m, pc = stager.m, stager.st.pc
    best, accepted, n_free = None, None, 0
    overlay = paths._Overlay(stager.others, m.group, stager.st.q_start, paths.sample_times(m.w0, m.w1, stager.n))
    for name, stages in paths.STRATEGIES:
        sub = stager.variant(name, stages)
        if not sub:
            continue
        for x in sub:
            x.w0, x.w1 = stager.tl.warp(x.t0), stager.tl.warp(x.t1)
        rows = paths.sample_times(m.w0, m.w1, stager.n)
        Q = overlay(sub) if overlay.rows.tolist() == rows.tolist() else \
            positions(stager.others + sub, stager.st.q_start, rows)
        stop = best[0][1] if best and not pc.torque_active else np.inf
        e = pc.excess(Q, stager.mbase, m.group, stop=stop, first=k0).depth
        if e <= 0:
            trial = stager.retimed(name, sub)
            if trial.excess <= 0:
                if accepted is None or trial.timeline.end < accepted.timeline.end - 1e-9:
                    accepted = trial
                n_free += 1
                if trial.timeline.end <= stager.tl.end + 1e-9 or n_free >= paths.FREE_VARIANTS:
                    break
            stager.restore()
            continue
        r = stager.rank(Q, e)
        if best is None or paths._better(r, best[0]):
            best = (r, name, stages)
    return accepted, best


def _stages(sub):
    return [(x.group, x.idx.tolist(), x.t0, x.t1, x.q0.tolist(), x.q1.tolist(), x.w0, x.w1) for x in sub]


@pytest.fixture
def side_by_side(monkeypatch):
    """Every `fixed` and `via_search` call of a compile also made the old way, compared."""
    seen = {"fixed": 0, "accepted": 0, "least deep": 0, "via": 0}
    fixed, via = paths._MoveStager.fixed, paths.via_search

    def both_fixed(self, k0):
        ref_acc, ref_best = _fixed_reference(self, k0)
        ref = None if ref_acc is None else (ref_acc.name, ref_acc.timeline.end, ref_acc.excess, _stages(ref_acc.sub))
        self.restore()  # the current times, as the compile has them
        acc, best = fixed(self, k0)
        assert (None if acc is None else (acc.name, acc.timeline.end, acc.excess, _stages(acc.sub))) == ref
        if acc is None:
            assert (best is None) == (ref_best is None)
            if best is not None:
                assert (best[0], best[1]) == (ref_best[0], ref_best[1])
                seen["least deep"] += 1
        seen["fixed"] += 1
        seen["accepted"] += acc is not None
        return acc, best

    def both_via(m, others, pc, q_start, warp, mbase, n):
        with monkeypatch.context() as mp:  # each candidate measured as before: bounded by the best only
            mp.setattr(paths, "_via_score", lambda pc, rows, mbase, group, d, bound, top:
                       pc.excess(rows(), mbase, group, stop=bound).depth)
            ref = via(m, others, pc, q_start, warp, mbase, n)
        got = via(m, others, pc, q_start, warp, mbase, n)
        assert (got is None) == (ref is None)
        if got is not None:
            assert got[0] == ref[0] and _stages(got[1]) == _stages(ref[1])
        seen["via"] += 1
        return got

    monkeypatch.setattr(paths._MoveStager, "fixed", both_fixed)
    monkeypatch.setattr(paths, "via_search", both_via)
    return seen


def test_fixed_variants_decided_at_the_first_excess_accept_the_same(side_by_side):
    compile_gesture("think_d_low_l", get_robot("pepper"))
    assert side_by_side["fixed"] >= 4 and side_by_side["accepted"] == side_by_side["fixed"]


def test_least_deep_and_via_search_bounded_by_the_elite_are_the_same(side_by_side):
    compile_gesture("sorry2", get_robot("romeo"))
    assert side_by_side["least deep"] >= 1 and side_by_side["via"] >= 1
