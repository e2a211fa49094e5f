"""Property: random valid IR -> .lab text -> parse -> the same IR; and formatting the
emitted text is a fixed point."""

from __future__ import annotations

from fractions import Fraction

from hypothesis import given, settings
from hypothesis import strategies as st

from laban.compiler import ir
from laban.compiler.emit import score_to_lab
from laban.compiler.pipeline import score_from_source
from laban.lang.directions import ALL_DIRECTIONS
from laban.lang.formatter import format_source

names = st.from_regex(r"[a-z][a-z0-9_]{0,10}", fullmatch=True)
text = st.text(st.characters(codec="utf-8", exclude_categories=("Cs", "Cc")), max_size=20)
directions = st.sampled_from(ALL_DIRECTIONS)
turns = st.floats(min_value=-180, max_value=180, allow_nan=False).map(lambda d: ir.Turn(float(round(d, 3))))


@st.composite
def columns(draw, unit):
    out = {}
    for col in draw(st.sets(st.sampled_from(ir.COLUMNS), min_size=1)):
        t = 0 if unit == "ms" else Fraction(0)
        syms = []
        for _ in range(draw(st.integers(1, 5))):
            if unit == "ms":
                gap, dur = draw(st.integers(0, 300)), draw(st.integers(1, 2000))
            else:
                gap = Fraction(draw(st.integers(0, 4)), draw(st.sampled_from([1, 2, 3, 4, 8])))
                dur = Fraction(draw(st.integers(1, 8)), draw(st.sampled_from([1, 2, 3, 4, 8])))
            t += gap
            value = draw(turns) if col == "torso" else draw(directions)
            syms.append(ir.Symbol(t, dur, value))
            t += dur
        out[col] = tuple(syms)
    return out


@st.composite
def scores(draw):
    unit = draw(st.sampled_from(["ms", "beats"]))
    timing = ir.Timing("ms") if unit == "ms" else ir.Timing("beats", Fraction(draw(st.integers(30, 240))))
    meta = ir.Meta(
        concept=draw(st.one_of(st.none(), names)),
        words=tuple(draw(st.lists(text.filter(bool), max_size=3))),
        source=draw(st.one_of(st.none(), text)),
        license=draw(st.one_of(st.none(), st.just("MIT"))),
        author=draw(st.one_of(st.none(), text)),
    )
    initial = {c: (draw(turns) if c == "torso" else draw(directions))
               for c in draw(st.sets(st.sampled_from(ir.COLUMNS), max_size=3))}
    return ir.Score(draw(names), meta, timing, initial, draw(columns(unit)))


@settings(max_examples=150, deadline=None)
@given(scores())
def test_ir_format_parse_roundtrip(score):
    text = score_to_lab(score)
    back = score_from_source(text, "gen.lab", seed=None, library=None)
    assert back == score
    assert format_source(text) == text
