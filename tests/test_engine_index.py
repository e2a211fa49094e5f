"""The concept index: the bundled concepts.toml, label aliases, validation diagnostics,
and coverage of both published word tables."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from laban.lang.errors import LabanError
from laban.stdlib_gestures.engine import load_index, parse_index
from laban.stdlib_gestures.engine.text import normalize

REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference" / "labanotation-suite"

DEICTIC = ["me", "you", "this", "that", "here", "there"]
EXPRESSIVE = [
    "away", "bad", "big", "come", "confuse", "contrast", "disgust", "drink", "go", "good", "goodbye",
    "happy", "hello", "hungry", "interesting", "laugh", "lets_go", "many", "nice", "nod", "surprise",
    "panic", "please", "question", "quit", "say", "shake_head", "sleepy", "small", "sorry", "thanks",
    "tired", "weather", "think", "catch", "help", "dance", "robot",
]

# label -> concept: the spellings of published sentence->concept datasets
ALIASES = {
    "deictic_me": "me", "deictic_you": "you", "deictic_this": "this", "deictic_that": "that",
    "deictic_here": "here", "deictic_there": "there", "shake_head": "shake_head", "nod": "nod",
    "dont_like": "disgust", "open_two_arms": "surprise", "laugh_head": "laugh", "lets_go": "lets_go",
    "thanks": "thanks", "contrast": "contrast", "ok": "nod", "yes": "nod", "no": "shake_head",
    "hate": "disgust", "or": "contrast", "thank": "thanks", "Lets Go": "lets_go", "Deictic-Me": "me",
    "beat": "beat", "shakehead": "shake_head", "surprised": "surprise",
}


@pytest.fixture(scope="module")
def index():
    return load_index()


def test_every_published_concept_is_indexed(index):
    kinds = {c.name: c.kind for c in index}
    for name in DEICTIC:
        assert kinds[name] == "deictic"
    for name in EXPRESSIVE:
        assert kinds[name] == "expressive", name
    assert index.beat.name == "beat"
    assert len(index) == len(DEICTIC) + len(EXPRESSIVE) + 1


@pytest.mark.parametrize("label,concept", sorted(ALIASES.items()))
def test_label_aliases_resolve(index, label, concept):
    assert index.resolve(label) == concept


def test_unknown_label_lists_close_names(index):
    with pytest.raises(LabanError) as e:
        index.resolve("deictic_mee")
    d = e.value.diagnostics[0]
    assert d.code == "ENG-E010"
    assert "deictic_me" in d.hint


def test_every_concept_has_gestures_and_words(index):
    for c in index:
        assert c.gestures, c.name
        if c.kind != "beat":
            assert c.words or c.phrases, c.name
        assert c.paper_words, c.name


def test_phrases_are_normalised(index):
    assert ("let", "us", "go") in index["lets_go"].phrases
    assert ("go", "ahead") in index["please"].phrases
    assert ("lie", "down") in index["tired"].phrases
    assert ("take", "care") in index["please"].phrases
    assert ("would", "you") in index["please"].openers
    assert ("can", "not") in index["shake_head"].compounds  # "cannot" is two words after normalising


BAD = [
    ("version = 1\n[concept.a\n", "ENG-E001", 2),
    ('[concept.hi]\nkind = "expressive"\ngestures = ["hello"]\nwordz = ["hi"]\n[concept.beat]\nkind = "beat"\ngestures = ["beat"]\n', "ENG-E002", 4),
    ('[concept.hi]\nkind = "fancy"\ngestures = ["hello"]\n[concept.beat]\nkind = "beat"\ngestures = ["beat"]\n', "ENG-E003", 2),
    ('[concept.hi]\nkind = "expressive"\ngestures = []\n[concept.beat]\nkind = "beat"\ngestures = ["beat"]\n', "ENG-E003", 3),
    ('[concept.hi]\nkind = "expressive"\ngestures = ["hello"]\nwords = ["hi", 3]\n[concept.beat]\nkind = "beat"\ngestures = ["beat"]\n', "ENG-E003", 4),
    ('[concept.hi]\nkind = "expressive"\ngestures = ["hello"]\nphrases = ["hi"]\n[concept.beat]\nkind = "beat"\ngestures = ["beat"]\n', "ENG-E003", 4),
    ('[concept.hi]\nkind = "expressive"\ngestures = ["Hello There"]\n[concept.beat]\nkind = "beat"\ngestures = ["beat"]\n', "ENG-E003", 3),
    ('[concept.hi]\nkind = "expressive"\ngestures = ["hello"]\naliases = ["x"]\n[concept.yo]\nkind = "expressive"\ngestures = ["hello"]\naliases = ["x"]\n[concept.beat]\nkind = "beat"\ngestures = ["beat"]\n', "ENG-E004", 8),
    ('[concept.hi]\nkind = "expressive"\ngestures = ["hello"]\n', "ENG-E006", None),
    ('extra = 1\n[concept.beat]\nkind = "beat"\ngestures = ["beat"]\n', "ENG-E002", None),
]


@pytest.mark.parametrize("text,code,line", BAD)
def test_invalid_index_diagnostics(text, code, line):
    with pytest.raises(LabanError) as e:
        parse_index(text, "bad.toml")
    codes = [d.code for d in e.value.diagnostics]
    assert code in codes
    d = next(d for d in e.value.diagnostics if d.code == code)
    if line is not None:
        assert d.span is not None and d.span.file == "bad.toml" and d.span.line == line
    assert "Traceback" not in str(e.value)


def test_missing_index_file_is_a_clear_error(tmp_path):
    with pytest.raises(LabanError) as e:
        load_index(tmp_path / "nope.toml")
    assert "cannot read concept index" in str(e.value)


# ---------------------------------------------------------------- the published tables
_TABLE_TO_CONCEPT = {"or": "contrast", "yes": "nod", "ok": "nod", "no": "shake_head", "thank": "thanks",
                     "hate": "disgust", "lets": "lets_go"}
_PAIRS_TO_CONCEPT = {"disgust": "disgust", "lets go": "lets_go", "shakehead": "shake_head"}


def _vocabulary(c) -> set[tuple[str, ...]]:
    out = {(w,) for w in c.words + c.weak}
    out |= set(c.phrases) | set(c.weak_phrases) | set(c.openers) | set(c.compounds)
    out |= {tuple(normalize(w).split()) for w in c.paper_words}
    return out


@pytest.mark.skipif(not REFERENCE.is_dir(), reason="../shared/reference not present")
def test_concept_table_is_reproduced_verbatim(index):
    for line in (REFERENCE / "concept-table.txt").read_text().splitlines():
        if not line.strip():
            continue
        name, gestures, words = line.split(":")
        concept = index[_TABLE_TO_CONCEPT.get(name, name)]
        for w in words.split("|"):
            assert w in concept.paper_words, (name, w)
        for g in gestures.split("|"):
            assert g.lower().replace(" ", "_") in concept.gestures, (name, g)


@pytest.mark.skipif(not REFERENCE.is_dir(), reason="../shared/reference not present")
def test_concept_pairs_words_are_merged(index):
    rows = re.findall(r"^\| ([^|]+?) \| ([^|]+?) \| ([^|]+?) \|$", (REFERENCE / "concept-pairs.md").read_text(), re.M)
    seen = 0
    for name, words, _ in rows:
        name = name.strip()
        if name in ("concept name", "name", "-------") or name.startswith("-"):
            continue
        if name == "beat":
            continue
        concept = index[_PAIRS_TO_CONCEPT.get(name, name)]
        vocab = _vocabulary(concept)
        for w in words.split(","):
            norm = tuple(normalize(w).split())
            assert norm in vocab, (name, w)
        seen += 1
    assert seen == 39  # 6 deictic + 33 expressive
