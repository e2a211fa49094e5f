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
    gravity: the torque-aware timing (backends/dynamics.py) slows that move, with no
    hand-set limit in the description, and `dummy` no longer saturates."""
    from laban.backends.verify import verify_gesture

    r = get_robot("pepper")
    traj = compile_gesture("dummy", r)
    w2 = [d for d in traj.diagnostics if d.code == "ROB-W002"]
    assert any(d.extra["joint"].endswith("ShoulderRoll") and "torque" in d.message for d in w2)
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


def _staged_with(traj, strategy: str) -> bool:
    return any(d.code == "ROB-W006" and d.extra.get("strategy") == strategy for d in traj.diagnostics)


def test_two_arms_crossing_get_a_searched_via_point():
    """Romeo `sorry2`: both arms leave the crossed pose together and the wrists pass
    through each other; no fixed staging frees it (each tried with the other arm's move
    as it is); the via-point search finds one, and the verifier sees no collision."""
    from laban.backends.verify import verify_gesture

    r = get_robot("romeo")
    traj = compile_gesture("sorry2", r)
    assert _staged_with(traj, "via point")
    assert not [d for d in traj.diagnostics if d.code == "ROB-W007"]
    assert check_limits(traj, r) == []
    assert verify_gesture("sorry2", r).collisions == []


def test_via_point_search_repeats_exactly():
    r = get_robot("romeo")
    a, b = compile_gesture("sorry2", r), compile_gesture("sorry2", r)
    assert a.positions == b.positions


def test_torso_turn_over_hanging_arms_is_staged_on_g1():
    """G1 `deictic_you_rotate`: a 60 deg turn swings the hanging left hand into the hip;
    the side pose is not enough, a searched via point for the holding arm is."""
    from laban.backends.verify import verify_gesture

    r = get_robot("g1")
    traj = compile_gesture("deictic_you_rotate", r)
    assert any(d.code == "ROB-W006" and d.message.startswith("torso") for d in traj.diagnostics)
    assert not [d for d in traj.diagnostics if d.code == "ROB-W007"]
    assert verify_gesture("deictic_you_rotate", r).collisions == []


def test_staging_is_settled_on_the_final_timeline():
    """Romeo `dance4`: staging the left arm stretched the timeline under the right arm's
    stages (found free before) until its wrist met the hip; the settling sweep re-stages
    it on the final timeline."""
    from laban.backends.verify import verify_gesture

    rep = verify_gesture("dance4", "romeo")
    assert rep.collisions == [], [c.message for c in rep.collisions]
