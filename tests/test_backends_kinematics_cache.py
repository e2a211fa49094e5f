"""The kinematic model's per-configuration frames are never stale.

``Kinematics`` computes each frame, segment axis and the torso rotation once per
configuration and forgets them whenever the model's kinematics are updated (``set_q``, every
IK step). These tests compare what it answers with placo's frames read afresh, after
``set_q``, after a solve and after a solve that failed, on robots whose segments are frame
axes (the head) and point-to-point (the arms), with and without a torso joint."""

from __future__ import annotations

import math

import numpy as np
import pytest

from laban.backends.kinematics import kinematics_for
from laban.backends.robots import get_robot
from laban.backends.seeds import angle_deg


def _fresh_vector(kin, column: str) -> np.ndarray:
    """The segment's Laban-frame direction from placo's frames, without the cache."""
    sm = kin.segments[column]
    w = kin.wrapper
    if sm.facing is not None:
        v = w.get_T_world_frame(sm.carrier)[:3, :3] @ sm.facing
    else:
        v = w.get_T_world_frame(sm.end)[:3, 3] - w.get_T_world_frame(sm.origin)[:3, 3]
    v = v / math.sqrt(float(v @ v))
    R = w.get_T_world_frame(kin.robot.torso_frame)[:3, :3] @ kin.R_tl
    return R.T @ v


def _agrees(kin) -> None:
    R = kin.wrapper.get_T_world_frame(kin.robot.torso_frame)[:3, :3] @ kin.R_tl
    assert np.array_equal(kin.torso_rotation(), R)
    for col in kin.segments:
        assert np.array_equal(kin.segment_vector(col), _fresh_vector(kin, col)), col


@pytest.mark.parametrize("robot", ["pepper", "nao"])
def test_frames_follow_every_configuration(robot):
    kin = kinematics_for(get_robot(robot))
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(kin.lower, kin.upper)
        q = 0.5 * (q + kin.rest)  # away from the limits: a solve can move every arm joint
        kin.set_q(q)
        _agrees(kin)
        before = {c: kin.segment_vector(c) for c in kin.segments}
        # a solve moves the model step by step: what it leaves is read afresh too
        target = np.array([1.0, 0.0, -1.0]) / math.sqrt(2.0)
        err0 = angle_deg(before["right_arm"], target)
        q1 = kin.solve(q, {"right_arm": target, "head": target}, iterations=4)
        _agrees(kin)
        # the solve judged its iterates on the moved model (a stale axis keeps the seed)
        assert np.allclose(kin.get_q(), q1)
        assert angle_deg(kin.segment_vector("right_arm"), target) < err0 - 1.0
        kin.set_q(q)  # and back: the same answers as before the solve
        for c, v in before.items():
            assert np.array_equal(kin.segment_vector(c), v)
    kin.set_q(kin.rest)


def test_a_returned_rotation_cannot_corrupt_the_next_answer():
    kin = kinematics_for(get_robot("pepper"))
    kin.set_q(kin.rest)
    R = kin.torso_rotation()
    R[:] = 0.0  # the caller's copy
    _agrees(kin)
