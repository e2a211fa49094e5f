"""Robots as data: the URDF reader, `robots init` / `inspect`, one-arm robots, the
robot.toml keys for what a URDF gets wrong, and every failure mode as a located error."""

from __future__ import annotations

import shutil
from dataclasses import replace
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from laban.backends.robots import get_robot, load_robot
from laban.backends.robots.anatomy import analyse
from laban.backends.robots.description import example_robot_data_dir
from laban.backends.robots.urdf_tree import read_tree
from laban.compiler.ir import Score, Symbol
from laban.lang.directions import Direction
from laban.lang.errors import LabanError, Span

ROOT = Path(__file__).resolve().parents[1]
ONEARM = ROOT / "tests" / "fixtures" / "backends" / "onearm" / "robot.toml"
PEPPER = ROOT / "backends" / "robots" / "pepper" / "robot.toml"


def erd(rel: str) -> Path:
    p = example_robot_data_dir() / rel
    assert p.is_file(), f"{rel} is not in example-robot-data (pyproject pins the version that has it)"
    return p


def _edit(tmp_path: Path, src: Path, old: str, new: str) -> Path:
    text = src.read_text()
    assert old in text
    out = tmp_path / "robot.toml"
    text = text.replace(old, new).replace('urdf = "pepper.urdf"', f'urdf = "{src.parent / "pepper.urdf"}"')
    text = text.replace('urdf = "../../../../backends/robots/pepper/pepper.urdf"',
                        f'urdf = "{ROOT / "backends" / "robots" / "pepper" / "pepper.urdf"}"')
    out.write_text(text)
    return out


# -- the URDF reader -------------------------------------------------------------------------


def test_bad_urdf_is_a_located_error(urdf_error):
    bad, err = urdf_error("bad.urdf", '<robot name="x">\n  <link name="a"/>\n  <joint name="j" type="revolute">\n'
                          '    <parent link="a"/><child link="nowhere"/>\n  </joint>\n</robot>\n')
    assert f"{bad}:3:" in err and "nowhere" in err
    bad, err = urdf_error("bad.urdf", '<robot name="x">\n  <link name="a">\n</robot>\n')
    assert f"{bad}:3:" in err and "not valid XML" in err


@pytest.mark.parametrize("body,line,words", [
    # pybullet's extensions: pinocchio's URDF reader refuses both, so laban says so first
    ('  <link name="a"/>\n  <link name="b"/>\n  <joint name="ball" type="spherical">\n'
     '    <parent link="a"/><child link="b"/>\n  </joint>\n', 4, ("'ball'", "'spherical'", "three revolute")),
    ('  <link name="a">\n    <collision><geometry><capsule radius="0.1" length="0.2"/></geometry></collision>\n'
     '  </link>\n', 2, ("'a'", "<capsule>", "cylinder")),
    # a name defined twice (else "0 root links", or a tree missing a branch); no link at all
    ('<link name="a"/>\n<link name="b"/>\n<link name="a"/>\n'
     '<joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint>\n', 4, ("link 'a' is defined twice",)),
    ('', 1, ("defines no <link>",)),
])
def test_what_urdf_does_not_define_is_a_located_error(tmp_path, body, line, words):
    bad = tmp_path / "ext.urdf"
    bad.write_text(f'<robot name="x">\n{body}</robot>\n')
    with pytest.raises(LabanError) as e:
        read_tree(bad)
    text = str(e.value)  # the hint is part of it
    assert f"{bad}:{line}:" in text and all(w in text for w in words), text


@pytest.mark.parametrize("name,text,line,words", [
    # a xacro file read as a URDF would lose every macro's links: the real cause, located
    ("arm.urdf.xacro", '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="x">\n  <link name="a"/>\n'
     '  <xacro:property name="l" value="0.3"/>\n</robot>\n', 3, ("<xacro:property>", "xacro arm.urdf.xacro > arm.urdf")),
    ("arm.urdf", '<robot name="x">\n  <link name="a"/>\n  <link name="b"/>\n  <joint name="j" type="fixed">\n'
     '    <parent link="a"/><child link="b"/><origin xyz="0 0 ${l}"/>\n  </joint>\n</robot>\n', 5,
     ("${l}", "> arm_expanded.urdf")),  # the hint never names the input as the output
    ("m.xml", '<mujoco model="m">\n</mujoco>\n', 1, ("<mujoco>", "not MJCF")),
])
def test_not_yet_a_urdf_is_a_located_error(tmp_path, name, text, line, words):
    bad = tmp_path / name
    bad.write_text(text)
    with pytest.raises(LabanError) as e:
        read_tree(bad)
    assert f"{bad}:{line}:" in str(e.value) and all(w in str(e.value) for w in words), str(e.value)


# -- anatomy on models laban does not bundle -----------------------------------------------------


def test_anatomy_one_arm_mobile_manipulator():
    an = analyse(read_tree(erd("tiago_description/robots/tiago.urdf")))
    assert set(an.arms) == {"right"}  # the arm hangs on the right at q = 0; no side word in its names
    assert an.head is not None and an.head.yaw and an.head.pitch
    assert an.torso_yaw is None and list(an.root_up) == [0.0, 0.0, 1.0]
    assert not any("hand" in j for j in an.arms["right"].output)


def test_anatomy_y_up_root():
    an = analyse(read_tree(erd("human_description/robots/human.urdf")))
    assert list(an.root_up) == [0.0, 1.0, 0.0]
    assert an.axes_torso[2] == (0.0, 1.0, 0.0)  # up in the thorax frame
    assert set(an.arms) == {"left", "right"}
    assert an.torso_yaw is not None


def test_anatomy_head_is_the_highest_head_like_chain():
    an = analyse(read_tree(erd("pr2_description/urdf/pr2.urdf")))  # a laser tilt mount sits lower
    assert an.head is not None and "head" in an.head.frame
    assert all("gripper" not in j and "finger" not in j for a in an.arms.values() for j in a.group)


# -- robots init ----------------------------------------------------------------------------------


def test_init_writes_a_valid_description_and_never_overwrites(tmp_path):
    from laban.backends.robots.init import init_robot

    rep = init_robot(erd("baxter_description/urdf/baxter.urdf"), tmp_path / "baxter")
    r = load_robot(rep.path)
    assert {"right_arm", "left_arm", "head"} <= set(r.segments)
    assert "head_yaw_only" in r.rewrite  # Baxter's head only pans
    assert r.collision_geometry in ("hull", "capsule", "urdf")
    assert all(why for _a, _b, why in r.ignore_contacts)
    # Baxter's URDF efforts cannot hold its arms straight out (its springs are not modelled):
    # said as a check, with a commented effort line; nothing is set.
    assert any("right_s1" in c and "counterbalance" in c for c in rep.check)
    assert "# effort = { right_s1 = " in rep.path.read_text() and not r.effort
    with pytest.raises(LabanError) as e:
        init_robot(erd("baxter_description/urdf/baxter.urdf"), tmp_path / "baxter")
    assert "not overwritten" in str(e.value)


def test_init_rest_rounds_inside_the_limits():
    from laban.backends.robots.init import _round_inside

    assert _round_inside(0.820305, 0.820305, 5.4629) == 0.8204  # round() would give 0.8203, below the limit
    assert _round_inside(5.46288, 0.8203, 5.462881) == 5.4628
    assert _round_inside(-0.12345678, -3.0, 3.0) == -0.1235


def test_cli_inspect_and_init_errors(tmp_path, capsys):
    from laban.cli import main

    assert main(["robots", "inspect", str(ROOT / "backends" / "robots" / "gesturebot" / "gesturebot.urdf")]) == 0
    out = capsys.readouterr().out
    assert "RShoulderPitch (revolute)" in out and "effort" in out
    assert main(["robots", "init", str(tmp_path / "missing.urdf"), "-o", str(tmp_path / "m")]) == 2
    assert "missing.urdf" in capsys.readouterr().err
    assert main(["robots", "init"]) == 2


# -- validation -----------------------------------------------------------------------------------


def test_one_set_of_joints_for_two_columns_is_an_error(tmp_path):
    t = _edit(tmp_path, PEPPER, 'left_arm = ["LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll"]',
              'left_arm = ["RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll"]')
    with pytest.raises(LabanError) as e:
        load_robot(t)
    assert "share" in str(e.value) and "one_arm" in str(e.value)


def test_one_arm_needs_the_rule(tmp_path):
    t = _edit(tmp_path, ONEARM, 'rewrite = ["one_arm", ', 'rewrite = [')
    with pytest.raises(LabanError) as e:
        load_robot(t)
    assert "one_arm" in str(e.value) and "left_arm" in str(e.value)


def test_group_that_cannot_move_its_segment_is_an_error(tmp_path):
    t = _edit(tmp_path, ONEARM, 'right_arm = ["RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll"]',
              'right_arm = ["LShoulderPitch"]')
    with pytest.raises(LabanError) as e:
        load_robot(t)
    assert "cannot move segment 'right_arm'" in str(e.value)


def test_effort_override_root_up_and_geometry_keys(tmp_path):
    t = _edit(tmp_path, ONEARM, "[joints]\n", '[joints]\neffort = { RShoulderPitch = 9.5 }\n')
    text = t.read_text().replace("[frames]\n", "[frames]\nroot_up = [0, 1, 0]\n")
    text += '\n[collision]\ngeometry = "urdf"\nfallback = "sphere"\n'
    t.write_text(text)
    r = load_robot(t)
    assert r.effort == {"RShoulderPitch": 9.5} and r.root_up == (0.0, 1.0, 0.0)
    import re

    joint = re.search(r'<joint name="RShoulderPitch".*?</joint>', r.urdf_text(), re.S).group(0)
    assert 'effort="9.5"' in joint
    from laban.backends.simmodel import build_model

    sm = build_model(r)
    assert np.allclose(sm.model.opt.gravity, [0.0, -9.81, 0.0])
    assert sm.geometry.startswith("urdf")
    t.write_text(text.replace('geometry = "urdf"', 'geometry = "meshes"'))
    with pytest.raises(LabanError) as e:
        load_robot(t)
    assert "collision.geometry" in str(e.value) and "hull" in str(e.value)


def test_bad_inertia_is_repaired_and_reported():
    from laban.backends.robots.description import _fix_inertias, bad_inertias

    urdf = ('<robot name="x"><link name="a"><inertial><mass value="0.1"/>'
            '<inertia ixx="2e-8" iyy="3e-8" izz="4e-8" ixy="6e-8" ixz="1e-8" iyz="8e-9"/></inertial></link></robot>')
    assert bad_inertias(urdf) == ["a"]  # a negative principal moment (TIAGo's antennas have one)
    assert bad_inertias(urdf.replace('ixy="6e-8"', 'ixy="0"').replace('ixz="1e-8"', 'ixz="0"')) == []
    assert bad_inertias(_fix_inertias(urdf)) == []


# -- one_arm ----------------------------------------------------------------------------------


def _sym(start, dur, value, line):
    return Symbol(start, dur, Direction.parse(value), Span("t.lab", line, 1, line, 6))


def test_one_arm_moves_the_missing_arm_when_free_and_drops_it_when_busy():
    from laban.backends.compile import compile_score

    s = Score("t", columns={
        "right_arm": (_sym(0, 4, "forward middle", 1),),
        "left_arm": (_sym(2, 4, "left high", 2), _sym(8, 4, "left middle", 3)),
    })
    t = compile_score(s, get_robot(ONEARM))
    by_code = {}
    for d in t.diagnostics:
        by_code.setdefault(d.code, []).append(d)
    assert [d.span.line for d in by_code["ROB-N008"]] == [2]  # overlaps the right arm's own symbol
    assert [d.span.line for d in by_code["ROB-N007"]] == [3]  # the right arm is free: performed, mirrored
    assert "right middle" in by_code["ROB-N007"][0].message
    assert t.fidelity["moved"] == 1 and t.fidelity["dropped"] == 1
    moved = [e for e in t.fidelity["per_symbol"] if e.get("performed_by")]
    assert moved[0]["performed_by"] == "right_arm" and moved[0]["error_deg"] < 10


# -- seeds ------------------------------------------------------------------------------------


def test_seeds_help_and_a_robot_outside_the_package(tmp_path):
    p = subprocess.run([sys.executable, "-m", "laban.backends.seeds", "--help"], capture_output=True, text=True)
    assert p.returncode == 0 and "robot.toml" in p.stdout
    d = tmp_path / "yaw"
    shutil.copytree(ROOT / "tests" / "fixtures" / "backends" / "yawbot", d)
    toml = d / "robot.toml"
    toml.write_text(toml.read_text().replace("../../../../backends", str(ROOT / "backends")))
    p = subprocess.run([sys.executable, "-m", "laban.backends.seeds", str(toml)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert (d / "seeds.json").is_file() and "upper-arm reach" in p.stdout


def test_continuous_joints_become_revolute_on_their_range():
    from laban.backends.robots.description import _continuous_as_revolute

    urdf = ('<robot name="x"><link name="a"/><link name="b"/><joint name="roll" type="continuous">'
            '<parent link="a"/><child link="b"/><limit effort="30" velocity="3.6"/></joint></robot>')
    out = _continuous_as_revolute(urdf)
    assert 'type="revolute"' in out and 'lower="-3.14159265"' in out and 'effort="30"' in out
    t = read_tree(Path("x.urdf"), out)
    assert t.joints["roll"].type == "revolute" and t.joints["roll"].effort == 30.0


# -- the loop on models laban does not bundle ---------------------------------------------------

LOOP = {  # model -> (arms, a few library gestures; the first verified, or the first n)
    "tiago_description/robots/tiago.urdf": (1, ("come", "nod")),
    "baxter_description/urdf/baxter.urdf": (2, ("come", "away")),
    "pr2_description/urdf/pr2.urdf": (2, ("nod", "come")),
    "human_description/robots/human.urdf": (2, ("away", "nod")),
    "kinova_description/robots/kinova.urdf": (1, ("deictic_there_h", "come")),  # a fixed-base arm on the midline
    # 10 N m of friction on the head pitch (tracking, before the controller fed it forward)
    "centauro_description/urdf/centauro.urdf": (2, ("sorry3", "hungry")),
}
ERD_SEEDS = ROOT / "tests" / "fixtures" / "backends" / "erd_seeds"


@pytest.mark.parametrize("model", sorted(LOOP))
def test_init_compile_verify_loop(model, tmp_path, monkeypatch, shared_pieces):
    """init -> compile -> verify on a model laban does not bundle, with the description
    init wrote (no edits). The seed tables of these descriptions are fixtures (keyed by the
    fingerprint: a changed draft rebuilds its table, slower but the same test)."""
    from laban.backends.compile import compile_score
    from laban.backends.robots.init import init_robot
    from laban.backends.verify import verify_gesture
    from laban.compiler.pipeline import load_score

    cache = tmp_path / "cache"
    if ERD_SEEDS.is_dir():
        shutil.copytree(ERD_SEEDS, cache / "seeds")
    shared_pieces(cache)
    monkeypatch.setenv("LABAN_CACHE_DIR", str(cache))
    arms, gestures = LOOP[model]
    rep = init_robot(erd(model), tmp_path / "robot")
    robot = get_robot(rep.path)
    assert sum(c in robot.segments for c in ("right_arm", "left_arm")) == arms
    for g in gestures:
        t = compile_score(load_score(g), robot)
        assert len(t.times) > 1 and np.all(np.isfinite(np.asarray(t.positions, float)))
    r = verify_gesture(gestures[0], robot)
    assert r.passed or r.failure_kind == "robot property", [d.message for d in r.diagnostics][:3]


# -- fewer limbs: a lone arm on a fixed base -------------------------------------------------


@pytest.mark.parametrize("model", ["so_arm_description/urdf/so100.urdf", "ur_description/urdf/ur5_robot.urdf"])
def test_anatomy_fixed_base_arm_is_z_up_on_the_midline(model):
    """A lone arm on a fixed base: up is the axis its base joint turns about (so100's arm
    roots sit at the base's -y edge: they said -y), and it stands on the midline (one arm,
    performing the left arm's symbols as written)."""
    an = analyse(read_tree(erd(model)))
    assert list(an.root_up) == [0.0, 0.0, 1.0] and "fixed base" in an.up_from
    assert an.midline and set(an.arms) == {"right"} and an.arms["right"].side_from == "midline"


def test_anatomy_side_arm_is_not_on_the_midline():
    """TIAGo's arm turns on a vertical joint near the middle, but to one side only."""
    an = analyse(read_tree(erd("tiago_description/robots/tiago.urdf")))
    assert not an.midline


def test_one_arm_rules_are_exclusive(tmp_path):
    t = _edit(tmp_path, ONEARM, 'rewrite = ["one_arm", ', 'rewrite = ["one_arm", "one_arm_midline", ')
    with pytest.raises(LabanError) as e:
        load_robot(t)
    assert "one_arm_midline" in str(e.value)


def test_one_arm_moves_the_forearm_with_its_upper_arm_and_midline_keeps_directions(tmp_path):
    """The missing arm's forearm goes with its upper arm (its moved upper arm does not make
    the present arm busy); one_arm_midline keeps the directions as written."""
    from laban.backends.compile import compile_score

    s = Score("t", columns={
        "left_arm": (_sym(0, 4, "left high", 1),),
        "left_forearm": (_sym(0, 4, "left middle", 2),),
    })
    for rule, want in (("one_arm", ("right high", "right middle")), ("one_arm_midline", ("left high", "left middle"))):
        t = compile_score(s, get_robot(_edit(tmp_path, ONEARM, 'rewrite = ["one_arm", ', f'rewrite = ["{rule}", ')))
        assert t.fidelity["moved"] == 2 and not t.fidelity.get("dropped"), rule
        moved = sorted(d.message for d in t.diagnostics if d.code == "ROB-N007")
        assert [f"as `{w}`" in m for m, w in zip(moved, want)] == [True, True], moved


def test_verify_reads_a_moved_symbol_under_the_arm_that_performs_it():
    """A moved symbol the present arm cannot reach is a note (VER-N106) under its fidelity
    status, not an error: verify looks it up under the column that performs it."""
    from laban.backends.compile import compile_score
    from laban.backends.verify import verify_trajectory

    robot = get_robot(ONEARM)
    s = Score("t", columns={"left_arm": (_sym(0, 4, "right high", 1),)})  # mirrored: across Pepper's body
    t = compile_score(s, robot)
    st = [e["status"] for e in t.fidelity["per_symbol"] if e.get("performed_by")]
    assert st == ["unreachable"]
    r = verify_trajectory(t, robot)
    per = [e for e in r.legibility["per_symbol"] if e["column"] == "right_arm"]
    assert [e["status"] for e in per] == ["unreachable"]
    assert not any(d.code == "VER-E106" for d in r.diagnostics)


def test_a_hand_is_not_an_arm(tmp_path):
    """A model that is a hand (like fingers branching from one palm) cannot gesture: init
    says so in one line, exit 2."""
    from laban.cli import main

    an = analyse(read_tree(erd("allegro_hand_description/urdf/allegro_right_hand.urdf")))
    assert not an.arms and "fingers of a hand" in an.hand
    assert main(["robots", "init", str(erd("allegro_hand_description/urdf/allegro_right_hand.urdf")),
                 "-o", str(tmp_path / "hand")]) == 2
    assert not (tmp_path / "hand" / "robot.toml").exists()


def test_fixed_base_arm_init_rest_when_no_candidate_is_reached(tmp_path):
    """z1's upper arm never points below its shoulder: no rest candidate is reached within
    20 deg, and init rests the arm as near one as it gets (free, holdable) rather than
    keeping the zero pose, where it lies folded on its base (link02 into link06)."""
    from laban.backends.robots.init import init_robot

    rep = init_robot(erd("z1_description/urdf/z1.urdf"), tmp_path / "z1")
    r = load_robot(rep.path)
    assert r.has_rule("one_arm_midline") and r.has_rule("no_head") and "right_arm" in r.segments
    assert any("as near" in g and "CHECK" in g for g in rep.guessed), rep.guessed
    assert any(abs(v) > 0.1 for j, v in r.rest.items() if j in r.groups["right_arm"])


def test_controller_gains_hold_their_bandwidth_away_from_rest():
    """Each joint's PD gains come from its largest inertia over the rest pose and sampled
    postures: a joint whose rest pose has a fraction of the inertia it moves in a gesture
    (a folded arm, a link along its roll axis) is not left soft there."""
    from laban.backends.simmodel import ControllerConfig, build_model

    robot = get_robot("pepper")
    rest_only = build_model(robot, ControllerConfig(gain_samples=0))
    sampled = build_model(robot)
    assert np.all(sampled.kp >= rest_only.kp * (1 - 1e-9))
    i = sampled.joints.index("RElbowYaw")  # the forearm's mass is off its axis only with the elbow bent
    assert sampled.kp[i] > 1.2 * rest_only.kp[i]
    # a joint the gestures move: its own inertia; a held one (the wrist): plus its coupling
    import mujoco

    m, d = rest_only.model, mujoco.MjData(rest_only.model)
    d.qpos[rest_only.qpos_adr] = [robot.rest.get(j, 0.0) for j in rest_only.joints]
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    Md = M[np.ix_(rest_only.dof_adr, rest_only.dof_adr)]
    w2 = (2 * np.pi * 8.0) ** 2
    for j, want in (("RShoulderPitch", "own"), ("RWristYaw", "coupled")):
        k = rest_only.joints.index(j)
        inertia = Md[k, k] if want == "own" else np.abs(Md[k]).sum()
        assert rest_only.kp[k] == pytest.approx(w2 * inertia, rel=1e-6), j
    assert np.abs(Md[rest_only.joints.index("RWristYaw")]).sum() > Md[rest_only.joints.index("RWristYaw")].max()
def test_start_rule_frees_a_start_deep_in_the_body(tmp_path, monkeypatch, shared_pieces):
    """TIAGo Pro's `place low` start puts an elbow 101 mm into its base. Tolerated (its
    contact the gesture's baseline), the moves out of it swept a front wheel: ROB-W007,
    verify `path`. The start pose rule (`auto`, what init's unedited robot.toml gets)
    judges the tolerated compile by the verifier's own simulation and contact count, and
    compiles it again with the start freed only when the verifier would fail it: either
    way the trajectory that comes out passes verify."""
    from laban.backends import startpose
    from laban.backends.compile import STAGES, Backend, compile_score, run_stages
    from laban.backends.robots.init import init_robot
    from laban.backends.trajectory import Keyframe, Trajectory
    from laban.backends.verify import verify_trajectory
    from laban.compiler.pipeline import load_score

    cache = tmp_path / "cache"
    shutil.copytree(ERD_SEEDS, cache / "seeds")
    shared_pieces(cache)
    monkeypatch.setenv("LABAN_CACHE_DIR", str(cache))
    rep = init_robot(erd("tiago_pro_description/robots/tiago_pro.urdf"), tmp_path / "robot")
    assert '# start = "auto"' in rep.path.read_text()  # the rule is the default: nothing to pick
    robot = get_robot(rep.path)
    assert robot.collision_start == "auto"
    score = load_score("thanks")
    b = Backend.of(robot)
    tolerated, d_tol = run_stages(replace(b, start_checked=False), score, STAGES[:-1])
    q_start = tolerated.staged.retimed.moves.solved.q_start
    assert startpose.start_touches(robot, b.kin, q_start)
    assert startpose.may_retry(robot, b.kin, q_start, d_tol)
    o_tol = _outcome(robot, tolerated, d_tol)
    assert not startpose.start_touches(robot, b.kin, b.kin.rest)  # init's rest is free
    # the rule's judge is the verifier's: the pairs it fails on the simulated motion
    traj, _ = run_stages(b, tolerated, STAGES[-1:])
    rep = verify_trajectory(traj, robot, score=score)
    assert o_tol.contacts == len(rep.collisions)
    t = compile_score(score, robot)
    if o_tol.contacts:  # the verifier fails the tolerated compile: the start is checked, freed
        assert any(d.code == "ROB-W008" and "start pose" in d.message for d in t.diagnostics)
    else:  # it passes it for contact (a commanded sweep under CONTACT_TOL simulated): kept
        assert t.positions == traj.positions
    r = verify_trajectory(t, robot, score=score)
    assert r.passed, [d.message for d in r.diagnostics][:3]

    # The sweeps the rule counts are the verifier's: measured on the sampled motion from
    # its first sample's contact (a move back to a start deep in the body, TIAGo Pro
    # `interesting`, was read off ROB-W007's depth, which the path check measures from the
    # move's end pose: 5 mm where the verifier failed it 11 mm past the start). Rest ->
    # the IK's deep start (an elbow 101 mm into the base) -> rest is one sweep; from the
    # deep start (the baseline) it is none, nor when a key frame is the deep pose itself.
    out = [b.kin.index[j] for j in robot.joints]
    rest, deep = b.kin.rest[out], q_start[out]
    T = np.arange(5) * 0.1
    sweep = np.array([rest, rest, deep, rest, rest])
    assert startpose.commanded_sweeps(robot, T, sweep, [0.0, 0.4]) == 1
    assert startpose.commanded_sweeps(robot, T, sweep, [0.0, 0.2, 0.4]) == 0  # the key pose's contact
    assert startpose.commanded_sweeps(robot, T, np.array([deep, rest, deep, rest, deep]), [0.0, 0.4]) == 0
    V = np.gradient(sweep, T, axis=0)
    assert startpose.outcome(robot, T, sweep, V, [0.0, 0.4], [])[1:] == (0, 0, 0.0)  # the compiler left nothing unfreed
    # rest -> the deep start -> rest, played: the rule counts the pairs the verifier fails
    rate = 50.0
    T = np.arange(int(3.0 * rate) + 1) / rate
    s = np.clip(np.minimum(T - 0.5, 2.5 - T), 0.0, 1.0)[:, None]  # 0 -> 1 (at 1.5 s) -> 0
    P = rest + (deep - rest) * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5)
    V = np.gradient(P, T, axis=0)
    n = startpose.simulated_contacts(robot, T, P, V)
    there = Trajectory(robot.name, "t", list(robot.joints), T.tolist(), P.tolist(), V.tolist(),
                       [Keyframe(0.0, tuple(P[0]), ())], [], {}, rate)
    assert n > 0 and n == len(verify_trajectory(there, robot).collisions)
    score = load_score("interesting")
    t = compile_score(score, robot)
    r = verify_trajectory(t, robot, score=score)
    assert r.passed, [d.message for d in r.diagnostics][:3]


def _outcome(robot, sampled, diags):
    from laban.backends import startpose

    return startpose.outcome(robot, sampled.times, sampled.positions, sampled.velocities,
                             [k.time for k in sampled.keyframes], diags)


def test_start_rule_prefers_fewer_then_shallower_unfreed_contacts():
    """The comparison of the two compiles (their outcomes: the pairs the verifier fails on
    the simulated motion, moves whose commanded motion sweeps past the baseline, unfreed
    contacts, their depth): fewer contacts the verifier fails win, then fewer sweeps, then
    fewer unfreed contacts (ROB-W005 key poses, ROB-W007 moves), then the shallower; a tie
    keeps the tolerated start."""
    from laban.backends.startpose import Outcome, prefer_checked, unfreed
    from laban.lang.errors import Diagnostic, Severity

    def w(code: str, depth: float | None = None) -> Diagnostic:
        return Diagnostic(code, Severity.WARNING, "x", None, extra={} if depth is None else {"depth_m": depth})

    assert unfreed([w("ROB-W007", 0.02), w("ROB-W005"), w("ROB-W008"), w("ROB-W006")]) == (2, 0.02)
    assert prefer_checked(Outcome(1, 1, 2, 0.02), Outcome(0, 1, 3, 0.05))  # the verifier passes it
    # a commanded sweep the simulation keeps under the verifier's threshold is no reason
    # (PR2 `quit`: checked, a return to the freed start fails; tolerated passes)
    assert not prefer_checked(Outcome(0, 1, 4, 0.006), Outcome(1, 1, 3, 0.011))
    assert prefer_checked(Outcome(1, 1, 2, 0.02), Outcome(1, 0, 1, 0.05))  # no sweep on the commanded motion
    assert prefer_checked(Outcome(1, 1, 2, 0.02), Outcome(1, 1, 1, 0.05))  # one left instead of two
    assert not prefer_checked(Outcome(1, 1, 1, 0.02), Outcome(1, 1, 2, 0.05))
    assert prefer_checked(Outcome(1, 1, 1, 0.05), Outcome(1, 1, 1, 0.02))
    assert not prefer_checked(Outcome(1, 1, 1, 0.02), Outcome(1, 1, 1, 0.02))


# -- what a URDF brings that the first models did not --------------------------------------------


def test_obj_collision_meshes_are_read(tmp_path):
    """Wavefront OBJ meshes (Alex's) are read like STL and COLLADA: without them the model
    fell back to capsules along the tree."""
    from laban.backends.capsules import link_clouds, read_mesh_vertices

    obj = tmp_path / "box.obj"
    obj.write_text("# a box\nmtllib box.mtl\nv 0 0 0\nv 0.1 0 0\n  v 0.1 0.2 0\nv 0 0.2 0.3\n"
                   "vn 0 0 1\nvt 0.5 0.5\nf 1 2 3\nf 1//1 3//1 4//1\n")
    v = read_mesh_vertices(obj)
    assert v.shape == (4, 3) and np.allclose(v.max(axis=0), [0.1, 0.2, 0.3])
    urdf = tmp_path / "m.urdf"
    urdf.write_text('<robot name="m"><link name="a"><collision><origin xyz="1 0 0"/><geometry>'
                    '<mesh filename="box.obj" scale="2 2 2"/></geometry></collision></link></robot>')
    assert np.allclose(link_clouds(urdf, {})["a"].max(axis=0), [1.2, 0.4, 0.6])


def _pepper_with(tmp_path: Path, old: str, new: str) -> Path:
    """Pepper's description on a copy of its URDF with ``old`` replaced by ``new``."""
    src = ROOT / "backends" / "robots" / "pepper"
    text = (src / "pepper.urdf").read_text()
    assert old in text
    (tmp_path / "pepper.urdf").write_text(text.replace(old, new))
    toml = (src / "robot.toml").read_text().replace("name = \"pepper\"", "name = \"frictionbot\"")
    (tmp_path / "robot.toml").write_text(toml)
    return tmp_path / "robot.toml"


def test_joint_friction_is_compensated_by_the_controller(tmp_path, monkeypatch):
    """A URDF's dry friction (MuJoCo frictionloss) is fed forward in the direction of the
    commanded velocity, as gravity is: Centauro's head pitch (10 N m of friction) lagged
    3.8 deg behind every move, 44 of 92 gestures failed for `tracking`."""
    import laban.backends.playback as pb
    from laban.backends.compile import compile_score
    from laban.backends.simmodel import ControllerConfig, build_model
    from laban.compiler.pipeline import load_score

    limit = '<limit lower="-0.706858" upper="0.637045" velocity="9.22756" effort="2.666"/>'
    robot = get_robot(_pepper_with(tmp_path, limit, limit + '\n    <dynamics friction="1.2"/>'))
    # the loop's gains from the inertia alone (the friction's own kp floor, which also
    # shrinks the lag, is tests/test_verify_robots_as_data.py's): the feed-forward's effect
    sm = build_model(robot, ControllerConfig(friction_deadband_rad=float("inf")))
    j = sm.joints.index("HeadPitch")
    assert sm.model.dof_frictionloss[sm.dof_adr[j]] == pytest.approx(1.2)
    traj = compile_score(load_score("nod"), robot)

    def worst_rms() -> float:
        res = pb.simulate(sm, traj)
        return float(np.degrees(np.sqrt(np.mean((res.q[:, j] - res.q_ref[:, j]) ** 2))))

    compensated = worst_rms()
    monkeypatch.setattr(pb, "friction_feedforward", lambda sm, qd: np.zeros_like(qd))
    uncompensated = worst_rms()
    assert compensated < 0.5 < uncompensated and compensated < uncompensated / 3, (compensated, uncompensated)


def test_a_link_without_inertial_is_massless_in_the_simulation(tmp_path):
    """A URDF link without ``<inertial>`` has no mass (the URDF spec; pinocchio, the
    compiler's dynamics, reads it so). MuJoCo by default gives such a link the mass of its
    collision shapes at 1000 kg/m^3: romeo_laas_small's wrists carry a 0.22 m cylinder and
    a 65 mm sphere as massless links, and its simulated hands weighed 2.7 kg instead of
    0.44 (165 kg of robot instead of 40.8): 78 gestures failed for `effort` at 0.6 N m
    wrists the URDF's hands never load past 0.33 N m. Here: Pepper's right wrist with such a
    sphere (it would weigh 1.15 kg)."""
    import pinocchio as pin

    from laban.backends.simmodel import build_model

    pad = ('<link name="r_pad"><collision><geometry><sphere radius="0.065"/></geometry></collision></link>\n'
           '  <joint name="r_pad_fixed" type="fixed"><parent link="r_wrist"/><child link="r_pad"/>'
           '<origin xyz="0.1 0 0" rpy="0 0 0"/></joint>\n</robot>')
    robot = get_robot(_pepper_with(tmp_path, "</robot>", pad))
    sm = build_model(robot)
    m = sm.model
    assert "r_pad" in sm.geom_body  # the sphere is a collision shape of the simulation
    assert m.body("r_pad").mass[0] <= 1e-4 * (1 + 1e-9)  # MuJoCo's mass floor (boundmass), no more
    urdf_mass = sum(i.mass for i in pin.buildModelFromXML(robot.urdf_text()).inertias)
    n_bodies = m.nbody - 1
    assert urdf_mass <= float(m.body_subtreemass[0]) <= urdf_mass + n_bodies * 1e-4 + 1e-9


def test_collision_start_key(tmp_path):
    r = get_robot(PEPPER)
    assert r.collision_start == "auto"  # the start pose rule, backends/startpose.py
    t = _edit(tmp_path, ONEARM, "[joints]\n", "[joints]\n")
    t.write_text(t.read_text() + '\n[collision]\nstart = "checked"\n')
    assert load_robot(t).collision_start == "checked"
    t.write_text(t.read_text().replace('start = "checked"', 'start = "free"'))
    with pytest.raises(LabanError) as e:
        load_robot(t)
    assert "collision.start" in str(e.value) and "auto, checked, tolerated" in str(e.value)


def test_return_to_the_start_retraces_a_free_way(pr2, monkeypatch):
    """PR2's hanging hands sit beside its wide base: a move back to `place low` from an arm
    held forward swept a gripper finger 10-15 mm through `base_link` whichever via point
    the search drew (verify: `path`). The via-point search now also starts from the arm's
    own poses elsewhere in the gesture (where its other moves begin and end: each reached
    and left free), so the return can go back the way the arm came out."""
    from laban.backends.motion import Move
    from laban.backends.paths import GESTURE_POSE_RAD, _gesture_poses
    from laban.backends.verify import verify_gesture

    q0, a, b = np.zeros(2), np.array([1.0, 0.5]), np.array([0.3, 0.2])
    out = Move("right_arm", np.array([0, 1]), 0.0, 1.0, q0.copy(), a.copy(), None)
    there = Move("right_arm", np.array([0, 1]), 1.0, 2.0, a.copy(), b.copy(), None)
    back = Move("right_arm", np.array([0, 1]), 2.0, 3.0, b.copy(), q0.copy(), None)
    other = Move("left_arm", np.array([2]), 0.0, 3.0, np.zeros(1), np.ones(1), None)
    for x in (out, there, back, other):
        x.w0, x.w1 = x.t0, x.t1
    got = _gesture_poses(back, [out, there, other], np.zeros(3))
    assert len(got) == 1 and np.allclose(got[0], a)  # the start and b are the move's own ends
    assert not _gesture_poses(back, [other], np.zeros(3)) and GESTURE_POSE_RAD > 0

    robot, cache = pr2
    monkeypatch.setenv("LABAN_CACHE_DIR", str(cache))
    r = verify_gesture("sleepy", robot)
    assert r.passed, [d.message for d in r.diagnostics][:3]


def test_a_hull_only_contact_beside_a_contact_the_meshes_confirm_is_the_body(pr2, monkeypatch):
    """PR2 `sorry2`'s `forward low` arms with crossed forearms put a gripper finger 60 mm
    into `base_link` (the meshes agree) and its fingertip 46 mm into laban's hull of it
    where the meshes are 2-6 mm in: the pose fails on the body whatever the hull of the
    fingertip does, so that contact is `body` too, not laban's `shape`. The torso lift at
    its lowest (0): the pose was measured when the simulation welded the held lift there
    whatever its rest (at init's mid-range rest the fingers stay above the base)."""
    from laban.backends.trajectory import Keyframe, Trajectory
    from laban.backends.verify import verify_trajectory

    robot, cache = pr2
    robot = replace(robot, rest={**robot.rest, "torso_lift_joint": 0.0})
    monkeypatch.setenv("LABAN_CACHE_DIR", str(cache))
    pose = {"head_tilt_joint": 0.7854, "l_shoulder_pan_joint": 0.0, "r_shoulder_pan_joint": 0.0, "l_shoulder_lift_joint": 0.7854, "l_upper_arm_roll_joint": 2.1864,
            "l_elbow_flex_joint": -1.0472, "l_forearm_roll_joint": -0.6854, "r_shoulder_lift_joint": 0.7854,
            "r_upper_arm_roll_joint": -2.1864, "r_elbow_flex_joint": -1.0474, "r_forearm_roll_joint": -2.0563}
    rest = np.array([robot.rest.get(j, 0.0) for j in robot.joints])
    q = np.array([pose.get(j, robot.rest.get(j, 0.0)) for j in robot.joints])
    rate, t_move, end = 50.0, 2.0, 2.5
    T = np.arange(int(end * rate) + 1) / rate
    s = np.clip(T / t_move, 0.0, 1.0)[:, None]
    P = rest + (q - rest) * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5)
    V = (q - rest) * (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / t_move
    sym = {"column": "left_arm", "value": "forward low", "line": 1, "col": 1}
    kfs = [Keyframe(0.0, tuple(P[0]), ()), Keyframe(t_move, tuple(P[int(t_move * rate)]), (sym,))]
    traj = Trajectory(robot.name, "test", list(robot.joints), T.tolist(), P.tolist(), V.tolist(), kfs, [], {}, rate)
    rep = verify_trajectory(traj, robot)
    cats = {r.category for r in rep.reasons}
    assert "shape" not in cats, [str(r) for r in rep.reasons if r.category == "shape"]
    tip = [r for r in rep.reasons if "into laban's convex hull of base_link there" in r.message]
    assert tip and all(r.category == "body" and "the links' own meshes too" in r.message for r in tip)


def test_init_names_placeholder_velocity_and_effort_limits(tmp_path):
    """Exporters write `velocity="0" effort="0"`: init says what the compiler does with them."""
    from types import SimpleNamespace

    from laban.backends.robots.init import _placeholder_limits

    urdf = tmp_path / "r.urdf"
    urdf.write_text('<robot name="r">\n  <link name="a"/>\n  <link name="b"/>\n  <link name="c"/>\n'
                    '  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>'
                    '<limit lower="-1" upper="1" effort="0" velocity="0"/></joint>\n'
                    '  <joint name="j2" type="revolute"><parent link="b"/><child link="c"/>'
                    '<limit lower="-1" upper="1" effort="5" velocity="2"/></joint>\n</robot>\n')
    said = _placeholder_limits(SimpleNamespace(tree=read_tree(urdf)))
    assert len(said) == 2 and "1 joint(s) with no velocity limit" in said[0] and "j1" in said[0]
    assert "no effort limit" in said[1] and "j2" not in " ".join(said)


def test_init_says_an_arm_the_urdf_locks_cannot_move(tmp_path):
    import re

    from laban.backends.robots.init import init_robot

    locked = tmp_path / "ur5_locked.urdf"
    locked.write_text(re.sub(r'lower="[-0-9.]+" upper="[-0-9.]+"', 'lower="0" upper="0"',
                             erd("ur_description/urdf/ur5_robot.urdf").read_text()))
    with pytest.raises(LabanError) as e:
        init_robot(locked, tmp_path / "out")
    assert f"{locked}:" in str(e.value) and "cannot move" in str(e.value) and "empty range" in str(e.value)
    assert not (tmp_path / "out" / "robot.toml").exists()


@pytest.mark.parametrize("yaw,forward", [(1.5707963, [0.0, 1.0, 0.0]), (-1.5707963, [0.0, -1.0, 0.0]),
                                         (3.14159265, [-1.0, 0.0, 0.0])])
def test_anatomy_a_model_drawn_facing_another_axis(tmp_path, yaw, forward):
    """A model whose root frame is turned (drawn facing +-y or -x): the arms' names and their
    shoulders say which way it faces, not the root's x axis."""
    import re

    src = erd("simple_humanoid_description/urdf/simple_humanoid.urdf")
    root = read_tree(src).root
    turned = tmp_path / "turned.urdf"
    turned.write_text(re.sub(r"(<robot[^>]*>)", r'\1<link name="turned_root"/><joint name="turn" type="fixed">'
                             f'<parent link="turned_root"/><child link="{root}"/><origin rpy="0 0 {yaw}"/></joint>',
                             src.read_text(), count=1))
    an = analyse(read_tree(turned))
    assert np.allclose(an.forward_world, forward, atol=1e-6), an.forward_world
    assert set(an.arms) == {"left", "right"}
    assert np.allclose(analyse(read_tree(src)).forward_world, [1.0, 0.0, 0.0])


def test_a_held_prismatic_joint_is_at_its_rest_in_the_simulation(tmp_path):
    """A prismatic joint no group drives (a torso lift, Stretch's lift and telescoping arm)
    is frozen in the simulation at its rest, like a revolute one: MuJoCo welded it at 0
    while the compiler's IK had it at the rest, so Stretch's verifier saw its wrist 0.55 m
    lower than the compiler did, on the base's wheel. Here: a pad on a prismatic joint under
    Pepper's right wrist, held at 0.08 m."""
    import mujoco

    from laban.backends.kinematics import kinematics_for
    from laban.backends.simmodel import build_model

    pad = ('<link name="r_pad"><inertial><mass value="0.01"/><origin xyz="0 0 0"/>'
           '<inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>\n'
           '  <joint name="r_pad_slide" type="prismatic"><parent link="r_wrist"/><child link="r_pad"/>'
           '<origin xyz="0.02 0 0" rpy="0.3 0.5 0.2"/><axis xyz="0 1 1"/>'
           '<limit lower="0" upper="0.1" effort="10" velocity="1"/></joint>\n</robot>')
    toml = _pepper_with(tmp_path, "</robot>", pad)
    toml.write_text(toml.read_text().replace("[joints.rest]\n", "[joints.rest]\nr_pad_slide = 0.08\n"))
    robot = get_robot(toml)
    assert "r_pad_slide" not in robot.driven_joints
    sm = build_model(robot)
    d = mujoco.MjData(sm.model)
    d.qpos[sm.qpos_adr] = [robot.rest.get(j, 0.0) for j in sm.joints]
    mujoco.mj_kinematics(sm.model, d)
    kin = kinematics_for(robot)
    kin.set_q(kin.rest)
    want = kin._frame("r_pad")[:3, 3]
    assert "r_pad_slide" in sm.frozen
    assert np.linalg.norm(d.body("r_pad").xpos - want) < 1e-6, (d.body("r_pad").xpos, want)


_STRETCH_LIKE = """<?xml version="1.0"?>
<robot name="lifter">
  <link name="base_link"><inertial><mass value="10"/><origin xyz="0 0 0.1"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
    <collision><origin xyz="0 0 0.1"/><geometry><box size="0.3 0.3 0.2"/></geometry></collision></link>
  <link name="mast"><inertial><mass value="1"/><origin xyz="0 0 0.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="mast_fixed" type="fixed"><parent link="base_link"/><child link="mast"/><origin xyz="0 0 0.2"/></joint>
  <link name="head_pan_link"/><link name="head_tilt_link"/>
  <joint name="head_pan" type="revolute"><parent link="mast"/><child link="head_pan_link"/>
    <origin xyz="0 0 1.0"/><axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="5" velocity="2"/></joint>
  <joint name="head_tilt" type="revolute"><parent link="head_pan_link"/><child link="head_tilt_link"/>
    <origin xyz="0.03 0 0.05"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="5" velocity="2"/></joint>
  <link name="lift_link"/><link name="arm_link"/><link name="wrist_yaw_link"/><link name="wrist_pitch_link"/>
  <link name="wrist_roll_link"/><link name="gripper_body"/>
  <link name="finger_left"/><link name="finger_right"/><link name="tip_left"/><link name="tip_right"/>
  <joint name="joint_lift" type="prismatic"><parent link="mast"/><child link="lift_link"/>
    <origin xyz="0.05 0 0"/><axis xyz="0 0 1"/><limit lower="0" upper="1.0" effort="100" velocity="0.3"/></joint>
  <joint name="joint_arm" type="prismatic"><parent link="lift_link"/><child link="arm_link"/>
    <origin xyz="0 -0.1 0"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.5" effort="100" velocity="0.3"/></joint>
  <joint name="joint_wrist_yaw" type="revolute"><parent link="arm_link"/><child link="wrist_yaw_link"/>
    <origin xyz="0.08 0 -0.03"/><axis xyz="0 0 1"/><limit lower="-1.7" upper="4" effort="10" velocity="2"/></joint>
  <joint name="joint_wrist_pitch" type="revolute"><parent link="wrist_yaw_link"/><child link="wrist_pitch_link"/>
    <origin xyz="-0.02 0 -0.03"/><axis xyz="-1 0 0"/><limit lower="-1.5" upper="0.5" effort="10" velocity="2"/></joint>
  <joint name="joint_wrist_roll" type="revolute"><parent link="wrist_pitch_link"/><child link="wrist_roll_link"/>
    <origin xyz="0.02 -0.02 -0.024"/><axis xyz="0 -1 0"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="gripper_fixed" type="fixed"><parent link="wrist_roll_link"/><child link="gripper_body"/>
    <origin xyz="0 -0.03 0"/></joint>
  <joint name="joint_gripper_finger_left" type="revolute"><parent link="gripper_body"/><child link="finger_left"/>
    <origin xyz="0.02 -0.04 0"/><axis xyz="0 0 1"/><limit lower="0" upper="0" effort="0" velocity="0"/></joint>
  <joint name="joint_gripper_finger_right" type="revolute"><parent link="gripper_body"/><child link="finger_right"/>
    <origin xyz="-0.02 -0.04 0"/><axis xyz="0 0 1"/><limit lower="0" upper="0" effort="0" velocity="0"/></joint>
  <joint name="tip_left_fixed" type="fixed"><parent link="finger_left"/><child link="tip_left"/><origin xyz="0 -0.19 0"/></joint>
  <joint name="tip_right_fixed" type="fixed"><parent link="finger_right"/><child link="tip_right"/><origin xyz="0 -0.19 0"/></joint>
</robot>
"""


def test_a_long_gripper_ends_an_arm_and_its_lift_rests_mid_range(tmp_path):
    """Stretch (hello-robot-stretch-urdf, SE3): a lift and a telescoping arm (prismatic)
    carry a 3-DOF wrist whose gripper reaches 0.23 m past it, more than the 30 % of the
    chain's length under which a subtree was a hand: the chain was not terminal, so no arm
    was found (ROB-E012). A subtree whose every actuated joint is a finger's (by its words,
    or locked) is a hand. The arm's prismatic joints its group does not drive rest
    mid-range, as a torso lift does (at 0 Stretch's wrist sits on its base)."""
    from laban.backends.robots.init import _trunk_rest

    urdf = tmp_path / "lifter.urdf"
    urdf.write_text(_STRETCH_LIKE)
    an = analyse(read_tree(urdf))
    assert set(an.arms) == {"right"}
    arm = an.arms["right"]
    assert "joint_wrist_yaw" in arm.group and not any("finger" in j for j in arm.output)
    assert _trunk_rest(an) == {"joint_lift": 0.5, "joint_arm": 0.25}


def test_an_undeclared_namespace_prefix_is_read_as_urdfdom_reads_it(tmp_path):
    """airo-models' UR5e writes ``<limit drake:acceleration="2.5" .../>`` without declaring
    ``xmlns:drake``: urdfdom and MuJoCo (tinyxml2) read it, ElementTree refused it
    ("unbound prefix", ROB-E003 from `robots init`). laban declares such prefixes first."""
    import xml.etree.ElementTree as ET

    from laban.backends.robots.packages import mesh_uris
    from laban.backends.robots.urdfxml import declare_prefixes

    toml = _pepper_with(tmp_path, '<joint name="RShoulderPitch" type="revolute">',
                        '<joint name="RShoulderPitch" type="revolute"><drake:note value="x"/>')
    urdf = tmp_path / "pepper.urdf"
    urdf.write_text(urdf.read_text().replace('<limit ', '<limit drake:acceleration="2.5" ', 1))
    with pytest.raises(ET.ParseError):
        ET.parse(urdf)
    assert declare_prefixes("<robot/>") == "<robot/>"
    assert 'xmlns:drake=' in declare_prefixes(urdf.read_text())
    robot = load_robot(toml)
    assert "RShoulderPitch" in robot.groups["right_arm"]
    assert isinstance(mesh_uris(urdf), dict)
    assert read_tree(urdf).joints["RShoulderPitch"].upper > 0


def test_a_lift_is_not_named_the_joint_that_turns_a_midline_arm(tmp_path):
    """Stretch 4 (hello-robot-stretch4-urdf, no head): its lone arm is on the midline by its
    wrist's yaw; init's note said 'its base joint lift_joint turns it about the vertical',
    a prismatic lift, which turns nothing."""
    text = _STRETCH_LIKE.replace('<link name="head_pan_link"/><link name="head_tilt_link"/>', "")
    for name in ("head_pan", "head_tilt"):
        start = text.index(f'<joint name="{name}"')
        text = text[:start] + text[text.index("</joint>", start) + len("</joint>"):]
    urdf = tmp_path / "lifter.urdf"
    urdf.write_text(text)
    an = analyse(read_tree(urdf))
    assert an.head is None and an.midline
    note = next(n for n in an.notes if "midline" in n)
    assert "joint_wrist_yaw turns it" in note and "joint_lift" not in note


def test_a_relative_visual_mesh_is_stripped_or_a_located_error(tmp_path):
    """airo-models' UR3e: primitive collision shapes and relative ``visual/*.obj`` meshes.
    init wrote no ``strip_meshes`` (it looked at collision meshes only), and placo, loading
    the URDF's text, crashed (ValueError 'Mesh visual/... could not be found', exit 3).
    init now strips when the URDF has any mesh; a robot.toml that does not gets the meshes by
    their absolute names, and one that names a missing file is a located ROB-E003."""
    from laban.backends.kinematics import Kinematics
    from laban.backends.robots.init import init_robot

    vis = '<visual><geometry><mesh filename="visual/wrist.obj"/></geometry></visual>'
    urdf = tmp_path / "lifter.urdf"
    urdf.write_text(_STRETCH_LIKE.replace('<link name="wrist_roll_link"/>',
                                          f'<link name="wrist_roll_link">{vis}</link>'))
    (tmp_path / "visual").mkdir()
    (tmp_path / "visual" / "wrist.obj").write_text("v 0 0 0\nv 0.01 0 0\nv 0 0.01 0\nf 1 2 3\n")
    rep = init_robot(urdf, tmp_path / "lifter")
    assert "strip_meshes = true" in rep.path.read_text()
    bad = rep.path.read_text().replace("strip_meshes = true", "strip_meshes = false")
    rep.path.write_text(bad)
    Kinematics(load_robot(rep.path))  # kept, the relative mesh is given to placo by its absolute name
    (tmp_path / "visual" / "wrist.obj").unlink()  # and one that is nowhere is a located error
    with pytest.raises(LabanError) as e:
        Kinematics(load_robot(rep.path))
    assert e.value.diagnostics[0].code == "ROB-E003" and "strip_meshes = true" in str(e.value)
