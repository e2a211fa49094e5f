"""Golden files for the front end: .lab -> flat IR dump (seed 0)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from laban.compiler.dump import dump_score
from laban.compiler.pipeline import score_from_source

DIR = Path(__file__).parent / "fixtures" / "lang" / "ir"
CASES = sorted(p.stem for p in DIR.glob("*.lab"))


@pytest.mark.parametrize("name", CASES)
def test_ir_golden(name):
    text = (DIR / f"{name}.lab").read_text()
    got = dump_score(score_from_source(text, f"{name}.lab", seed=0, library=None))
    expected_path = DIR / f"{name}.ir.txt"
    if os.environ.get("LABAN_UPDATE_GOLDEN") or not expected_path.exists():
        expected_path.write_text(got)
    assert got == expected_path.read_text()


def test_use_finds_library_gestures():
    s = score_from_source("score mine {\n  use hello\n  pose 500 { head: left high }\n}\n", "mine.lab")
    assert s.columns["left_arm"] and s.columns["head"][-1].start == s.duration - 500
