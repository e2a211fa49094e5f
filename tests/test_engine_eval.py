"""`sentence,,concept` datasets and the evaluation metrics; the project's labelled set."""

from __future__ import annotations

from pathlib import Path

import pytest

from laban.lang.errors import LabanError
from laban.stdlib_gestures.engine import LexicalEngine, PaperEngine, get_engine, load_index
from laban.stdlib_gestures.engine.evaluate import evaluate, parse_dataset, read_dataset

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "engine"
OWN_SET = FIXTURES / "conversation.csv"


@pytest.fixture(scope="module")
def index():
    return load_index()


@pytest.fixture(scope="module")
def engine(index):
    e = get_engine("default", index=index)
    e.warm()
    return e


def test_parse_merges_labels_and_resolves_aliases(index):
    text = 'sentence,,concept\nHello, how are you?,,hello\nHello, how are you?,,question\n\n# a comment\n"Say ""hi"",,ok",,deictic_me\nNo.,,shake_head\n'
    ex = parse_dataset(text, index, "d.csv")
    assert [(e.sentence, e.labels) for e in ex] == [
        ("Hello, how are you?", ["hello", "question"]),
        ('Say "hi",,ok', ["me"]),
        ("No.", ["shake_head"]),
    ]


@pytest.mark.parametrize("text,code,line,col", [
    ("Hello,,hello\nno separator here\n", "ENG-E011", 2, 1),
    ("Hello,,hello\nHi,,helo\n", "ENG-E010", 2, 5),
    ("Hi,,\n", "ENG-E011", 1, 1),
    ("", "ENG-E011", None, None),
])
def test_bad_datasets_point_at_the_line(index, text, code, line, col):
    with pytest.raises(LabanError) as e:
        parse_dataset(text, index, "d.csv")
    d = e.value.diagnostics[0]
    assert d.code == code
    if line is not None:
        assert (d.span.file, d.span.line, d.span.col) == ("d.csv", line, col)


def test_metrics_on_a_small_set(index):
    ex = parse_dataset("Thanks!,,thanks\nHello!,,hello\nHello!,,beat\nHe was born in Ohio.,,beat\nWhere is it?,,beat\n",
                       index)
    r = evaluate(LexicalEngine(index=index, vector_fallback=False), ex, seeds=2)
    assert r.n_sentences == 4
    assert r.accuracy_deterministic == pytest.approx(3 / 4)  # "Where is it?" -> question
    assert r.majority_concept == "beat" and r.majority_baseline == pytest.approx(3 / 4)
    assert r.per_concept["question"] == {"precision": 0.0, "recall": None, "support": 0, "predicted": 1}
    assert r.per_concept["thanks"]["precision"] == 1.0 and r.per_concept["thanks"]["recall"] == 1.0
    assert r.confusions == [("beat", "question", 1)]
    assert set(r.to_json()) == {"accuracy_deterministic", "accuracy_random_mean", "majority_baseline",
                                "n_sentences", "per_concept"}


def test_own_set_is_large_and_covers_every_concept(index):
    ex = read_dataset(OWN_SET, index)
    assert len(ex) >= 150
    labelled = {c for e in ex for c in e.labels}
    assert labelled == set(index.names())


def test_default_engine_beats_the_paper_engine_on_the_own_set(index, engine):
    ex = read_dataset(OWN_SET, index)
    default = evaluate(engine, ex, seeds=0)
    paper = evaluate(PaperEngine(index=index, vectors=engine.kv), ex, seeds=2)
    assert default.accuracy_deterministic >= 0.8
    assert default.accuracy_deterministic >= paper.accuracy_deterministic + 0.4
    assert default.accuracy_deterministic > 3 * default.majority_baseline
    assert paper.accuracy_random_mean is not None and paper.accuracy_random_mean < 0.4


def test_parse_keeps_the_justification_column(index):
    text = "Close the window.,,that,,G9 imperative, definite object 'the window'\nClose the window.,,you\nHi,,hello,,G1\n"
    ex = parse_dataset(text, index, "d.csv")
    assert [(e.sentence, e.labels, e.why) for e in ex] == [
        ("Close the window.", ["that", "you"], ["G9 imperative, definite object 'the window'", ""]),
        ("Hi", ["hello"], ["G1"]),
    ]
    with pytest.raises(LabanError) as e:
        parse_dataset("Hi,,helo,,G1 greeting\n", index, "d.csv")
    d = e.value.diagnostics[0]
    assert (d.code, d.span.line, d.span.col) == ("ENG-E010", 1, 5)
