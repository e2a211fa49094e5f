"""The compiler's memos (backends/memo.py) keep exact sub-results across compiles: a
compile must give the same bits whether the memos are empty or full of what other
gestures (or the same gesture) computed before."""

from __future__ import annotations

import numpy as np
import pytest

from laban.backends.memo import Memo, clear_all, stats


def test_memo_is_a_bounded_lru():
    m = Memo("test lru", 2)
    m.put("a", 1)
    m.put("b", 2)
    assert m.get("a") == 1  # "a" is now the most recent
    m.put("c", 3)
    assert m.get("b") is None and m.get("a") == 1 and m.get("c") == 3
    assert len(m) == 2
    assert stats()["test lru"] == (3, 1)
    clear_all()
    assert len(m) == 0 and m.get("a") is None


def _arrays(traj) -> tuple:
    return (np.asarray(traj.times), np.asarray(traj.positions), np.asarray(traj.velocities),
            [(d.code, d.message, d.span.line if d.span else None) for d in traj.diagnostics],
            [(k.time, k.positions) for k in traj.keyframes])


@pytest.mark.parametrize("robot_name", ["pepper", "nao"])
def test_same_output_with_memos_empty_or_warm(robot_name):
    from laban.backends.compile import compile_score
    from laban.backends.robots import get_robot
    from laban.compiler.pipeline import load_score

    robot = get_robot(robot_name)
    # gestures that share key poses (the arms forward, up, the start pose) and stage moves on Pepper
    names = ["hello4", "hello", "deictic_you_r", "deictic_you_l", "dummy"]
    from laban.stdlib_gestures import library

    names = [n for n in names if n in library().names()] or library().names()[:3]
    scores = [load_score(n) for n in names]
    cold = []
    for s in scores:
        clear_all()
        cold.append(_arrays(compile_score(s, robot)))
    clear_all()
    warm = [_arrays(compile_score(s, robot)) for s in reversed(scores)][::-1]  # others' memos first
    again = [_arrays(compile_score(s, robot)) for s in scores]  # everything remembered
    hits = stats()
    assert hits["key poses"][0] > 0 and hits["contacts"][0] > 0  # the memos were used
    for c, w, a in zip(cold, warm, again):
        for x, y, z in zip(c, w, a):
            if isinstance(x, np.ndarray):
                assert np.array_equal(x, y) and np.array_equal(x, z)
            else:
                assert x == y == z


def test_freeing_solves_remembered_give_the_same_key_poses(monkeypatch):
    """`hungry` on Pepper frees a key pose again from another pose and seeds the table's
    alternatives the same way: the remembered candidate solves give the same bits as
    solving every candidate."""
    from laban.backends import keyposes
    from laban.backends.compile import compile_score
    from laban.backends.memo import Memo
    from laban.backends.robots import get_robot
    from laban.compiler.pipeline import load_score

    robot, score = get_robot("pepper"), load_score("hungry")
    clear_all()
    before = stats().get("freeing solves", (0, 0))[0]
    remembered = _arrays(compile_score(score, robot))
    assert stats()["freeing solves"][0] > before  # some candidate was solved twice
    clear_all()
    monkeypatch.setattr(keyposes, "_solve_memo", lambda kin: Memo("freeing solves (off)", 0))  # holds nothing
    solved = _arrays(compile_score(score, robot))
    for x, y in zip(remembered, solved):
        assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y
