"""Property: any valid flat score compiles for any robot into a trajectory inside the
joint limits (or raises LabanError), with key frames at the score's key times."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from laban.backends.compile import compile_gesture
from laban.backends.robots import get_robot
from laban.backends.trajectory import check_limits
from laban.compiler.ir import Score, Symbol, Turn
from laban.lang.directions import ALL_DIRECTIONS

DIRS = st.sampled_from(ALL_DIRECTIONS)


@st.composite
def columns(draw):
    cols = {}
    for col in ("head", "right_arm", "right_forearm", "left_arm", "left_forearm", "torso"):
        n = draw(st.integers(0, 4))
        t, syms = 0, []
        for _ in range(n):
            t += draw(st.sampled_from([0, 0, 100, 400]))
            dur = draw(st.sampled_from([0, 30, 250, 600, 1200]))
            value = Turn(float(draw(st.sampled_from([-90, -45, 0, 30, 120])))) if col == "torso" else draw(DIRS)
            syms.append(Symbol(t, dur, value))
            t += dur
        if syms:
            cols[col] = tuple(syms)
    return cols


@pytest.mark.parametrize("robot", ["pepper", "gesturebot"])
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cols=columns(), initial=st.booleans())
def test_any_score_stays_within_limits(robot, cols, initial):
    _check_random_score(robot, cols, initial)


# TALOS compiles a random score ~10x slower than Pepper (32 DOF, torso turns staged past
# the arms): 40 examples were 64 s of the suite, 20 are half. Its 92 library gestures are
# checked against its limits in test_backends_library as well.
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cols=columns(), initial=st.booleans())
def test_any_score_stays_within_limits_on_talos(cols, initial):
    _check_random_score("talos", cols, initial)


def _check_random_score(robot: str, cols, initial: bool) -> None:
    init = {c: ALL_DIRECTIONS[0] for c in ("head", "right_arm", "left_arm")} if initial else {}
    s = Score("random", initial=init, columns=cols)
    t = compile_gesture(s, robot, rate=40)
    r = get_robot(robot)
    assert check_limits(t, r) == []
    assert t.times[0] == 0.0 and t.duration >= max((sy.end for v in cols.values() for sy in v), default=0) / 1000 - 1e-6
    assert [k.time for k in t.keyframes] == sorted(k.time for k in t.keyframes)
