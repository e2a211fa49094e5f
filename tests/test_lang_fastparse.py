"""The fast LALR driver (lang/lalr.py, over lang/grammar_tables.py) builds exactly what the
builders make of lark's own parse, or steps aside; the tables are lark's, current."""

from __future__ import annotations

import dataclasses
import random

import pytest
from laban.lang import parser as P
from laban.stdlib_gestures import LIBRARY_DIR


def _same(a, b, path="doc") -> str | None:
    """None if equal, spans, tokens and comparison-excluded fields included; else where."""
    if type(a) is not type(b):
        return f"{path}: {type(a).__name__} != {type(b).__name__}"
    if dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            d = _same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
            if d:
                return d
        return None
    if isinstance(a, (list, tuple)):
        if len(a) != len(b):
            return f"{path}: length {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            d = _same(x, y, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if a == b else f"{path}: {a!r} != {b!r}"


def _both(text: str):
    """(the fast path's (document, comments) or None, lark's path's or its exception)."""
    fast = P._fast().parse(text, "t.lab")
    try:
        ref = P._parse_with_lark(text, "t.lab")
    except Exception as e:  # noqa: BLE001 - any failure of lark's own parse
        ref = e
    return fast, ref


_LIBRARY = sorted(LIBRARY_DIR.glob("*.lab"))

_CASES = [
    "",
    "# only a comment\n",
    'score a { concept hi\n words "x \\"y\\"", "z"  # c\n pose 500 { left_arm: left high, right_arm: hold } }',
    "score poser { pose 1/2 { torso: turn left 30 } hold 250 }",  # keyword prefixes in names
    "score a { variation jitter 10% amplitude 0.5 { pose 100 { head: place middle } } }",
    "score a { staff { left_arm: @100 left_forward low 200, right high 300, } }",
    "score a { choose { play b } or { use c } }\nscore b { pose 1 {} }",
    "score a { pose 500 { left_arm: lefthigh } }",  # glued words: lark splits them, the fast path steps aside
    "score a { pose 500 { left_arm: left high",  # unterminated
    "score a { pose 500 { left_arm: sideways high } }",
    "score a { pose -5 { } }",
    "score ä { }",
    "score a { pose 10 %{ } }",
]


@pytest.mark.parametrize("path", _LIBRARY[:12], ids=lambda p: p.name)
def test_library_files_parse_the_same(path):
    fast, ref = _both(path.read_text())
    assert fast is not None, "the fast path stepped aside on a library file"
    assert _same(fast, ref) is None


@pytest.mark.parametrize("text", _CASES)
def test_cases_parse_the_same_or_step_aside(text):
    fast, ref = _both(text)
    if fast is None:
        return  # lark decides (and raises the located error)
    assert not isinstance(ref, Exception), f"fast path accepted what lark rejects: {ref}"
    assert _same(fast, ref) is None


def test_glued_words_step_aside_and_valid_cases_do_not():
    assert P._fast().parse("score a { pose 500 { left_arm: lefthigh } }", "t.lab") is None
    assert P._fast().parse(_CASES[2], "t.lab") is not None


def test_mutated_library_text_never_disagrees():
    rng = random.Random(17)
    texts = [p.read_text() for p in _LIBRARY[:8]]
    for i in range(120):
        t = texts[i % len(texts)]
        k = rng.randrange(len(t))
        t = t[:k] + rng.choice(["", "{", "}", ":", ",", "@", "#", '"', "x", "1", "-", "%", ".", " ", "\n", "lefthigh",
                                "hold", "score"]) + t[k + rng.randrange(2):]
        fast, ref = _both(t)
        if fast is None:
            continue
        assert not isinstance(ref, Exception), f"fast path accepted what lark rejects ({ref}) in mutant {i}"
        assert _same(fast, ref) is None, f"mutant {i}"


def test_tables_are_current():
    """lang/grammar_tables.py is what lark's analysis of laban.lark gives now (regenerate:
    python -m laban.lang.parser --write-tables)."""
    from laban.lang import grammar_tables

    assert grammar_tables.GRAMMAR == P.GRAMMAR_PATH.read_text(encoding="utf-8"), "laban.lark changed: regenerate the tables"
    assert P.tables_source() == (P.GRAMMAR_PATH.with_name("grammar_tables.py").read_text(encoding="utf-8")), \
        "lang/grammar_tables.py is stale: python -m laban.lang.parser --write-tables"


def test_zero_denominator_is_a_located_error():
    with pytest.raises(P.LabanError) as e:
        P.parse("score a {\n  pose 1/0 { head: forward high } }", "z.lab")
    (d,) = e.value.diagnostics
    assert (d.code, d.span.line, d.span.col, d.span.end_col) == ("LAB-E014", 2, 8, 11)
