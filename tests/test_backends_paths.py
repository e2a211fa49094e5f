"""Motion between key poses is checked for self-collision and staged (backends/paths.py)."""

from __future__ import annotations

from laban.backends.compile import compile_gesture
from laban.backends.kinematics import kinematics_for
from laban.backends.paths import path_checker_for
from laban.backends.robots import get_robot
from laban.backends.trajectory import check_limits


def test_pepper_arm_split_is_measured():
    r = get_robot("pepper")
    pc = path_checker_for(r, kinematics_for(r))
    assert pc is not None
    s, e = pc.split["left_arm"]
    assert [r.groups["left_arm"][k] for k in s] == ["LShoulderPitch", "LShoulderRoll"]
    assert [r.groups["left_arm"][k] for k in e] == ["LElbowYaw", "LElbowRoll"]


def test_beat_opening_is_collision_free_in_the_verifier():
    """Pepper `beat`: place low -> upper arm forward low, forearm forward high. The plain
    joint-space move put the hand 5-8 cm into the pelvis at 0.3-0.4 s; staged, the real
    verifier (MuJoCo, the same shapes) finds no self-collision."""
    from laban.backends.verify import verify_gesture

    r = get_robot("pepper")
    traj = compile_gesture("beat", r)
    assert check_limits(traj, r) == []
    assert any(d.code == "ROB-W006" for d in traj.diagnostics)  # staging took longer: said so
    rep = verify_gesture("beat", r)
    assert rep.collisions == [], [c.message for c in rep.collisions]
    assert rep.passed


def test_pepper_shoulder_roll_acceleration_is_torque_aware():
    """ShoulderRoll's URDF effort (2.67 N m) cannot raise the arm at 30 rad/s^2 on top of
    gravity: its limit comes from the description, and `dummy` no longer saturates."""
    from laban.backends.verify import verify_gesture

    r = get_robot("pepper")
    assert r.limits["LShoulderRoll"].acceleration < r.limits["LShoulderPitch"].acceleration
    rep = verify_gesture("dummy", r)
    assert not [d for d in rep.diagnostics if d.code == "VER-E104"]



def test_mesh_hull_robot_is_staged_too():
    """Romeo (example-robot-data meshes, one convex hull per link): raising the arm to
    `place high` in `hello` passed the wrist through the hip's hull; staged through the
    side, the verifier finds no self-collision."""
    from laban.backends.verify import verify_gesture

    r = get_robot("romeo")
    traj = compile_gesture("hello", r)
    assert check_limits(traj, r) == []
    assert not [d for d in traj.diagnostics if d.code == "ROB-W007"]
    rep = verify_gesture("hello", r)
    assert rep.collisions == [], [c.message for c in rep.collisions]


def test_summary_table_with_a_gesture_that_did_not_compile():
    from laban.backends.verify.report import VerifyReport, summary_table

    r = VerifyReport(robot="pepper", gesture="x", tracking={"rms_deg": None, "max_deg": None}, limit_violations=[],
                     collisions=[], legibility={}, diagnostics=[])
    assert "x" in summary_table([r])
