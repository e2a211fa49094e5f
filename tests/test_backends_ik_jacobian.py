"""The IK's derivatives are right: the frame Jacobians the placo solve uses (through its
axis and position tasks) agree with finite differences of the forward kinematics on the
real Pepper model, for every driven joint, at a few random configurations; and the
segment directions the compiler measures (Kinematics.segment_vector) move as the
Jacobians predict."""

from __future__ import annotations

import numpy as np
import pytest

from laban.backends.kinematics import kinematics_for
from laban.backends.robots import get_robot

H = 1e-6  # [rad] finite-difference step


@pytest.fixture(scope="module")
def kin():
    return kinematics_for(get_robot("pepper"))


def _configs(kin, n=3):
    rng = np.random.default_rng(7)
    lo, hi = np.asarray(kin.lower), np.asarray(kin.upper)
    return [lo + (hi - lo) * (0.15 + 0.7 * rng.random(len(lo))) for _ in range(n)]


def _v_index(kin, joint: str) -> int:
    m = kin.wrapper.model
    return int(m.joints[m.getJointId(joint)].idx_v)


def _skew_inv(W: np.ndarray) -> np.ndarray:
    return np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2


@pytest.mark.parametrize("column", ["right_arm", "left_forearm", "head"])
def test_frame_jacobian_matches_finite_differences(kin, column):
    seg = kin.segments[column]
    frame = seg.end if seg.end is not None else seg.carrier
    w = kin.wrapper
    checked = 0
    for q in _configs(kin):
        kin.set_q(q)
        J = np.array(w.frame_jacobian(frame, "local_world_aligned"))
        T0 = np.array(w.get_T_world_frame(frame))
        for j in kin.joint_names:
            dq = q.copy()
            dq[kin.index[j]] += H
            kin.set_q(dq)
            T1 = np.array(w.get_T_world_frame(frame))
            kin.set_q(q)
            lin = (T1[:3, 3] - T0[:3, 3]) / H
            ang = _skew_inv((T1[:3, :3] - T0[:3, :3]) @ T0[:3, :3].T) / H
            col = J[:, _v_index(kin, j)]
            assert np.allclose(lin, col[:3], atol=1e-4), (column, j, lin, col[:3])
            assert np.allclose(ang, col[3:], atol=1e-4), (column, j, ang, col[3:])
            checked += int(np.linalg.norm(col) > 1e-3)
    assert checked >= 6  # the frame moves with several joints: the comparison is not vacuous


def test_segment_direction_moves_as_the_jacobian_says(kin):
    """d(direction)/dq of an upper arm (origin -> end frames) from the Jacobians equals the
    finite difference of segment_vector (torso fixed: arm joints only)."""
    seg = kin.segments["right_arm"]
    w = kin.wrapper
    arm = get_robot("pepper").groups["right_arm"]
    for q in _configs(kin, 2):
        kin.set_q(q)
        a, b = (np.array(w.get_T_world_frame(f))[:3, 3] for f in (seg.origin, seg.end))
        Ja, Jb = (np.array(w.frame_jacobian(f, "local_world_aligned"))[:3] for f in (seg.origin, seg.end))
        d = b - a
        n = np.linalg.norm(d)
        R = kin.torso_rotation()
        v0 = kin.segment_vector("right_arm")
        for j in arm:
            k = _v_index(kin, j)
            dd = Jb[:, k] - Ja[:, k]
            dv_world = (dd - d * (d @ dd) / n**2) / n  # derivative of d / |d|
            dq = q.copy()
            dq[kin.index[j]] += H
            kin.set_q(dq)
            fd = (kin.segment_vector("right_arm") - v0) / H
            kin.set_q(q)
            assert np.allclose(R.T @ dv_world, fd, atol=1e-4), (j, R.T @ dv_world, fd)
