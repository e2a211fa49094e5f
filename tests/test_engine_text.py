"""Sentence normalisation, inflections and the reference tokenizer: tables of cases."""

from __future__ import annotations

import pytest

from laban.stdlib_gestures.engine.text import forms, is_question_mark, normalize, paper_tokens

NORMALIZE = [
    ("Let's go!", "let us go"),
    ("I don't like it.", "i do not like it"),
    ("I can't", "i can not"),
    ("I cannot keep it", "i can not keep it"),
    ("We won't stop", "we will not stop"),
    ("I'd like a coffee", "i would like a coffee"),
    ("It's time, isn't it?", "it is time is not it"),
    ("I\u2019m fine", "i am fine"),
    ("John's car", "john car"),
    ("tone-deaf", "tone deaf"),
    ("  ", ""),
]


@pytest.mark.parametrize("text,expected", NORMALIZE)
def test_normalize(text, expected):
    assert normalize(text) == expected


FORMS = [
    ("stopped", "stop"), ("hungrier", "hungry"), ("went", "go"), ("says", "say"), ("dancing", "dance"),
    ("running", "run"), ("hated", "hate"), ("agreed", "agree"), ("tries", "try"), ("bigger", "big"),
    ("happily", "happy"), ("nicer", "nice"), ("thanks", "thank"), ("slept", "sleep"), ("feeling", "feel"),
]


@pytest.mark.parametrize("word,base", FORMS)
def test_forms_contain_the_base(word, base):
    assert forms(word)[0] == word
    assert base in forms(word)


@pytest.mark.parametrize("word,not_base", [("has", "ha"), ("was", "wa"), ("is", "i"), ("bed", "b")])
def test_forms_avoid_false_stems(word, not_base):
    assert not_base not in forms(word)


def test_paper_tokens_split_like_treebank():
    assert paper_tokens("Don't go, where?") == ["Do", "n't", "go", ",", "where", "?"]
    assert paper_tokens("I'm here") == ["I'm", "here"]


@pytest.mark.parametrize("text,q", [("Where?", True), ('He asked "why?"', True), ("Go.", False), ("Is it ?  ", True)])
def test_question_mark(text, q):
    assert is_question_mark(text) is q
