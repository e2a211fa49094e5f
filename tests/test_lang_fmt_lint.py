"""Golden files for the formatter and the linter, and formatter invariants."""

from __future__ import annotations

from pathlib import Path

import pytest

from laban.lang.errors import LabanError
from laban.lang.formatter import canonicalize, format_source
from laban.lang.lint import RULES, lint_source
from laban.lang.parser import parse

FIX = Path(__file__).parent / "fixtures" / "lang"
FMT_CASES = sorted(p.name[: -len(".in.lab")] for p in (FIX / "fmt").glob("*.in.lab"))


@pytest.mark.parametrize("name", FMT_CASES)
def test_fmt_golden(name):
    src = (FIX / "fmt" / f"{name}.in.lab").read_text()
    expected = (FIX / "fmt" / f"{name}.out.lab").read_text()
    out = format_source(src)
    assert out == expected
    assert format_source(out) == out  # idempotent
    assert parse(out) == canonicalize(parse(src))  # same AST (up to canonical order)


def test_fmt_keeps_every_comment():
    src = (FIX / "fmt" / "comments.in.lab").read_text()
    out = format_source(src)
    for line in src.splitlines():
        if "#" in line:
            assert line[line.index("#"):].strip() in out


def test_fmt_rejects_syntax_errors_with_location():
    with pytest.raises(LabanError) as e:
        format_source("score a { pose 5 { head: forward }", "bad.lab")
    assert "bad.lab:1:" in str(e.value)


def test_lint_golden():
    src = (FIX / "lint" / "rules.lab").read_text()
    got = sorted(f"{d.span.line}:{d.code}" for d in lint_source(src, "rules.lab", library=None) if d.severity.value != "note")
    expected = sorted((FIX / "lint" / "rules.expected").read_text().split())
    assert got == expected


def test_lint_has_at_least_ten_rules_with_unique_codes_and_rationale():
    codes = [r.code for r in RULES]
    assert len(codes) >= 10 and len(set(codes)) == len(codes)
    assert all(r.rationale and r.name for r in RULES)


def test_lint_select_and_ignore_and_suppression():
    src = (FIX / "lint" / "rules.lab").read_text()
    only = lint_source(src, "r.lab", library=None, select=["LAB-L001"])
    assert {d.code for d in only} == {"LAB-L001"}
    without = lint_source(src, "r.lab", library=None, ignore=["LAB-L0"])
    assert not any(d.code.startswith("LAB-L0") for d in without)
    suppressed = src.replace("pose 40 { left_arm: left middle, left_forearm: left middle }",
                             "pose 40 { left_arm: left middle, left_forearm: left middle }  # lint: ignore LAB-L001")
    assert not any(d.code == "LAB-L001" for d in lint_source(suppressed, "r.lab", library=None))


def test_is_canonical_is_equality_with_canonicalize():
    """formatter.is_canonical(doc) == (doc == canonicalize(doc)), on the library and on
    scores whose header, pose columns and staff columns are out of order."""
    from laban.lang.formatter import is_canonical
    from laban.stdlib_gestures import LIBRARY_DIR

    texts = [p.read_text() for p in sorted(LIBRARY_DIR.glob("*.lab"))[:10]]
    texts += [
        "score a { timing ms concept x pose 1 { head: left high } }",
        "score a { concept x pose 1 { left_arm: left high, head: left high } }",
        "score a { concept x repeat 2 { staff { left_arm: left high 1\n head: left high 1 } } }",
        "score a { pose 1 { head: left high } concept x }",
        "score a { concept x words \"y\" choose { pose 1 { head: left high, torso: turn 0 } } or { hold 1 } }",
    ]
    for text in texts:
        doc = parse(text)
        assert is_canonical(doc) == (doc == canonicalize(doc)), text
    assert not is_canonical(parse(texts[-4]))
