"""Every ```lab example in docs/language.md parses (fragments inside a score)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from laban.compiler.pipeline import score_from_source

DOC = Path(__file__).resolve().parents[1] / "docs" / "language.md"
BLOCKS = re.findall(r"```lab\n(.*?)```", DOC.read_text(), re.S)


def test_docs_have_examples():
    assert len(BLOCKS) >= 5


@pytest.mark.parametrize("i", range(len(BLOCKS)))
def test_example_builds(i):
    text = BLOCKS[i]
    if not text.lstrip().startswith(("score", "#")) or "score " not in text:
        phrases = ""
        if "play wave" in text and "phrase wave" not in text:
            phrases = "phrase wave { pose 400 { right_arm: right high } }\n"
        text = f"score doc {{\n{phrases}{text}\n}}\n"
    score_from_source(text, f"language.md#{i}")
