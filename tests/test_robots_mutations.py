"""`robots init` reads the same robot written another way (benchmarks/mutate_urdf.py).

Each case mutates a model init handles today in a way that keeps the robot physically the
same (neutral names, another side convention, extra frames, axes written negative, joint
frames rotated, the root rotated, a world link) and asks that the anatomy guessed is the
original's: arms and sides, upper arm and forearm (by where their frames are), groups,
head, torso yaw joint, the Laban axes in the original root's frame. Anatomy only (no
placo): each case is a fraction of a second.
"""

from __future__ import annotations

import importlib.util
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from laban.lang.errors import LabanError

ROOT = Path(__file__).resolve().parents[1]


def _harness():
    spec = importlib.util.spec_from_file_location("mutate_urdf", ROOT / "benchmarks" / "mutate_urdf.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["mutate_urdf"] = mod  # (its dataclasses look their module up)
    spec.loader.exec_module(mod)
    return mod


mu = _harness()

CASES = [
    # wordless: legs are told from arms by height (the hips of a humanoid are above the
    # middle of its link origins), up from the limbs hanging
    ("g1", "neutral"), ("human_description/robots/human.urdf", "neutral"),
    ("simple_humanoid_description/urdf/simple_humanoid.urdf", "neutral"),
    # wordless and facing its root's -x: the feet say so
    ("icub", "neutral"),
    # wordless heads: a 1-joint pan (baxter), a 4-joint neck (romeo), a zero-length pan/tilt (pepper)
    ("baxter_description/urdf/baxter.urdf", "neutral"), ("romeo", "neutral"),
    ("pr2_description/urdf/pr2.urdf", "neutral"), ("talos", "neutral"),
    # wordless legs and an arm on one body (a quadruped with an arm): not a hand's fingers
    ("b1_description/urdf/b1-z1.urdf", "neutral"),
    # side conventions
    ("nao", "sides_lft"), ("g1", "sides_LArm"), ("talos", "sides_arm1"), ("icub", "sides_german"),
    ("baxter_description/urdf/baxter.urdf", "sides__L"),
    # structure
    ("g1", "shuffled"), ("talos", "sensor_frames"), ("nao", "dummy_links"), ("pepper", "negative_axes"),
    ("talos", "rotated_frames"), ("human_description/robots/human.urdf", "rotated_frames"),
    ("pepper", "root_y_up"), ("g1", "root_x_up"), ("nao", "root_facing_minus_x"),
    ("romeo", "world_link"), ("talos", "floating_root"), ("tiago_description/robots/tiago.urdf", "planar_root"),
    # one arm, no side words, facing elsewhere: the head's camera frames are its face
    ("tiago_description/robots/tiago.urdf", "root_facing_minus_x"),
    ("tiago_description/robots/tiago.urdf", "root_facing_y"),
    ("tiago_description/robots/tiago.urdf", "neutral"),
    # a fixed-base arm exported y-up: its base joint turns about the root's y and it rises along it
    ("kinova_description/robots/kinova.urdf", "root_y_up"),
    # fewer limbs, fewer or more arm joints (the upper arm stays, and where the forearm starts)
    ("talos", "no_head"), ("tiago_description/robots/tiago.urdf", "no_torso_joint"),
    ("g1", "wrists_welded"), ("talos", "wrists_welded"), ("pr2_description/urdf/pr2.urdf", "wrists_welded"),
    ("baxter_description/urdf/baxter.urdf", "upper_arm_split"), ("g1", "upper_arm_split"),
    # a gripper driven by one motor
    ("tiago_description/robots/tiago.urdf", "mimic_fingers"),
]


@pytest.mark.parametrize("model, mutation", CASES, ids=[f"{Path(m).stem}-{x}" for m, x in CASES])
def test_init_guesses_the_same_anatomy(model, mutation):
    s0, s1, m = mu.compare(mu.resolve(model), mutation)
    assert mu.differences(*mu._expected(s0, s1, m)) == {}


def test_mutations_change_the_text():
    """The mutations do mutate (a harness that changes nothing would pass every case)."""
    path = mu.resolve("talos")
    x0 = ET.tostring(mu.load(path), encoding="unicode")
    for name in ("neutral", "sides_lft", "shuffled", "sensor_frames", "dummy_links", "negative_axes",
                 "rotated_frames", "root_y_up", "world_link", "wrists_welded", "upper_arm_split"):
        assert ET.tostring(mu.mutate(path, name).xml, encoding="unicode") != x0, name
    tiago = mu.resolve("tiago_description/robots/tiago.urdf")
    assert ET.tostring(mu.mutate(tiago, "mimic_fingers").xml, encoding="unicode").count("<mimic") > \
        ET.tostring(mu.load(tiago), encoding="unicode").count("<mimic")
    s0, s1, _ = mu.compare(path, "neutral")
    assert s0["left_group"][0] == "arm_left_1_joint" and s1 == s0  # names mapped back to the original's


def test_a_head_written_continuous_is_a_head():
    """Two continuous joints are a wheel by their type only when no word says head."""
    s0, s1, _ = mu.compare(mu.resolve("talos"), "continuous_all")
    assert s1["head"] == s0["head"] and s1["head"] is not None


def test_a_lone_wordless_arm_is_an_arm():
    """One wordless limb hanging to the bottom of the model is an arm (legs come in pairs)."""
    s0, s1, _ = mu.compare(mu.resolve("talos_data/robots/talos_left_arm.urdf"), "neutral")
    assert s1.get("left_arm") == s0["left_arm"]


def test_wordless_nao_is_not_a_hand():
    """NAO's four wordless limbs and its head branch from its torso: not a hand's fingers
    (a palm carries nothing else). Its forearm then ends at the wordless gripper joint on the
    forearm's axis (the same direction; the wrist roll joins the group): known, left as is."""
    s0, s1, _ = mu.compare(mu.resolve("nao"), "neutral")
    assert {k: s1.get(k) for k in ("up", "forward", "left_arm", "right_arm", "head")} == \
        {k: s0[k] for k in ("up", "forward", "left_arm", "right_arm", "head")}
    assert s1["left_group"][:4] == s0["left_group"] and s1["right_forearm"][0] == s0["right_forearm"][0]


def test_init_writes_orthogonal_axes_for_a_turned_torso_frame(tmp_path, monkeypatch):
    """TIAGo with its joint frames rotated (children compensated): the torso frame is turned
    off the body's axes and the [frames] axes rounded to 4 decimals were not orthogonal
    within the loader's 1e-6 (ROB-E002 on init's own draft). They are written with 9 then."""
    from laban.backends.robots.description import load_robot
    from laban.backends.robots.init import init_robot

    monkeypatch.setenv("LABAN_CACHE_DIR", str(tmp_path / "cache"))
    path = mu.resolve("tiago_description/robots/tiago.urdf")
    m = mu.mutate(path, "rotated_frames")
    urdf = tmp_path / "tiago_rotated.urdf"
    urdf.write_text(ET.tostring(m.xml, encoding="unicode"))
    report = init_robot(urdf, tmp_path / "out")
    robot = load_robot(report.path)
    assert set(robot.segments) >= {"right_arm", "right_forearm", "head"}
    assert "forward = [1.0, 0.0, 0.0]" not in report.path.read_text()  # the torso frame is turned


def test_a_sensor_frame_on_a_hand_keeps_its_fallback_sphere(tmp_path, monkeypatch):
    """The `human` model has no collision shapes (capsules along the tree). A fixed sensor
    frame 1 cm from its hand made the hand a link with a child, too near for a capsule, and it
    lost its sphere: the hand touched nothing (init then drafted another rest)."""
    from laban.backends.robots.description import load_robot
    from laban.backends.robots.init import init_robot
    from laban.backends.simmodel import build_model

    monkeypatch.setenv("LABAN_CACHE_DIR", str(tmp_path / "cache"))
    x = mu.load(mu.resolve("human_description/robots/human.urdf"))
    mu._add_link(x, "left_hand_imu", "left_hand", (0.01, 0.0, 0.0))
    urdf = tmp_path / "human_imu.urdf"
    urdf.write_text(ET.tostring(x, encoding="unicode"))
    robot = load_robot(init_robot(urdf, tmp_path / "out").path)
    m = build_model(robot).model
    geoms = {m.geom(g).name for g in range(m.ngeom)}
    assert {"cap_left_hand", "cap_right_hand"} <= geoms


def test_a_wordless_hand_is_still_a_hand():
    """The Allegro hand's fingers point up from its palm at q = 0: "hanging against up" would
    make it upside down (-z), which no model is; it stays a hand (no arm, ROB-E012 in init)."""
    tree, an = mu.analyse_text(ET.tostring(mu.load(mu.resolve(
        "allegro_hand_description/urdf/allegro_left_hand.urdf")), encoding="unicode"), Path("allegro.urdf"))
    assert not an.arms and an.hand and list(an.root_up) == [0.0, 0.0, 1.0]


@pytest.mark.parametrize("edit, words", [
    (('<origin xyz="0 0 -0.2"/>', '<origin xyz="nan 0 -0.2"/>'), "'nan 0 -0.2' is not three finite numbers"),
    (('lower="-1"', 'lower="-inf"'), "<limit lower='-inf'> is not a finite number"),
    (('<mass value="1"/>', '<mass value="-1"/>'), "<mass value='-1'> is not a mass"),
    (('<mass value="1"/>', '<mass value="heavy"/>'), "a number of its <inertial> is not a number"),
])
def test_an_invalid_mutation_is_one_located_error(tmp_path, edit, words):
    """What a mutation can break in a URDF ends in one located ROB-E003 (exit 2 from the CLI),
    not a nan pose, a crash in urdfdom or a model that loads with a negative mass."""
    from laban.backends.robots.urdf_tree import read_tree

    body = ('<robot name="r">\n<link name="a"><inertial><mass value="1"/>'
            '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>\n<link name="b"/>\n'
            '<joint name="j" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 -0.2"/>'
            '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>\n</robot>\n')
    p = tmp_path / "bad.urdf"
    p.write_text(body.replace(*edit))
    with pytest.raises(LabanError) as e:
        read_tree(p)
    assert words in str(e.value) and f"{p}:" in str(e.value)


def test_mimic_joints_in_a_cycle_are_a_located_error(tmp_path):
    from laban.backends.robots.urdf_tree import read_tree

    joints = "".join(f'<joint name="j{k}" type="revolute"><parent link="l{k}"/><child link="l{k + 1}"/>'
                     f'<mimic joint="j{(k + 1) % 2}"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>\n'
                     for k in range(2))
    p = tmp_path / "cycle.urdf"
    p.write_text(f'<robot name="r">\n<link name="l0"/><link name="l1"/><link name="l2"/>\n{joints}</robot>\n')
    with pytest.raises(LabanError, match=r"cycle \(j0 -> j1 -> j0\)"):
        read_tree(p)
