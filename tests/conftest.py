"""Fixtures shared by test modules."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import pytest


@pytest.fixture(scope="session")
def shared_pieces(tmp_path_factory) -> Callable[[Path], None]:
    """Link a test's cache folder (its ``LABAN_CACHE_DIR``) to one convex-decomposition
    cache (``backends.pieces``) for the whole session: ``shared_pieces(cache)``. The
    entries are keyed by the placed meshes and the algorithm's version, so a test that
    decomposes a model another test decomposed reads the same pieces instead of spending
    10-20 s on them again; the test's other caches (seed tables, compiles) stay its own."""
    shared = tmp_path_factory.mktemp("pieces")

    def link(cache: Path) -> None:
        cache.mkdir(parents=True, exist_ok=True)
        (cache / "pieces").symlink_to(shared, target_is_directory=True)

    return link
