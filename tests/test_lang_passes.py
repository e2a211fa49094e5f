"""The IR passes: timing, repeat, mirror, variation, references, retime, key poses."""

from __future__ import annotations

from fractions import Fraction

import pytest

from laban.compiler.ir import Turn, key_poses
from laban.compiler.passes.retime import retime
from laban.compiler.passes.timing import to_seconds
from laban.compiler.pipeline import score_from_source
from laban.lang.directions import Direction
from laban.lang.errors import LabanError

D = Direction.parse

WAVE = """
score wave {
  timing ms
  start { right_arm: place low }
  phrase up { pose 400 { right_arm: right high, right_forearm: right high } }
  phrase down { pose 600 { right_arm: place low } }
  repeat 2 { play up play down }
  mirror { play up }
  staff { torso: turn left 30 500 }
}
"""


def build(src, **kw):
    kw.setdefault("library", None)
    return score_from_source(src, "t.lab", **kw)


def test_exact_times_and_repeat():
    s = build(WAVE)
    arm = s.columns["right_arm"]
    assert [(x.start, x.duration) for x in arm] == [(0, 400), (400, 600), (1000, 400), (1400, 600)]
    assert all(isinstance(x.start, int) for x in arm)
    assert s.initial == {"right_arm": D("place low")}


def test_mirror_swaps_sides_and_reflects():
    s = build(WAVE)
    left = s.columns["left_arm"]
    assert [(x.start, x.value) for x in left] == [(2000, D("left high"))]
    assert s.columns["left_forearm"][0].value == D("left high")


def test_turn_and_staff():
    s = build(WAVE)
    assert s.columns["torso"][0].value == Turn(30.0)
    assert build("score m { mirror { pose 100 { torso: turn left 30 } } }").columns["torso"][0].value == Turn(-30.0)


def test_beats_are_fractions_and_timing_pass_converts():
    s = build("score b { timing beats 120\n pose 1/2 { head: left high } pose 3/2 { head: right high } }")
    assert s.columns["head"][1].start == Fraction(1, 2)
    ts = to_seconds(s)
    assert ts.columns["head"][1].start == pytest.approx(0.25)
    assert ts.duration == pytest.approx(1.0)


SRC_VAR = """
score v {
  phrase p { pose 500 { right_arm: forward middle } pose 500 { right_arm: right middle } }
  repeat 3 { variation jitter 20% amplitude 1 { play p } }
  choose { pose 300 { head: left high } } or { pose 300 { head: right high } } or { pose 300 { head: forward low } }
}
"""


def test_variation_is_deterministic_and_bounded():
    a, b = build(SRC_VAR, seed=7), build(SRC_VAR, seed=7)
    assert a == b
    for sym in a.columns["right_arm"]:
        assert 400 <= sym.duration <= 600
        assert sym.value in {D("forward middle"), D("right middle")} | set(D("forward middle").neighbours()) | set(D("right middle").neighbours())
    seeds = {tuple((s.duration, s.value) for s in build(SRC_VAR, seed=k).columns["right_arm"]) for k in range(8)}
    assert len(seeds) > 4  # different seeds give different performances
    reps = [tuple(x.duration for x in a.columns["right_arm"][i:i + 2]) for i in (0, 2, 4)]
    assert len(set(reps)) > 1  # repetitions within one performance differ
    heads = {build(SRC_VAR, seed=k).columns["head"][0].value for k in range(12)}
    assert len(heads) >= 2


def test_seed_none_is_the_score_as_written():
    s = build(SRC_VAR, seed=None)
    assert [x.duration for x in s.columns["right_arm"]] == [500] * 6
    assert s.columns["head"][0].value == D("left high")


def test_use_resolves_other_scores_and_converts_units():
    src = "score a { timing ms\n use b pose 100 { head: left high } }\nscore b { timing beats 60\n pose 1 { head: right high } }"
    s = build(src)
    assert [(x.start, x.duration) for x in s.columns["head"]] == [(0, 1000), (1000, 100)]


@pytest.mark.parametrize("src,code", [
    ("score a { play nope }", "LAB-E110"),
    ("score a { use nope }", "LAB-E110"),
    ("score a { phrase p { play p } play p }", "LAB-E111"),
    ("score a { staff { head: left high 500, @100 right high 100 } }", "LAB-E120"),
])
def test_reference_and_overlap_errors(src, code):
    with pytest.raises(LabanError) as e:
        build(src)
    assert code in {d.code for d in e.value.diagnostics}


def test_retime_ms_and_beats():
    s = build(WAVE)
    r = retime(s, 1.2)
    assert r.timing.to_seconds(r.duration) == pytest.approx(1.2, abs=0.002)
    for syms in r.columns.values():
        for x, y in zip(syms, syms[1:]):
            assert y.start >= x.end
    b = build("score b { timing beats 120\n pose 2 { head: left high } }")
    rb = retime(b, 2.0)
    assert rb.timing.tempo_bpm == 60 and rb.columns == b.columns


def test_key_poses_interpolate_in_progress_segments():
    s = build("score k { start { head: forward middle, right_arm: place low }\n staff { head: left middle 1000\n right_arm: forward middle 500 } }")
    kps = key_poses(to_seconds(s))
    assert [k.time for k in kps] == [0.0, 0.5, 1.0]
    mid = kps[1].targets["head"]
    assert not mid.arriving
    assert mid.vector[0] == pytest.approx(mid.vector[1], abs=1e-9)  # halfway from forward to left
    assert kps[1].targets["right_arm"].arriving
