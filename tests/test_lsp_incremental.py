"""The language server's statement-level reparse lints exactly like a full parse."""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from laban.lang.errors import LabanError
from laban.lang.lint import lint_document
from laban.lang.parser import parse
from laban.lsp.analysis import analyze
from laban.lsp.incremental import reparse

ROOT = Path(__file__).resolve().parents[1]
WORDS = ["forward", "left", "right_forward", "place", "high", "low", "middle", "foward", "hold", "500", "30", "{", "}",
         ",", ":", "pose", "use hello", "play wave", "# lint: ignore LAB-L001", "repeat 2 {", "x", ""]


def _edit(line: str, r: random.Random) -> str:
    """A keystroke-sized change of one line: replace, insert or delete a word or a char."""
    k = r.randrange(4)
    if k == 0:
        ws = line.split(" ")
        ws[r.randrange(len(ws))] = r.choice(WORDS)
        return " ".join(ws)
    i = r.randrange(len(line) + 1)
    if k == 1:
        return line[:i] + r.choice(WORDS) + line[i:]
    if k == 2:
        return line[:i] + line[i + 1:]
    return line[:i] + r.choice("0123456789 ,:{}") + line[i:]


def _lint(doc):
    return [(d.code, d.message, d.span) for d in lint_document(doc)]


def _full(text: str):
    try:
        return _lint(parse(text, "t.lab"))
    except LabanError as e:
        return [(d.code, d.message, d.span) for d in e.diagnostics]


def _sources():
    import sys

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_lsp import score_200_lines

    lib = sorted((ROOT / "stdlib_gestures").glob("*.lab"))
    return [score_200_lines(1)] + [p.read_text() for p in lib[::9]] + [(ROOT / "tests/fixtures/lsp/lint.lab").read_text()]


@pytest.mark.parametrize("seed", range(3))
def test_random_edits_lint_like_a_full_parse(seed):
    r = random.Random(seed)
    used = 0
    for text in _sources():
        old = parse(text, "t.lab")
        lines = text.splitlines(keepends=True)
        for _ in range(20):
            i = r.randrange(len(lines))
            new_lines = list(lines)
            new_lines[i] = _edit(lines[i].rstrip("\n"), r) + "\n"
            new = "".join(new_lines)
            doc = reparse(old, text, new, "t.lab")
            if doc is None:
                continue
            used += 1
            assert _lint(doc) == _full(new), (i, lines[i], new_lines[i])
    assert used > 30  # the incremental path was taken, not only the fallback


def test_analysis_with_previous_equals_fresh_analysis():
    text = (ROOT / "tests/fixtures/lsp/lint.lab").read_text()
    first = analyze(text, "t.lab")
    edited = text.replace("right_arm: right high", "right_arm: right_backward low")
    again = analyze(edited, "t.lab", previous=first)
    assert [(d.code, d.span) for d in again.diagnostics] == [(d.code, d.span) for d in analyze(edited, "t.lab").diagnostics]


def test_what_is_not_certain_falls_back():
    text = "score s {\n  timing ms\n  pose 500 { head: left middle }\n}\n"
    old = parse(text, "t.lab")
    assert reparse(old, text, text.replace("}\n}", "}\n\n}"), "t.lab") is None  # a line added
    assert reparse(old, text, text.replace("score s {", "score t {"), "t.lab") is None  # the score's header
    assert reparse(old, text, text.replace("left middle", "left mid"), "t.lab") is None  # fragment does not parse
    doc = reparse(old, text, text.replace("left middle", "right high"), "t.lab")
    assert doc is not None and str(doc.scores[0].items[1].assigns[0].symbol.direction) == "right high"
