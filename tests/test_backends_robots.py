"""Robot descriptions, the registry, the bundled models and their seed tables."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from laban.backends.robots import get_robot, list_robots, load_robot
from laban.backends.robots.description import REWRITE_RULES, strip_meshes
from laban.lang.errors import LabanError

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "tests" / "fixtures" / "backends"
GESTUREBOT_URDF = ROOT / "backends" / "robots" / "gesturebot" / "gesturebot.urdf"
BUNDLED = ("pepper", "nao", "gesturebot", "romeo", "talos", "icub", "g1")


def test_bundled_robots_listed():
    assert set(BUNDLED) <= set(list_robots())


@pytest.mark.parametrize("name,dof", [("pepper", 17), ("nao", 25), ("gesturebot", 6)])
def test_own_models_dof(name, dof):
    assert get_robot(name).dof == dof


@pytest.mark.parametrize("name", BUNDLED)
def test_every_robot_loads_and_is_consistent(name):
    r = get_robot(name)
    assert r.name == name
    assert r.urdf_path.is_file()
    assert set(r.joints) <= set(r.limits)
    for j in r.joints:
        lim = r.limits[j]
        assert lim.lower <= r.rest[j] <= lim.upper
        assert lim.velocity > 0 and lim.acceleration > 0
    assert {"right_arm", "left_arm"} <= set(r.segments)
    assert all(rule in REWRITE_RULES for rule in r.rewrite)


@pytest.mark.parametrize("name", ["pepper", "nao", "gesturebot"])
def test_own_urdfs_are_mesh_free_and_attributed(name):
    text = get_robot(name).urdf_path.read_text()
    assert "<mesh" not in text
    assert "laban's own" in text.split("<robot", 1)[0]
    assert "<collision>" in text


@pytest.mark.parametrize("name", ["romeo", "talos", "icub", "g1"])
def test_example_robot_data_models_are_referenced_and_stripped(name):
    r = get_robot(name)
    assert "example-robot-data" in str(r.urdf_path)
    # referenced in place in the installed package (which may sit in a venv inside the
    # repository), never copied into the project's own robot folders
    assert "site-packages" in r.urdf_path.parts or "dist-packages" in r.urdf_path.parts
    assert not list((ROOT / "backends" / "robots").rglob(r.urdf_path.name))
    assert "package://" not in r.urdf_text() or "<mesh" not in r.urdf_text()
    assert "<mesh" not in r.urdf_text()


def test_strip_meshes_keeps_primitives():
    urdf = ('<robot name="x"><link name="a"><visual><geometry><mesh filename="package://m.dae"/></geometry></visual>'
            '<collision><geometry><box size="1 1 1"/></geometry></collision></link></robot>')
    out = strip_meshes(urdf)
    assert "<mesh" not in out and "<box" in out


def test_unknown_robot_lists_bundled():
    with pytest.raises(LabanError) as e:
        get_robot("wall-e")
    d = e.value.diagnostics[0]
    assert d.code == "ROB-E001"
    assert "pepper" in (d.hint or "") and "nao" in (d.hint or "")


def test_user_robot_by_path():
    r = get_robot(FIXTURES / "yawbot" / "robot.toml")
    assert r.name == "yawbot" and r.groups["head"] == ("HeadYaw",)
    assert r.has_rule("head_yaw_only")
    assert get_robot(str(FIXTURES / "yawbot")).name == "yawbot"  # a folder holding robot.toml


_GOOD = f'''
name = "t"
urdf = "{GESTUREBOT_URDF}"
rewrite = ["forearm_follows_upper_arm", "torso_turn_to_head"]
[frames]
torso = "torso"
[segments]
head = {{ frame = "Head" }}
right_arm = {{ from = "RShoulder", to = "RElbowFrame" }}
left_arm = {{ from = "LShoulder", to = "LElbowFrame" }}
[groups]
head = ["HeadYaw", "HeadPitch"]
right_arm = ["RShoulderPitch", "RShoulderRoll"]
left_arm = ["LShoulderPitch", "LShoulderRoll"]
[joints]
output = ["HeadYaw"]
'''

BAD_DESCRIPTIONS = [
    # (what to change, substring expected in the message or hint)
    (("name = \"t\"\n", ""), "`name`: missing required key"),
    (("[frames]", "colour = \"red\"\n[frames]"), "unknown key"),
    (('torso = "torso"', 'torso = "chest"'), "no frame 'chest'"),
    (('"torso_turn_to_head"]', '"torso_turn_to_head", "fly"]'), "unknown rewrite rule 'fly'"),
    (('"forearm_follows_upper_arm", ', ''), "no segment for column"),
    (('"torso_turn_to_head"', '"nearest_reachable"'), "no torso yaw joint"),
    (('output = ["HeadYaw"]', 'output = ["Neck"]'), "no actuated joint 'Neck'"),
    (('output = ["HeadYaw"]', 'output = "HeadYaw"'), "expected list"),
    (('[joints]', '[joints.rest]\nHeadYaw = 9.0\n[joints]'), "outside the joint limits"),
    (("urdf = ", "urdf = \"missing.urdf\"\nx_urdf = "), "unknown key"),
]


@pytest.mark.parametrize("change,expected", BAD_DESCRIPTIONS)
def test_bad_descriptions_give_clear_errors(tmp_path, change, expected):
    text = _GOOD.replace(*change)
    p = tmp_path / "robot.toml"
    p.write_text(text)
    with pytest.raises(LabanError) as e:
        load_robot(p)
    d = e.value.diagnostics[0]
    assert d.code.startswith("ROB-E")
    assert expected in d.message + " " + (d.hint or "")
    assert str(p) in d.message


def test_good_description_loads(tmp_path):
    p = tmp_path / "robot.toml"
    p.write_text(_GOOD)
    r = load_robot(p)
    assert r.joints == ("HeadYaw",) and r.torso_yaw_joint is None


def test_invalid_toml(tmp_path):
    p = tmp_path / "robot.toml"
    p.write_text("name = \n")
    with pytest.raises(LabanError) as e:
        load_robot(p)
    assert "invalid TOML" in e.value.diagnostics[0].message


@pytest.mark.parametrize("name", BUNDLED)
def test_shipped_seed_tables_match_models(name):
    """A fresh `laban compile` must not rebuild a table: the shipped one must be current."""
    r = get_robot(name)
    d = json.loads((r.path.parent / "seeds.json").read_text())
    from laban.backends.seeds import FORMAT_VERSION

    assert d["format"] == FORMAT_VERSION
    assert d["fingerprint"] == r.fingerprint()


def test_pepper_upper_arm_axis_matches_the_notes():
    from laban.backends.kinematics import kinematics_for

    k = kinematics_for(get_robot("pepper"))
    seg = k.segments["left_arm"]
    assert seg.carrier == "LShoulderRoll" and not seg.dynamic
    assert seg.axis_local == pytest.approx([0.9966, 0.0825, 0.0007], abs=2e-4)


def test_pepper_reach_matches_the_notes():
    """ROBOTICS_NOTES: each Pepper arm reaches 13 of 26 directions, the head 15."""
    from laban.backends.seeds import seed_table

    t = seed_table(get_robot("pepper"))
    for side in ("left_arm", "right_arm"):
        assert int((t.arms[side].upper_floor <= 10).sum()) == 13
    assert int((t.head.floor <= 10).sum()) == 15


def test_robot_modules_import_nothing_heavy():
    code = ("import sys, laban.backends.commands, laban.backends.robots, laban.backends.trajectory;"
            "print(sorted(m for m in ('numpy', 'placo', 'pinocchio', 'mujoco') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_pepper_floors_are_real_minima():
    """The table's geometric floors are what the fidelity report compares against: an
    independent random multi-start must not beat them."""
    import numpy as np

    from laban.backends.kinematics import kinematics_for
    from laban.backends.seeds import DIRECTIONS, VECTORS, seed_table

    robot = get_robot("pepper")
    kin = kinematics_for(robot)
    arm = seed_table(robot).arms["left_arm"]
    idx = [kin.index[j] for j in arm.joints]
    rng = np.random.default_rng(7)
    for u in range(len(DIRECTIONS)):
        best = 180.0
        for _ in range(12):
            q = kin.rest.copy()
            q[idx] = kin.lower[idx] + (kin.upper[idx] - kin.lower[idx]) * rng.random(len(idx))
            q = kin.solve(q, {"left_arm": VECTORS[u]}, iterations=40, tol=1e-7)
            kin.set_q(q)
            best = min(best, kin.errors_deg({"left_arm": VECTORS[u]})["left_arm"])
        assert best >= arm.upper_floor[u] - 0.3, (str(DIRECTIONS[u]), best, arm.upper_floor[u])


def test_a_seed_table_built_across_two_processes_is_the_serial_one():
    """build_seed_table hands its last arm to one spawned process and builds the others
    itself: the arms' tables are the ones built arm after arm in one process."""
    from laban.backends.kinematics import kinematics_for
    from laban.backends.seeds import _arms_in_parallel, _build_arm

    robot = get_robot(FIXTURES / "yawbot" / "robot.toml")  # two arms: a table in about a second
    kin = kinematics_for(robot)
    two = _arms_in_parallel(robot, kin, ["right", "left"])
    assert two is not None  # (None: no process could be started here, and nothing was compared)
    one = {f"{side}_arm": _build_arm(kin, side) for side in ("right", "left")}
    assert list(two) == list(one) == ["right_arm", "left_arm"]
    assert json.dumps({k: v.to_json() for k, v in two.items()}) == json.dumps({k: v.to_json() for k, v in one.items()})
    kin.set_q(kin.rest)


def test_a_pair_solved_again_from_the_same_seed_bits_is_the_first_answer():
    """_solve_each solves each distinct seed once: a repeated seed gets the first answer,
    and that is what solving it again (after another solve) gives, to the bit."""
    import numpy as np

    from laban.backends.kinematics import kinematics_for
    from laban.backends.seeds import VECTORS, _solve_each, ik_starts

    robot = get_robot("pepper")
    kin = kinematics_for(robot)
    tgt = {"right_arm": VECTORS[3], "right_forearm": VECTORS[11]}
    s1, s2 = ik_starts(kin, list(robot.groups["right_arm"]), 2)[1:3]
    out = _solve_each(kin, tgt, [s1, s2, s1.copy()], "right_arm", "right_forearm", iterations=30)
    assert out[2] is out[0] and out[1] is not out[0]
    again = _solve_each(kin, tgt, [s1], "right_arm", "right_forearm", iterations=30)[0]
    assert again[2].tobytes() == out[0][2].tobytes() and again[:2] == out[0][:2]
    kin.set_q(kin.rest)


def test_a_replaced_robot_has_its_own_fingerprint():
    """dataclasses.replace() copied the fingerprint cache's list, so a robot replaced with
    another rest kept the first one's fingerprint (and its seed table) once either had
    computed it: an order-dependent PR2 test showed it."""
    from dataclasses import replace

    from laban.backends.robots import get_robot

    pepper = get_robot("pepper")
    before = pepper.fingerprint()
    moved = replace(pepper, rest={**pepper.rest, "LElbowRoll": -0.5})
    assert moved.fingerprint() != before and pepper.fingerprint() == before
    assert replace(pepper).fingerprint() == before
