"""Key poses and moves within the actuators' effort (TALOS: arm_*_2_joint has 22.3 N m,
a straight arm held level needs 27.6 N m against gravity)."""

from __future__ import annotations

import numpy as np

from laban.backends.compile import compile_gesture, kinematics_for
from laban.backends.dynamics import HOLD_SHARE, dynamics_for
from laban.backends.paths import path_checker_for
from laban.backends.robots import get_robot


def _shares(robot: str, traj) -> np.ndarray:
    """Per key frame, the largest |gravity torque| / effort over the effort-limited joints."""
    rob = get_robot(robot)
    kin = kinematics_for(rob)
    dyn = dynamics_for(rob, kin.joint_names)
    idx = [kin.index[j] for j in traj.joints]
    out = []
    for kf in traj.keyframes:
        q = kin.rest.copy()
        q[idx] = kf.positions
        g = np.abs(dyn.gravity(q))[dyn.usable_idx] / dyn.effort[dyn.usable_idx]
        out.append(float(np.max(g)))
    return np.array(out)


def test_a_level_arm_talos_cannot_hold_is_lowered_and_said():
    # `test` starts with both arms held level forward: 124 % of arm_*_2_joint's effort
    t = compile_gesture("test", "talos")
    assert np.all(_shares("talos", t) <= HOLD_SHARE + 1e-6)
    w8 = [d for d in t.diagnostics if d.code == "ROB-W008"]
    assert w8 and all("effort" in d.message and "N m needed" in d.message for d in w8)
    assert any("start pose" in d.message for d in w8)
    assert w8[0].span is not None  # located at the score when the start pose has no symbol span
    blocked = [e for e in t.fidelity["per_symbol"] if e["status"] == "blocked"]
    assert len(blocked) == t.fidelity["blocked"]


def test_pepper_keeps_its_level_arms():
    # Pepper holds a level arm within its effort: nothing is lowered
    t = compile_gesture("test", "pepper")
    assert not [d for d in t.diagnostics if d.code == "ROB-W008" and "effort" in d.message]


def test_the_path_checker_counts_an_arm_that_cannot_be_held():
    rob = get_robot("talos")
    kin = kinematics_for(rob)
    pc = path_checker_for(rob, kin)
    assert pc.torque_active
    assert not path_checker_for(get_robot("pepper"), kinematics_for(get_robot("pepper"))).torque_active
    level = kin.rest.copy()
    level[kin.index["arm_left_2_joint"]] = 1.57  # the left arm straight out to the side
    level[kin.index["arm_left_4_joint"]] = 0.0
    base = pc.base(kin.rest)
    ex = pc.excess(np.array([kin.rest, level]), base, "left_arm")
    assert ex.depth > 0 and ex.row == 1 and ex.kind[0] == "effort" and ex.kind[1] == "arm_left_2_joint"
    # a move that starts from that pose is not blamed for what its start already needs
    free = pc.excess(np.array([level]), pc.add_baseline(dict(base), level), "left_arm")
    assert free.depth <= 0 and free.kind is None
    # the right arm's group does not count the left arm's joints
    assert pc.excess(np.array([level]), base, "right_arm").depth <= 0
