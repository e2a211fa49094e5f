"""The bundled library formats, lints and builds cleanly, and holds every published score."""

from __future__ import annotations

from pathlib import Path

import pytest

from laban.cli import main
from laban.lang.interop import score_name
from laban.stdlib_gestures import LIBRARY_DIR, library

PUBLISHED = Path(__file__).resolve().parents[2] / "shared" / "reference" / "labanotation-suite" / "gesture-library"


def test_fmt_check_and_lint_pass_on_library(capsys):
    assert main(["fmt", "--check", str(LIBRARY_DIR)]) == 0
    assert main(["lint", str(LIBRARY_DIR)]) == 0


def test_every_score_builds_with_attribution():
    lib = library()
    assert len(lib.names()) >= 92
    for name in lib.names():
        s = lib.get(name, seed=None)
        assert s.meta.source and s.meta.license == "MIT", name


@pytest.mark.skipif(not PUBLISHED.exists(), reason="../shared reference data not present")
def test_every_published_score_is_in_the_library():
    names = set(library().names())
    missing = [p.name for p in PUBLISHED.glob("*.json") if score_name(p.stem) not in names]
    assert not missing
