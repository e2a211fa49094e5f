"""A segment already exactly on its target must not break the next solve.

placo's axis-align task has a NaN error when its axis is exactly on its target, and a
task of weight 0 still enters the QP: before the fix, the whole solve failed on its first
iteration and returned the seed unchanged (silently), e.g. every key-pose tilt of a pose
whose head held `forward middle`."""

from __future__ import annotations

import numpy as np
import pytest

from laban.backends.kinematics import kinematics_for
from laban.backends.robots import get_robot
from laban.backends.seeds import angle_deg

FORWARD_LOW = np.array([1.0, 0.0, -1.0]) / np.sqrt(2.0)
SIDE_LOW = np.array([0.0, -1.0, -1.0]) / np.sqrt(2.0)


def _arm_error(kin, q, target) -> float:
    kin.set_q(q)
    return angle_deg(kin.segment_vector("right_arm"), target)


@pytest.mark.parametrize("robot", ["pepper", "nao", "romeo"])
def test_a_solve_after_a_settled_head_moves_the_arm(robot):
    kin = kinematics_for(get_robot(robot))
    # how close each target gets from the rest pose, the arm alone (the robot's floor)
    floor = {id(t): _arm_error(kin, kin.solve(kin.rest, {"right_arm": t}, iterations=12), t)
             for t in (FORWARD_LOW, SIDE_LOW)}
    kin.set_q(kin.rest)
    head_now = kin.segment_vector("head")
    # the head is already exactly where it is asked to point, alone in its group
    q1 = kin.solve(kin.rest, {"head": head_now, "right_arm": FORWARD_LOW}, iterations=12)
    assert _arm_error(kin, q1, FORWARD_LOW) < floor[id(FORWARD_LOW)] + 1.0
    # the next solve leaves the head out: the head's task keeps its old target (weight 0)
    q2 = kin.solve(q1, {"right_arm": SIDE_LOW}, iterations=12)
    assert _arm_error(kin, q2, SIDE_LOW) < floor[id(SIDE_LOW)] + 1.0
    # and a settled head in the same solve as a moving arm holds its joints exactly
    head = [kin.index[j] for j in get_robot(robot).groups["head"]]
    kin.set_q(q2)
    q3 = kin.solve(q2, {"head": kin.segment_vector("head"), "right_arm": FORWARD_LOW}, iterations=12)
    assert np.array_equal(q3[head], q2[head])
    assert _arm_error(kin, q3, FORWARD_LOW) < floor[id(FORWARD_LOW)] + 1.0
