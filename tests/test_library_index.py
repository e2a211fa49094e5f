"""Curation: the concept index and the bundled .lab library agree.

Every gesture the index names exists in the library; every library gesture is in a
concept or is one of the idle themes / utilities the engine never picks; a gesture's own
``concept`` metadata is a concept that lists it; variants of a concept share one file.
(`laban fmt --check` / `laban lint` on the library: tests/test_stdlib_clean.py.)"""

from __future__ import annotations

import pytest

from laban.stdlib_gestures import library
from laban.stdlib_gestures.engine import check_gestures, load_index

NOT_CHOSEN = {"dummy", "test", "initialize", "relax_hand", "look_at", "away4"}  # utilities (away4: no movement), played by name


@pytest.fixture(scope="module")
def lib():
    lib = library()
    assert lib.names(), "the library's .lab files are part of the repository"
    return lib


@pytest.fixture(scope="module")
def index():
    return load_index()


def test_every_indexed_gesture_is_in_the_library(lib, index):
    assert check_gestures(index, lib.names()) == []


def test_every_library_gesture_is_indexed_or_a_theme(lib, index):
    stray = sorted(set(lib.names()) - index.gestures() - NOT_CHOSEN)
    assert all(name.startswith("theme_") for name in stray), stray


def test_gesture_concept_metadata_matches_the_index(lib, index):
    for name in sorted(index.gestures()):
        meta = lib.get(name, seed=None).meta
        if meta.concept is None:
            continue
        owner = index.resolve(meta.concept)
        assert name in index.concepts[owner].gestures, (name, meta.concept)


def test_variants_of_a_concept_share_a_file(lib, index):
    for c in index:
        own = [g for g in c.gestures if lib.get(g, seed=None).meta.concept in (c.name, None)]
        files = {lib.path(g).name for g in own}
        assert len(files) <= 1, (c.name, files)


def test_check_gestures_reports_missing_names(index):
    diags = check_gestures(index, ["hello"])
    assert diags and all(d.code == "ENG-E005" for d in diags)
    assert any("hello4" in d.message for d in diags)
