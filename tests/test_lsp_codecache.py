"""The start-up cache of attrs-generated code for lsprotocol (laban.lsp.codecache):
a first start fills it, a second takes every code object from it, a corrupt file is
ignored, and the types built from cached code behave as the plain import's."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("lsprotocol")

_PROBE = """
import json, sys
from laban.lsp import codecache
T = codecache.import_lsprotocol_types()
r = T.Range(T.Position(1, 2), T.Position(3, 4))
h = T.Hover(contents="x", range=r)
print(json.dumps({"hits": codecache.stats["hits"], "misses": codecache.stats["misses"],
                  "path": str(codecache.cache_path()), "repr": repr(h),
                  "eq": r == T.Range(T.Position(1, 2), T.Position(3, 4)),
                  "ne": r != T.Range(T.Position(1, 2), T.Position(3, 5))}))
"""


def _probe(cache_home: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "LABAN_CACHE_DIR"}  # it would win over XDG's
    env["XDG_CACHE_HOME"] = str(cache_home)
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_first_start_fills_the_cache_and_the_second_uses_only_it(tmp_path):
    first = _probe(tmp_path)
    assert first["misses"] > 400 and first["hits"] == 0  # ~550 classes, each compiled once
    path = Path(first["path"])
    assert path.is_file() and path.parent.parent == tmp_path
    second = _probe(tmp_path)
    assert second["misses"] == 0 and second["hits"] == first["misses"]
    assert second["repr"] == first["repr"] == "Hover(contents='x', range=1:2-3:4)"
    assert second["eq"] and second["ne"]


def test_a_corrupt_cache_file_is_ignored_and_rewritten(tmp_path):
    path = Path(_probe(tmp_path)["path"])
    path.write_bytes(b"laban-attrs-code-1\n" + b"\x00garbage" * 10)
    again = _probe(tmp_path)
    assert again["hits"] == 0 and again["misses"] > 400 and again["eq"]
    assert _probe(tmp_path)["misses"] == 0  # rewritten whole


def test_an_unwritable_cache_directory_only_costs_speed(tmp_path):
    blocker = tmp_path / "file-not-dir"
    blocker.write_text("x")
    r = _probe(blocker)  # XDG_CACHE_HOME is a file: nothing can be stored
    assert r["misses"] > 400 and r["eq"]
