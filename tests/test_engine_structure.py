"""Sentence structure (engine/structure.py), the tuning helpers (engine/tune.py) and the
labelled sets' form: every label justified by a rule of the labelling guide."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from laban.stdlib_gestures.engine import LexicalEngine, load_index
from laban.stdlib_gestures.engine.evaluate import parse_dataset, read_dataset
from laban.stdlib_gestures.engine.structure import clause
from laban.stdlib_gestures.engine.text import is_question_mark, words
from laban.stdlib_gestures.engine.tune import accuracy, bootstrap_ci, cross_validate, tune

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "engine"


def shape(sentence: str):
    c = clause(words(sentence), is_question_mark(sentence))
    return c.mood, c.person, c.negative


@pytest.mark.parametrize("sentence,mood,person,negative", [
    ("I lost my wallet.", "statement", "speaker", False),
    ("Well, we live near the station.", "statement", "speaker", False),
    ("My flight leaves at six.", "statement", "speaker", False),
    ("Let me write it down.", "statement", "speaker", False),
    ("You're late again.", "statement", "listener", False),
    ("You should see a doctor.", "statement", "listener", True),
    ("You can't park here.", "statement", "listener", True),
    ("Your taxi is waiting.", "statement", "listener", False),
    ("Sit down and be quiet.", "imperative", "listener", False),
    ("Wash your hands.", "imperative", "listener", False),
    ("Don't worry.", "imperative", "listener", True),
    ("Never mind.", "imperative", "listener", True),
    ("Don't do that!", "imperative", "listener", True),
    ("Close the window.", "imperative", "object", False),
    ("Please put it in the car.", "imperative", "object", False),
    ("Look at this photo.", "imperative", "this", False),
    ("It's on the table.", "statement", "object", False),
    ("The bus is late.", "statement", "object", False),
    ("There is a problem with the bill.", "statement", "object", False),
    ("There it is!", "statement", "there", False),
    ("Here is your key.", "statement", "here", False),
    ("This is my sister.", "statement", "this", False),
    ("Those seats are free.", "statement", "that", False),
    ("Let's go home.", "proposal", None, False),
    ("He was born in Ohio.", "statement", None, False),
    ("Where is the bank?", "question", None, False),
    ("Are you ready", "question", None, False),
])
def test_clause_shapes(sentence, mood, person, negative):
    assert shape(sentence) == (mood, person, negative)


def test_structure_explains_which_rule_decided():
    d = LexicalEngine(vector_fallback=False).decide("I left my keys at the restaurant.")
    assert d.concept == "me" and d.rule == "structure"
    assert any("names the topic" in r for r in d.reasons)  # 'restaurant' after 'the'
    assert d.reasons[-1].startswith("chose me") and "by rule structure" in d.reasons[-1]


def test_structure_off_is_the_previous_engine():
    old = LexicalEngine(vector_fallback=False, structure=False, topics=False, request_cues=False,
                        negation_long=10 ** 6)
    assert old.decide("The bus is late.").concept == "beat"
    assert old.decide("I lost my keys again.").rule == "deictic-first-word"


def test_tuning_is_scored_on_held_out_folds():
    index = load_index()
    text = "".join(f"{s},,{c}\n" for s, c in [
        ("I lost my keys.", "me"), ("Where is it?", "question"), ("Thanks!", "thanks"), ("Close the door.", "that"),
        ("I need a new phone.", "me"), ("Who is he?", "question"), ("Thank you.", "thanks"), ("Open the box.", "that"),
    ])
    ex = parse_dataset(text, index)
    grid = {"w_struct_me": (0.2, 0.7)}
    opts, best = tune(ex, index, None, grid=grid, passes=1, base=LexicalEngine(vector_fallback=False).options)
    assert opts.w_struct_me == 0.7 and best == 1.0  # 0.2 is below min_score: 'me' would be beat
    cv = cross_validate(ex, index, None, folds=2, grid=grid, base=opts, strict=False)
    assert len(cv.fold_accuracy) == 2 and cv.mean == pytest.approx(1.0)
    eng = LexicalEngine(vector_fallback=False)
    assert accuracy(eng, ex) == accuracy(eng, ex, strict=True) == 1.0


def test_bootstrap_interval():
    assert bootstrap_ci([True] * 50) == (1.0, 1.0)
    lo, hi = bootstrap_ci([True, False] * 100)
    assert lo < 0.5 < hi and hi - lo < 0.2


_RULE = re.compile(r"^(G(10|[1-9])\b|second reading)")


@pytest.mark.parametrize("name,minimum", [("dev.csv", 400), ("conversation.csv", 800)])
def test_every_label_is_justified_by_the_guide(name, minimum):
    ex = read_dataset(FIXTURES / name, load_index())
    assert len(ex) >= minimum
    for e in ex:
        assert len(e.why) == len(e.labels)
        for why in e.why:
            assert _RULE.match(why), (e.sentence, why)


def test_dev_set_is_independent_of_the_own_sets():
    index = load_index()
    dev = {e.sentence.lower() for e in read_dataset(FIXTURES / "dev.csv", index)}
    for other in ("conversation.csv", "holdout.csv"):
        assert not dev & {e.sentence.lower() for e in read_dataset(FIXTURES / other, index)}
