"""The docstring examples of the package run, and pass.

Every module of the package whose source has a ``>>>`` example is imported as
``laban.…`` and its examples run with doctest (``# doctest: +SKIP`` marks the ones that
need a robot service or a long run). This is ``--doctest-modules`` on the packages, done
from a test so that ``python -m pytest`` (the README's command) runs it and the modules
are imported under their real package name whatever the checkout's folder is called."""

from __future__ import annotations

import doctest
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SKIP_DIRS = {"tests", "benchmarks", "docs", ".git"}


def _modules_with_examples() -> list[str]:
    out = []
    for p in sorted(ROOT.rglob("*.py")):
        rel = p.relative_to(ROOT)
        # .venv (CI makes it inside the checkout), .git, build/: not the package
        if SKIP_DIRS & set(rel.parts) or any(x.startswith(".") or x == "build" for x in rel.parts[:-1]) \
                or ">>> " not in p.read_text(encoding="utf-8"):
            continue
        parts = ["laban", *rel.with_suffix("").parts]
        out.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return out


MODULES = _modules_with_examples()


def test_the_examples_are_found():
    assert len(MODULES) >= 8, MODULES


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    finder = doctest.DocTestFinder()
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    tests = [t for t in finder.find(mod, name) if t.examples]
    assert tests, f"{name} has '>>> ' in its source but no example doctest can find"
    for t in tests:
        runner.run(t)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed (see the output above)"
