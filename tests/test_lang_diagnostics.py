"""Golden table of malformed inputs -> diagnostics (code, position, message)."""

from __future__ import annotations

from pathlib import Path

import pytest

from laban.compiler.pipeline import check_document
from laban.lang.errors import LabanError, render
from laban.lang.parser import parse

TABLE = Path(__file__).parent / "fixtures" / "lang" / "malformed.txt"


def _cases() -> list[tuple[str, str, list[str]]]:
    cases, name, buf, expect, mode = [], None, [], [], None
    for line in TABLE.read_text().splitlines():
        if line.startswith("=== "):
            if name:
                cases.append((name, "\n".join(buf) + "\n", expect))
            name, buf, expect, mode = line[4:].strip(), [], [], "input"
        elif line == "--- expect":
            mode = "expect"
        elif mode == "input":
            buf.append(line)
        elif mode == "expect" and line.strip():
            expect.append(line)
    if name:
        cases.append((name, "\n".join(buf) + "\n", expect))
    return cases


def diagnostics_for(text: str) -> list[str]:
    try:
        doc = parse(text, "case.lab")
    except LabanError as e:
        return [render(d).splitlines()[0] for d in e.diagnostics]
    return [render(d).splitlines()[0] for d in check_document(doc, library=None) if d.severity.value != "note"]


CASES = _cases()


def test_table_is_large_enough():
    assert len(CASES) >= 25


@pytest.mark.parametrize("name,text,expected", CASES, ids=[c[0] for c in CASES])
def test_malformed_input(name, text, expected):
    got = diagnostics_for(text)
    assert got, f"{name}: no diagnostic for malformed input"
    assert all("case.lab:" in g for g in got if "no score" not in g)
    assert got == expected


def golden_files() -> dict:
    """The golden table as it would be written now (tests/update_goldens.py writes it)."""
    out = ["# Golden table of malformed inputs: each case is \"=== name\", the input, then",
           "# \"--- expect\" and the first line of each expected diagnostic (file is case.lab).",
           "# Regenerate with `python tests/update_goldens.py` after checking the new messages by eye."]
    for name, text, _ in CASES:
        out.append(f"=== {name}")
        out.extend(text.rstrip("\n").splitlines())
        out.append("--- expect")
        out.extend(diagnostics_for(text))
    return {TABLE: "\n".join(out) + "\n"}
