"""compile_gesture on real placo runs: IK accuracy, rewrite rules, timing, output formats."""

from __future__ import annotations

import csv
import re
import io
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from laban.backends.compile import compile_gesture
from laban.backends.robots import get_robot
from laban.backends.trajectory import Trajectory, assert_within_limits, check_limits
from laban.compiler.ir import Score, Symbol, Turn
from laban.lang.directions import Direction
from laban.lang.errors import LabanError
from laban.lang.spans import Span

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "tests" / "fixtures" / "backends"
D = Direction.parse


def sym(start, dur, value, line=1, col=1):
    v = D(value) if isinstance(value, str) else value
    return Symbol(start, dur, v, Span("t.lab", line, col, line, col + 5))


def score(**columns) -> Score:
    return Score("t", columns={c: tuple(v) for c, v in columns.items()})


def codes(traj: Trajectory) -> list[str]:
    return [d.code for d in traj.diagnostics]


def per_symbol(traj, column):
    return [e for e in traj.fidelity["per_symbol"] if e["column"] == column]


# -- IK accuracy ----------------------------------------------------------------------------


@pytest.mark.parametrize("robot,column,direction", [
    ("pepper", "left_arm", "left high"),
    ("pepper", "right_arm", "right_forward middle"),
    ("pepper", "head", "left_forward middle"),
    ("nao", "left_arm", "forward middle"),
    ("gesturebot", "right_arm", "right low"),
    ("romeo", "left_arm", "left_forward middle"),
    ("talos", "right_arm", "forward high"),
    ("icub", "left_arm", "left_forward middle"),
    ("g1", "right_arm", "forward middle"),
])
def test_reachable_direction_is_met(robot, column, direction):
    t = compile_gesture(score(**{column: [sym(0, 800, direction)]}), robot)
    (e,) = per_symbol(t, column)
    assert e["status"] == "ok"
    assert e["error_deg"] <= e["floor_deg"] + 1.0
    assert e["error_deg"] < 6.0
    assert check_limits(t, get_robot(robot)) == []


def test_forearm_pair_on_pepper():
    t = compile_gesture(score(left_arm=[sym(0, 1000, "left middle")], left_forearm=[sym(0, 1000, "left_forward high")]),
                        "pepper")
    for col in ("left_arm", "left_forearm"):
        (e,) = per_symbol(t, col)
        assert e["error_deg"] <= e["floor_deg"] + 1.0


def test_tie_break_keeps_redundant_joints_still():
    """Holding the same direction in consecutive key poses must not move Pepper's elbow yaw."""
    s = score(left_arm=[sym(0, 500, "forward middle"), sym(500, 500, "forward middle"), sym(1000, 500, "forward middle")],
              head=[sym(0, 300, "left middle"), sym(300, 400, "right middle"), sym(700, 800, "forward middle")])
    t = compile_gesture(s, "pepper")
    j = t.joints.index("LElbowYaw")
    vals = [k.positions[j] for k in t.keyframes[1:]]
    assert max(vals) - min(vals) < 1e-3


# -- rewrite rules, each on a robot that needs it ------------------------------------------


def test_forearm_follows_upper_arm_on_gesturebot():
    t = compile_gesture(score(left_arm=[sym(0, 600, "left high", 3, 7)], left_forearm=[sym(0, 600, "forward high", 3, 30)]),
                        "gesturebot")
    notes = [d for d in t.diagnostics if d.code == "ROB-N001"]
    assert len(notes) == 1 and (notes[0].span.line, notes[0].span.col) == (3, 30)
    (e,) = per_symbol(t, "left_forearm")
    assert e["status"] == "dropped"
    (u,) = per_symbol(t, "left_arm")
    assert u["error_deg"] < 1.0


def test_head_yaw_only_on_a_user_robot(tmp_path, monkeypatch):
    import laban.backends.seeds as seeds

    monkeypatch.setenv("LABAN_CACHE_DIR", str(tmp_path))  # its seed table is built on first use
    monkeypatch.setattr(seeds, "_TABLES", {})
    t = compile_gesture(score(head=[sym(0, 600, "left high", 2, 9)]), FIXTURES / "yawbot" / "robot.toml")
    d = [d for d in t.diagnostics if d.code == "ROB-N002"]
    assert d and "left middle" in d[0].message and d[0].span.line == 2
    assert t.joints == ["HeadYaw", "LShoulderPitch", "LShoulderRoll", "RShoulderPitch", "RShoulderRoll"]
    assert t.keyframes[-1].positions[0] == pytest.approx(math.pi / 2, abs=0.02)
    (e,) = per_symbol(t, "head")
    assert e["status"] == "unreachable"  # the pitch part cannot be performed
    assert list(tmp_path.glob("seeds/yawbot-*.json"))  # cached for the next process


def test_no_head_on_g1():
    t = compile_gesture(score(head=[sym(0, 500, "left middle")], right_arm=[sym(0, 500, "right middle")]), "g1")
    assert "ROB-N004" in codes(t)
    (e,) = per_symbol(t, "head")
    assert e["status"] == "dropped"


def test_torso_turn_goes_to_head_yaw_on_pepper():
    t = compile_gesture(score(torso=[sym(0, 1000, Turn(45.0), 4, 3)]), "pepper")
    assert "ROB-N005" in codes(t)
    j = t.joints.index("HeadYaw")
    assert t.keyframes[-1].positions[j] == pytest.approx(math.radians(45), abs=math.radians(1))


def test_torso_turn_drives_the_yaw_joint_on_talos():
    t = compile_gesture(score(torso=[sym(0, 1000, Turn(-30.0))], right_arm=[sym(0, 1000, "forward middle")]), "talos")
    assert "ROB-N005" not in codes(t)
    j = t.joints.index("torso_1_joint")
    assert t.keyframes[-1].positions[j] == pytest.approx(math.radians(-30), abs=1e-6)
    (e,) = per_symbol(t, "right_arm")  # the arm direction stays relative to the turned torso
    assert e["error_deg"] < 2.0


def test_torso_turn_beyond_range_is_clamped_then_spread_on_icub():
    lim = get_robot("icub").limits["torso_yaw"]
    big = math.degrees(lim.upper) + 30
    t = compile_gesture(score(torso=[sym(0, 1500, Turn(big))]), "icub")
    j = t.joints.index("torso_yaw")
    assert abs(t.keyframes[-1].positions[j]) == pytest.approx(lim.upper, abs=1e-6)
    neck = t.joints.index("neck_yaw")
    assert abs(t.keyframes[-1].positions[neck]) > math.radians(20)  # the remainder went to the head


def test_nearest_reachable_on_pepper():
    """Pepper's right upper arm cannot cross the body: the diagnostic names the substitute."""
    t = compile_gesture(score(right_arm=[sym(0, 800, "left_backward high", 5, 12)]), "pepper")
    d = [d for d in t.diagnostics if d.code == "ROB-W001"]
    assert len(d) == 1 and d[0].span.line == 5 and d[0].span.col == 12
    assert "nearest reachable direction" in d[0].message and d[0].extra["nearest"] == "place high"
    (e,) = per_symbol(t, "right_arm")
    assert e["status"] == "unreachable" and e["floor_deg"] > 10
    assert check_limits(t, get_robot("pepper")) == []


def test_place_middle_holds():
    t = compile_gesture(score(left_arm=[sym(0, 500, "left middle"), sym(500, 500, Direction.parse("place middle"))]),
                        "pepper")
    assert "ROB-W003" in codes(t)
    assert t.keyframes[-1].positions == t.keyframes[-2].positions


# -- timing ---------------------------------------------------------------------------------


@pytest.mark.parametrize("fast", ["right_arm", "left_arm"])
def test_too_fast_move_is_slowed_with_a_diagnostic(fast):
    """The warning points at the symbol of the move that is too fast (the other arm takes
    its time), whichever side it is."""
    slow = "left_arm" if fast == "right_arm" else "right_arm"
    side = fast.split("_")[0]
    s = score(**{fast: [sym(0, 60, f"{side} high", 7, 5)], slow: [sym(0, 1500, f"{slow.split('_')[0]} low", 3, 2)]})
    t = compile_gesture(s, "pepper")
    slowed = [d for d in t.diagnostics if d.code == "ROB-W002"]
    assert [(d.span.line, d.span.col) for d in slowed] == [(7, 5)]
    assert slowed[0].message.startswith(f"{fast} movement slowed from 0.06 s")
    assert t.duration > 0.2
    assert check_limits(t, get_robot("pepper")) == []


def test_holds_and_min_jerk_profile():
    s = score(left_arm=[sym(500, 1000, "left middle")])  # holds still for 0.5 s first
    t = compile_gesture(s, "pepper", rate=100)
    assert t.duration == pytest.approx(1.5)
    j = t.joints.index("LShoulderRoll")
    early = [p[j] for tt, p in zip(t.times, t.positions) if tt <= 0.5]
    assert max(early) - min(early) < 1e-9
    assert t.velocities[0][j] == 0 and t.velocities[-1][j] == pytest.approx(0, abs=1e-9)
    assert t.times[1] - t.times[0] == pytest.approx(0.01)


def test_target_duration_and_rate():
    s = score(left_arm=[sym(0, 1000, "left middle")])
    t = compile_gesture(s, "nao", target_duration=2.0, rate=20)
    assert t.duration == pytest.approx(2.0, abs=1e-6)
    assert len(t.times) == 41


@pytest.mark.parametrize("kwargs", [{"rate": 0}, {"rate": 1e6}, {"target_duration": -1}])
def test_bad_options(kwargs):
    with pytest.raises(LabanError):
        compile_gesture(score(left_arm=[sym(0, 500, "left middle")]), "pepper", **kwargs)


# -- outputs and the limit gate ---------------------------------------------------------------


@pytest.fixture(scope="module")
def traj() -> Trajectory:
    s = score(left_arm=[sym(0, 500, "left high"), sym(500, 500, "forward middle")],
              head=[sym(0, 1000, "right_forward middle")], right_forearm=[sym(0, 700, "forward middle")])
    return compile_gesture(s, "pepper")


def test_json_schema(traj):
    d = json.loads(traj.to_json())
    assert set(d) >= {"robot", "gesture", "joints", "times", "positions", "velocities", "keyframes", "diagnostics", "fidelity"}
    assert d["robot"] == "pepper" and len(d["joints"]) == 17
    assert len(d["positions"]) == len(d["times"]) == len(d["velocities"])
    assert all(len(r) == 17 for r in d["positions"])
    k = d["keyframes"][-1]
    assert set(k) == {"time", "positions", "symbols"} and k["symbols"]
    assert {"column", "value", "line", "col"} <= set(k["symbols"][0])
    f = d["fidelity"]
    assert {"mean_deg", "max_deg", "per_symbol"} <= set(f)
    assert d["diagnostics"], "the fixture's moves are too fast for Pepper: it has ROB-W002 warnings"
    assert all({"code", "severity", "message", "line", "col"} <= set(x) for x in d["diagnostics"])
    assert [(x["code"], x["line"], x["col"]) for x in d["diagnostics"]] == \
        [(g.code, g.span.line, g.span.col) for g in traj.diagnostics]
    assert Trajectory.from_dict(d).joints == traj.joints


def test_csv(traj):
    rows = list(csv.reader(io.StringIO(traj.to_csv())))
    assert rows[0] == ["time", *traj.joints]
    assert len(rows) == len(traj.times) + 1


def test_naoqi(traj):
    n = traj.to_naoqi()
    assert n["names"] == traj.joints
    assert len(n["angleLists"]) == len(n["timeLists"]) == len(traj.joints)
    for a, tl in zip(n["angleLists"], n["timeLists"]):
        assert len(a) == len(tl) and tl[0] > 0 and all(x < y for x, y in zip(tl, tl[1:]))


def test_check_limits_catches_violations(traj):
    robot = get_robot("pepper")
    assert check_limits(traj, robot) == []
    bad = Trajectory.from_dict(json.loads(traj.to_json()))
    j = bad.joints.index("HeadPitch")
    bad.positions[3][j] = 2.0
    bad.velocities[4][j] = 50.0
    kinds = {v.kind for v in check_limits(bad, robot)}
    assert kinds == {"position", "velocity"}
    with pytest.raises(LabanError) as e:
        assert_within_limits(bad, "pepper")
    assert e.value.diagnostics[0].code == "ROB-E005"
    # the compiler's gate checks its own arrays (what the lists were made of): the same answers
    arrays = tuple(np.array(x, dtype=float) for x in (bad.times, bad.positions, bad.velocities))
    assert check_limits(bad, robot, arrays=arrays) == check_limits(bad, robot)
    with pytest.raises(LabanError):
        assert_within_limits(bad, "pepper", arrays=arrays)
    bad.times[2] = bad.times[1]
    assert check_limits(bad, robot)[0].kind == "time"
    assert check_limits(bad, robot, arrays=(np.array(bad.times), *arrays[1:]))[0].kind == "time"


def test_samples_set_as_arrays_read_as_lists(traj):
    """A trajectory made of arrays (the compiler's) reads as the lists their tolist() makes;
    the limit gate checks the arrays while no list was read, and the lists once one was
    (a list changed in place is what gets checked)."""
    robot = get_robot("pepper")
    T, P, V = (np.array(x, dtype=float) for x in (traj.times, traj.positions, traj.velocities))
    j = traj.joints.index("HeadPitch")
    P[3, j] = 2.0
    t = Trajectory(traj.robot, traj.gesture, list(traj.joints), T, P, V, traj.keyframes, [], {}, traj.rate)
    assert t.sample_arrays()[1] is P  # not converted
    assert [(v.kind, v.joint) for v in check_limits(t, robot)] == [("position", "HeadPitch")]
    assert type(t.positions) is list and t.positions == P.tolist() and type(t.positions[3][j]) is float
    assert t.__dict__["positions"] is t.positions  # made once
    t.positions[3][j] = traj.positions[3][j]
    assert check_limits(t, robot) == []  # the list as changed, not the array it was made of
    assert t.sample_arrays()[1] is not P and t.sample_arrays()[1][3, j] == traj.positions[3][j]
    assert Trajectory.from_dict(json.loads(t.to_json())).to_json() == t.to_json()


def test_unknown_robot_in_compile():
    with pytest.raises(LabanError) as e:
        compile_gesture(score(), "robbie")
    assert "pepper" in e.value.diagnostics[0].hint


def test_empty_score():
    t = compile_gesture(score(), "pepper")
    assert t.times == [0.0] and check_limits(t, get_robot("pepper")) == []


# -- self-collision (models with collision shapes) --------------------------------------------


def _hand_in_the_belly():
    return score(right_arm=[sym(0, 300, "forward low")], right_forearm=[sym(0, 300, "left low", 9, 40)])


def test_hand_in_the_belly_is_tilted_off_and_reported_blocked():
    t = compile_gesture(_hand_in_the_belly(), "pepper")
    assert not [d for d in t.diagnostics if d.code == "ROB-W005"]
    w = [d for d in t.diagnostics if d.code == "ROB-W008" and d.extra["column"] == "right_forearm"]
    assert w and w[0].span.line == 9 and 0.5 < w[0].extra["extra_deg"] <= 15.5
    fo = [e for e in t.fidelity["per_symbol"] if e["column"] == "right_forearm"]
    assert fo[0]["status"] == "blocked" and t.fidelity["blocked"] >= 1
    assert check_limits(t, get_robot("pepper")) == []


def test_self_collision_warned_where_the_description_forbids_a_tilt(tmp_path):
    import shutil

    src = get_robot("pepper").path.parent
    for f in src.iterdir():
        shutil.copy(f, tmp_path / f.name)
    toml = tmp_path / "robot.toml"
    toml.write_text(re.sub(r"collision_tilt_deg = [0-9.]+", "collision_tilt_deg = 0.0", toml.read_text()))
    r = get_robot(str(toml))
    t = compile_gesture(_hand_in_the_belly(), r)
    w = [d for d in t.diagnostics if d.code == "ROB-W005"]
    assert w and "torso" in w[0].message and w[0].span.line == 9
    assert not [d for d in t.diagnostics if d.code == "ROB-W008"]
    assert check_limits(t, r) == []


@pytest.mark.parametrize("robot", ["pepper", "nao", "gesturebot"])
def test_rest_and_open_arms_do_not_collide(robot):
    from laban.backends.contact import contact_model_for
    from laban.backends.kinematics import kinematics_for

    r = get_robot(robot)
    k = kinematics_for(r)
    cm = contact_model_for(r, k.joint_names)
    assert cm.active and not cm.beyond(k.rest, {})  # nothing deeper than the tolerance at rest, even with no baseline
    t = compile_gesture(score(right_arm=[sym(0, 800, "right middle")], left_arm=[sym(0, 800, "left middle")]), robot)
    assert "ROB-W005" not in codes(t)


def test_head_pitch_only_on_a_user_robot(tmp_path, monkeypatch):
    import laban.backends.seeds as seeds

    monkeypatch.setenv("LABAN_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(seeds, "_TABLES", {})
    t = compile_gesture(score(head=[sym(0, 600, "left_forward low", 4, 9)]), FIXTURES / "nodbot" / "robot.toml")
    d = [d for d in t.diagnostics if d.code == "ROB-N003"]
    assert d and "`forward low`" in d[0].message and d[0].span.line == 4
    j = t.joints.index("HeadPitch")
    assert t.keyframes[-1].positions[j] > 0.4  # nods down (pitch limit 0.61 rad)
    assert t.keyframes[-1].positions[t.joints.index("HeadYaw")] == 0.0


def test_absurdly_long_gesture_is_an_error_not_gigabytes():
    with pytest.raises(LabanError) as e:
        compile_gesture(score(left_arm=[sym(0, 10**10, "left middle")]), "pepper")
    assert e.value.diagnostics[0].code == "ROB-E008"


def test_concurrent_compiles_agree():
    """The gesture service compiles from several threads: each gets its own solver."""
    from concurrent.futures import ThreadPoolExecutor

    scores = [score(left_arm=[sym(0, 500, d)], head=[sym(0, 500, "right_forward middle")])
              for d in ("left high", "forward middle", "left_forward low", "place high")] * 3
    serial = [compile_gesture(s, "pepper").keyframes[-1].positions for s in scores]
    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads often: a shared solver then visibly corrupts poses
    try:
        with ThreadPoolExecutor(4) as ex:
            parallel = list(ex.map(lambda s: compile_gesture(s, "pepper").keyframes[-1].positions, scores))
    finally:
        sys.setswitchinterval(old)
    for a, b in zip(serial, parallel):
        assert a == pytest.approx(b, abs=1e-6)


def test_keyframes_lie_on_the_trajectory(traj):
    import numpy as np

    t = compile_gesture(score(left_arm=[sym(0, 500, "left high"), sym(500, 500, "forward middle")],
                              right_forearm=[sym(0, 700, "forward middle")]), "pepper", rate=1000)
    times = np.array(t.times)
    for k in t.keyframes:
        i = int(np.argmin(np.abs(times - k.time)))
        assert abs(times[i] - k.time) <= 0.0005 + 1e-9
        assert np.allclose(t.positions[i], k.positions, atol=5e-3)
