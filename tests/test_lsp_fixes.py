"""Quick fixes (laban.lsp.fixes): applying one removes its finding and leaves a score that
parses; findings without an obvious fix get none."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

from laban.lang.errors import LabanError
from laban.lang.lint import lint_source
from laban.lang.parser import parse
from laban.lsp.fixes import FIXABLE, apply_edits, fixes_for

SRC = (Path(__file__).parent / "fixtures" / "lsp" / "fixable.lab").read_text()


def _findings(text: str):
    try:
        return lint_source(text, "f.lab")
    except LabanError as e:
        return list(e.diagnostics)


def _cases():
    # the unknown direction is a syntax error that hides the rest: fix it first, on its own
    text = SRC.replace("foward", "forward")
    return [(SRC, d) for d in _findings(SRC)] + [(text, d) for d in _findings(text)]


@pytest.mark.parametrize("text,d", _cases(), ids=lambda x: getattr(x, "code", "src"))
def test_each_fix_removes_its_finding(text, d):
    fixes = fixes_for(d, text)
    if d.code not in FIXABLE:
        assert fixes == []
        return
    assert fixes, d
    for fix in fixes:
        out = apply_edits(text, fix.edits)
        parse(out, "f.lab")  # still a score
        before = Counter(x.code for x in _findings(text))
        after = Counter(x.code for x in _findings(out))
        assert after[d.code] == before[d.code] - 1, (fix.title, out)


def test_every_fixable_code_was_exercised():
    seen = {d.code for text, d in _cases() if fixes_for(d, text)}
    assert seen == set(FIXABLE)


def test_specific_results():
    d = next(x for x in _findings(SRC.replace("foward", "forward")) if x.code == "LAB-L008")
    titles = [f.title for f in fixes_for(d, SRC)]
    assert titles == ["Replace with 'place low' (arm down)", "Replace with 'place high' (arm up)"]
    d = next(x for x in _findings(SRC.replace("foward", "forward")) if x.code == "LAB-L009")
    assert "license \"MIT\"" in apply_edits(SRC, fixes_for(d, SRC)[0].edits)
