"""One cache folder for every cache laban keeps (laban.cachedir)."""

from __future__ import annotations

from pathlib import Path

import pytest

from laban.cachedir import cache_root


def _everyone() -> dict[str, Path]:
    """The folder each cache uses, as its own module computes it."""
    from laban.backends import pieces, seeds
    from laban.backends.runtime import compile_store
    from laban.stdlib_gestures.engine import vectors

    return {"vectors": vectors.cache_dir(), "seeds": seeds._cache_dir(),
            "pieces": pieces.pieces_cache_dir().parent, "compiled": compile_store.default_dir().parent}


@pytest.mark.parametrize("laban_dir,xdg,expected", [
    ("L", "X", "L"),           # LABAN_CACHE_DIR wins
    (None, "X", "X/laban"),    # else XDG's
    (None, None, "H/.cache/laban"),
    ("", "X", "X/laban"),      # an empty variable is not a folder
])
def test_every_cache_follows_one_rule(monkeypatch, tmp_path, laban_dir, xdg, expected):
    for name, value in (("LABAN_CACHE_DIR", laban_dir), ("XDG_CACHE_HOME", xdg)):
        if value is None:
            monkeypatch.delenv(name, raising=False)
        else:
            monkeypatch.setenv(name, str(tmp_path / value) if value else "")
    monkeypatch.setenv("HOME", str(tmp_path / "H"))
    want = tmp_path / expected
    assert cache_root() == want
    assert _everyone() == dict.fromkeys(_everyone(), want)


def test_the_language_server_cache_is_there_too(monkeypatch, tmp_path):
    pytest.importorskip("lsprotocol")
    from laban.lsp import codecache

    monkeypatch.setenv("LABAN_CACHE_DIR", str(tmp_path))
    path = codecache.cache_path()
    assert path is not None and path.parent == tmp_path
