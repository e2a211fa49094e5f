"""Every Python package folder is listed in pyproject (the repo root is `laban`)."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_all_packages_listed():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {"laban"}
    for init in ROOT.rglob("__init__.py"):
        rel = init.parent.relative_to(ROOT)
        if rel.parts and rel.parts[0] in ("tests", "benchmarks", "docs", "build", ".ci") or any(p.startswith(".") for p in rel.parts):
            continue
        if rel.parts and not any(p.endswith(".egg-info") for p in rel.parts):
            found.add("laban." + ".".join(rel.parts))
    assert found <= listed, f"add to pyproject [tool.setuptools] packages: {sorted(found - listed)}"
