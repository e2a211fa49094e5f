"""Runtime timing: word marks, triggers, the stroke, time scaling of real trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest

from laban.backends.runtime.timing import (
    WordMark,
    estimate_utterance,
    find_trigger,
    min_scale,
    parse_word_marks,
    scale_trajectory,
    stroke_pose,
)
from laban.compiler.ir import Score, Symbol
from laban.lang.directions import Direction

D = Direction.parse

MARKS_OK = [
    ([("Hello", 0.0), ("there", 0.4, 0.7)], [WordMark("Hello", 0.0), WordMark("there", 0.4, 0.7)]),
    ([{"word": "hi", "start": 0}, {"word": "you", "start": 0.5, "end": 0.8}], [WordMark("hi", 0.0), WordMark("you", 0.5, 0.8)]),
    ([["a", 1, 2]], [WordMark("a", 1.0, 2.0)]),
    (None, []),
    ([], []),
]


@pytest.mark.parametrize("marks,expected", MARKS_OK)
def test_parse_word_marks(marks, expected):
    assert parse_word_marks(marks) == expected


MARKS_BAD = [
    ("hello", "must be a list"),
    ([("a",)], "word_times[0]"),
    ([(3, 0.0)], "word_times[0].word"),
    ([("a", -1.0)], "word_times[0].start"),
    ([("a", float("nan"))], "word_times[0].start"),
    ([("a", True)], "word_times[0].start"),
    ([("a", 1.0), ("b", 0.5)], "word_times[1].start"),
    ([("a", 1.0, 0.5)], "word_times[0].end"),
]


@pytest.mark.parametrize("marks,where", MARKS_BAD)
def test_parse_word_marks_rejects(marks, where):
    with pytest.raises(ValueError, match=re_escape(where)):
        parse_word_marks(marks)


def re_escape(s: str) -> str:
    import re

    return re.escape(s)


def _marks(*words: str) -> list[WordMark]:
    return [WordMark(w, 0.3 * i) for i, w in enumerate(words)]


TRIGGERS = [
    ("can not", _marks("I", "cannot", "do", "that"), 1),
    ("do not like", _marks("I", "don't", "like", "it"), 1),
    ("nice to meet you", _marks("Hello,", "nice", "to", "meet", "you"), 1),
    ("hello", _marks("Well,", "HELLO!"), 1),
    ("thank you", _marks("thanks", "a", "lot"), None),
    ("see you later", _marks("I'll", "see", "you", "soon"), 1),  # phrase split differently: its first word
    (None, _marks("anything"), None),
    ("hello", [], None),
]


@pytest.mark.parametrize("trigger,marks,index", TRIGGERS)
def test_find_trigger(trigger, marks, index):
    assert find_trigger(marks, trigger) == index


def test_estimate_utterance():
    assert estimate_utterance("Hello, nice to meet you", 150) == pytest.approx(2.0)
    assert estimate_utterance("", 150) == pytest.approx(0.4)  # one word's time at least
    assert estimate_utterance("don't stop", 60) == pytest.approx(2.0)


def test_stroke_is_the_pose_of_greatest_extent():
    score = Score("t", initial={"left_arm": D("place low"), "right_arm": D("place low")}, columns={
        "left_arm": (Symbol(0, 500, D("left middle")), Symbol(500, 500, D("place high")), Symbol(1000, 500, D("place low"))),
    })
    idx, t, extent, arriving = stroke_pose(score)
    assert (idx, t) == (2, 1.0)
    assert extent == pytest.approx(math.pi)
    assert arriving == (("left_arm", None, None),)


def test_stroke_ties_go_to_the_earliest_pose():
    score = Score("t", columns={"right_arm": (Symbol(0, 400, D("right middle")), Symbol(400, 400, D("forward middle")))})
    assert stroke_pose(score)[1] == pytest.approx(0.4)


def test_min_scale():
    t = np.linspace(0, 1, 11)
    v = np.zeros((11, 2))
    v[5] = [1.0, -3.0]
    k, j = min_scale(t, v, np.array([2.0, 2.0]), np.array([1e9, 1e9]))
    assert j == 1 and k == pytest.approx(3.0 / (2.0 * 0.995))


@pytest.fixture(scope="module")
def compiled():
    from laban.backends.compile import compile_gesture

    return {n: compile_gesture(n, "pepper") for n in ("hello4", "thanks", "dont_like4", "shake_head")}


@pytest.mark.parametrize("name", ["hello4", "thanks", "dont_like4", "shake_head"])
def test_scaling_is_exact_at_the_samples_and_keeps_limits(compiled, name):
    from laban.backends.compile import compile_gesture
    from laban.backends.robots import get_robot
    from laban.backends.trajectory import check_limits

    robot = get_robot("pepper")
    tr = compiled[name]
    twice = scale_trajectory(tr, 2.0)
    assert twice.duration == pytest.approx(2 * tr.duration, abs=1e-9)
    even = np.array(twice.positions)[::2]
    m = min(len(even), len(tr.positions)) - 1  # the last sample may be off the grid (the end)
    np.testing.assert_allclose(even[:m], np.array(tr.positions)[:m], atol=1e-12)
    assert [k.time for k in twice.keyframes] == pytest.approx([2 * k.time for k in tr.keyframes])
    # between the samples: against the compiler sampling the same moves at 100 Hz
    ref = compile_gesture(name, "pepper", rate=100.0)
    n = min(len(ref.positions), len(twice.positions))
    np.testing.assert_allclose(np.array(twice.positions)[:n], np.array(ref.positions)[:n], atol=1e-3)
    np.testing.assert_allclose(2 * np.array(twice.velocities)[:n], np.array(ref.velocities)[:n], atol=0.02)
    vmax = np.array([robot.limits[j].velocity for j in tr.joints])
    amax = np.array([robot.limits[j].acceleration for j in tr.joints])
    k_min, _ = min_scale(tr.times, tr.velocities, vmax, amax)
    for k in (max(k_min, 1e-3), 1.01, 1.7, 3.3):
        assert check_limits(scale_trajectory(tr, k), robot) == []


def test_scaling_rejects_a_nonpositive_scale(compiled):
    with pytest.raises(ValueError):
        scale_trajectory(compiled["thanks"], 0.0)
