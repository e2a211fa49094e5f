"""Golden files for the front end: .lab -> flat IR dump (seed 0)."""

from __future__ import annotations

from pathlib import Path

import pytest

from laban.compiler.dump import dump_score
from laban.compiler.pipeline import score_from_source

DIR = Path(__file__).parent / "fixtures" / "lang" / "ir"
CASES = sorted(p.stem for p in DIR.glob("*.lab"))


def _dump(name: str) -> str:
    text = (DIR / f"{name}.lab").read_text()
    return dump_score(score_from_source(text, f"{name}.lab", seed=0, library=None))


def golden_files() -> dict[Path, str]:
    """Every golden file of this module and its content now (tests/update_goldens.py writes them)."""
    return {DIR / f"{name}.ir.txt": _dump(name) for name in CASES}


def test_there_are_cases():
    assert len(CASES) >= 3, CASES  # an empty glob would pass every golden vacuously


@pytest.mark.parametrize("name", CASES)
def test_ir_golden(name):
    expected_path = DIR / f"{name}.ir.txt"
    assert expected_path.exists(), f"missing golden {expected_path.name}: write it with `python tests/update_goldens.py`"
    assert _dump(name) == expected_path.read_text()


def test_use_finds_library_gestures():
    s = score_from_source("score mine {\n  use hello\n  pose 500 { head: left high }\n}\n", "mine.lab")
    assert s.columns["left_arm"] and s.columns["head"][-1].start == s.duration - 500
