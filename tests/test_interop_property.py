"""Property tests: random IR -> JSON -> IR, for both formats."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from laban.compiler.ir import Score, Symbol, Turn
from laban.lang.directions import ALL_DIRECTIONS
from laban.lang.interop import export_json, import_json

LIMBS = ("head", "right_arm", "right_forearm", "left_arm", "left_forearm")
directions = st.sampled_from(ALL_DIRECTIONS)
turns = st.one_of(st.integers(-90, 90).map(lambda d: Turn(float(d))),
                  st.floats(-90, 90, allow_nan=False).map(lambda d: Turn(d + 0.0)))


@st.composite
def key_pose_scores(draw):
    """What the published formats hold: key poses shared by all columns, contiguous from 0."""
    n = draw(st.integers(0, 6))
    durs = draw(st.lists(st.integers(1, 3000), min_size=n, max_size=n))
    torso = draw(st.booleans())
    cols = LIMBS + (("torso",) if torso else ())
    initial = {c: draw(turns if c == "torso" else directions) for c in cols}
    if torso:
        initial["torso"] = Turn(draw(st.integers(1, 90)) * 1.0)  # non-zero: v1 keeps the torso
    columns: dict = {c: [] for c in cols}
    t = 0
    for d in durs:
        for c in cols:
            columns[c].append(Symbol(t, d, draw(turns if c == "torso" else directions)))
        t += d
    return Score("p", initial=initial, columns={c: tuple(v) for c, v in columns.items() if v})


@st.composite
def free_scores(draw):
    """Any valid flat score: columns with their own times, gaps, no start pose."""
    columns = {}
    for c in LIMBS + ("torso",):
        t = 0
        syms = []
        for _ in range(draw(st.integers(0, 3))):
            t += draw(st.integers(0, 400))
            d = draw(st.integers(1, 800))
            syms.append(Symbol(t, d, draw(turns if c == "torso" else directions)))
            t += d
        if syms:
            columns[c] = tuple(syms)
    initial = {c: draw(directions) for c in draw(st.sets(st.sampled_from(LIMBS)))}
    return Score("f", initial=initial, columns=columns)


@settings(max_examples=60, deadline=None)
@given(key_pose_scores(), st.sampled_from(["keyframes", "v1"]))
def test_key_pose_scores_roundtrip_exactly(score, fmt):
    again, warnings = import_json(export_json(score, fmt), name=score.name)
    assert warnings == []
    assert again == score


@settings(max_examples=60, deadline=None)
@given(free_scores(), st.sampled_from(["keyframes", "v1"]))
def test_free_scores_keep_every_arrival_and_stabilise(score, fmt):
    once, w1 = import_json(export_json(score, fmt), name=score.name)
    assert w1 == []
    # Every symbol still arrives at its value at its end time.
    for c, syms in score.columns.items():
        if c == "torso" and "torso" not in once.columns and all(s.value == Turn(0.0) for s in syms):
            continue  # an all-zero rotation is no rotation (v1 always writes one: 0 means none)
        ends = {s.end: s.value for s in once.columns.get(c, ())}
        for s in syms:
            assert ends.get(s.end) == s.value
    # After one export the score is a key-pose score: further round trips are exact.
    twice, w2 = import_json(export_json(once, fmt), name=score.name)
    assert w2 == [] and twice == once
