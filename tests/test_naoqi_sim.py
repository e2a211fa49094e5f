"""`laban naoqi-sim`: NAOqi's argument forms (pure), the simulated robot over real qi
messaging (PyPI `qi`: a standalone session on loopback), the edge runtime's naoqi driver
end to end against it, and a plain-qi script for a real Pepper run unchanged."""

from __future__ import annotations

import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from laban.backends.naoqi_sim.interpolation import interpolation_paths, speed_paths
from laban.backends.naoqi_sim.joints import JointCatalog, NaoqiError
from laban.backends.naoqi_sim.speech import estimate_timing, parse_tagged
from laban.backends.robots import get_robot

import qi  # the dev extra installs the qi SDK (laban[naoqi])

ROOT = Path(__file__).resolve().parents[1]
PEPPER = ("HeadYaw", "HeadPitch", "LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll", "LWristYaw", "LHand",
          "RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll", "RWristYaw", "RHand", "HipRoll", "HipPitch",
          "KneePitch")


@pytest.fixture(scope="module")
def cat():
    return JointCatalog.for_robot(get_robot("pepper"), PEPPER)


# -- argument forms (no simulator) --------------------------------------------------------------


def test_chains_and_body(cat):
    assert cat.expand("ALMotion", "m", "LArm") == ["LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll",
                                                   "LWristYaw", "LHand"]
    assert cat.expand("ALMotion", "m", "Head") == ["HeadYaw", "HeadPitch"]
    assert cat.expand("ALMotion", "m", "Leg") == ["HipRoll", "HipPitch", "KneePitch"]
    assert cat.expand("ALMotion", "m", "Body") == list(PEPPER)
    assert cat.expand("ALMotion", "m", ["HeadYaw", "RArm"])[:2] == ["HeadYaw", "RShoulderPitch"]


def test_nao_has_two_legs():
    r = get_robot("nao")
    nao = JointCatalog.for_robot(r, tuple(j for j in r.model_joints if j not in r.mimic))
    assert set(nao.chains()) == {"Head", "LArm", "RArm", "LLeg", "RLeg"}
    assert "LKneePitch" in nao.expand("ALMotion", "m", "LLeg")


@pytest.mark.parametrize("names,angles,times,message", [
    ("Foo", 1.0, 1.0, "Unknown joint or chain name 'Foo'"),
    (["HeadYaw", "HeadPitch"], [1.0], [1.0, 2.0], "1 entries for 2 joints"),
    ("HeadYaw", [0.1, 0.2], [1.0], "2 angles for 1 times"),
    ("HeadYaw", [0.1, 0.2], [1.0, 1.0], "strictly increasing"),
    ("HeadYaw", [0.1], [0.0], "positive"),
    ("HeadYaw", "a", 1.0, "finite number"),
    ([], 1.0, 1.0, "non-empty list"),
])
def test_bad_interpolation_calls_name_the_problem(cat, names, angles, times, message):
    with pytest.raises(NaoqiError) as e:
        interpolation_paths(cat, "angleInterpolation", names, angles, times, True, 0.0, dict.fromkeys(PEPPER, 0.0))
    assert str(e.value).startswith("ALMotion::angleInterpolation\n\t") and message in str(e.value)


def test_argument_forms_clip_relative_and_shared_times(cat):
    cur = dict.fromkeys(PEPPER, 0.0)
    cur["HeadYaw"] = 0.3
    # one joint, a list of keys; clipped to the URDF range like NAOqi
    (p,) = interpolation_paths(cat, "a", "HeadPitch", [0.2, 5.0], [0.5, 1.0], True, 10.0, cur)
    assert p.times.tolist() == [10.0, 10.5, 11.0] and p.angles[-1] == pytest.approx(cat.upper[1])
    # relative, one time list shared by two joints
    a, b = interpolation_paths(cat, "a", ["HeadYaw", "HeadPitch"], [[0.1, 0.2], [0.1, 0.2]], [0.5, 1.0], False, 0.0, cur)
    assert a.angles.tolist() == pytest.approx([0.3, 0.4, 0.5]) and b.angles.tolist() == pytest.approx([0.0, 0.1, 0.2])
    # the monotone cubic stays between keys (no overshoot beyond the last key)
    qs = [a.at(t)[0] for t in np.linspace(0, 1, 101)]
    assert min(qs) >= 0.3 - 1e-12 and max(qs) <= 0.5 + 1e-12
    # with speed: the slowest joint sets the time, at the fraction of its velocity limit
    paths = speed_paths(cat, "setAngles", ["HeadYaw", "HeadPitch"], [1.3, 0.0], 0.5, 0.0, cur)
    vmax = cat.velocity[0] * 0.5
    assert [p.end for p in paths] == pytest.approx([1.5 * 1.0 / vmax] * 2)
    peak = max(abs(paths[0].at(t)[1]) for t in np.linspace(0, paths[0].end, 400))
    assert peak <= vmax * 1.0001


def test_bookmarks_in_text():
    t = parse_tagged("Hello \\mrk=1\\ there, my \\rspd=200\\ good \\mrk=2\\ friend \\mrk=3\\")
    assert t.words == ("Hello", "there", "my", "good", "friend") and t.marks == (("1", 1), ("2", 4), ("3", 5))
    timing = estimate_timing(t, wpm=150)
    marks = dict(timing.marks)
    assert 0 < marks["1"] < marks["2"] < marks["3"] == pytest.approx(timing.duration)


# -- the simulator over real qi -----------------------------------------------------------------


@pytest.fixture(scope="module")
def sim():
    from laban.backends.naoqi_sim import NaoqiSim

    s = NaoqiSim("pepper", listen="tcp://127.0.0.1:0", realtime=True)
    yield s
    s.close()


@pytest.fixture(scope="module")
def session(sim):
    s = qi.Session()
    s.connect(sim.url)
    yield s
    s.close()


def test_motion_over_qi(session):
    m = session.service("ALMotion")
    m.angleInterpolation(["HeadYaw"], [[0.4]], [[0.4]], True)
    assert m.getAngles("HeadYaw", True)[0] == pytest.approx(0.4, abs=0.02)
    fut = m.angleInterpolationWithSpeed("Head", [0.0, 0.1], 0.8, _async=True)
    assert m.getAngles("HeadPitch", False)[0] < 0.1  # the call is running: other calls are served
    fut.value()
    assert m.getAngles("Head", True) == pytest.approx([0.0, 0.1], abs=0.05)  # tracking: within 3 deg
    m.changeAngles("HeadYaw", 0.2, 0.5)
    time.sleep(0.5)
    assert m.getAngles("HeadYaw", True)[0] == pytest.approx(0.2, abs=0.02)
    assert m.moveIsActive() is False and len(m.getLimits("LArm")) == 6


def test_bad_calls_get_naoqi_errors_and_the_simulator_lives_on(session):
    m = session.service("ALMotion")
    for call in (lambda: m.angleInterpolation("Nose", 0.1, 1.0, True),
                 lambda: m.angleInterpolation(["HeadYaw", "HeadPitch"], [[0.1, 0.2]], [[1.0]], True),
                 lambda: m.angleInterpolation("HeadYaw", [0.1, 0.2], [1.0, 0.5], True),
                 lambda: m.setStiffnesses("LArm", [1.0, 1.0]),
                 lambda: session.service("ALRobotPosture").goToPosture("Handstand", 0.5),
                 lambda: m.setAngles("HeadYaw", 0.1, 2.0)):
        with pytest.raises(RuntimeError, match=r"AL\w+::\w+"):
            call()
    assert len(m.getAngles("Body", True)) == len(PEPPER)


def test_bookmarks_raise_memory_events_at_their_times(session, sim):
    tts, mem = session.service("ALTextToSpeech"), session.service("ALMemory")
    got = []
    sub = mem.subscriber("ALTextToSpeech/CurrentBookMark")
    link = sub.signal.connect(lambda v: got.append((v, sim.body.now())))
    t0 = sim.body.now()
    tts.say("Would you like \\mrk=1\\ some coffee \\mrk=2\\ now?")
    sub.signal.disconnect(link)
    spoken = sim.tts.spoken[-1]
    assert [v for v, _ in got] == [1, 2]
    marks = dict(spoken["marks"])
    for v, t in got:  # each event on the simulation clock, at the mark's time in the speech
        assert t - spoken["start"] == pytest.approx(marks[str(v)], abs=0.06)
    assert sim.body.now() - t0 >= spoken["duration"] - 0.03


def test_posture_and_stiffness(session):
    p, m = session.service("ALRobotPosture"), session.service("ALMotion")
    assert "Crouch" in p.getPostureList() and p.goToPosture("StandZero", 1.0)
    assert max(abs(x) for x in m.getAngles("Head", True)) < 0.03
    m.setStiffnesses("Head", 0.0)
    assert m.getStiffnesses("Head") == [0.0, 0.0]
    m.wakeUp()
    assert m.robotIsWakeUp() and m.getStiffnesses("Body") == [1.0] * len(PEPPER)


# -- the edge runtime's naoqi driver, end to end --------------------------------------------------


def test_edge_naoqi_driver_performs_on_the_simulator(sim):
    from laban.backends.runtime import EdgeRuntime
    from laban.backends.runtime.drivers import NaoqiDriver

    rt = EdgeRuntime("pepper", warm=False)
    p = rt.perform("Hello", word_times=[("Hello", 0.0, 0.5)])  # speech waits for the preparation
    assert p.schedule.speech_start > 0
    n0 = len(sim.body.events)
    with NaoqiDriver(sim.url) as driver:
        rt.play(p, driver)
    events = sim.body.events[n0:]
    kinds = [e.kind for e in events]
    assert kinds.index("angleInterpolation") < kinds.index("say")  # motion first, as scheduled
    gesture = [e for e in events if e.kind == "angleInterpolation"][-1]  # the first call: the start pose
    say = next(e for e in events if e.kind == "say")
    # the driver issued the two calls the schedule's offset apart (wall clock: what it controls)
    assert say.wall - gesture.wall == pytest.approx(p.schedule.speech_start - p.schedule.motion_start, abs=0.08)
    t_motion = gesture.t
    # the recorded joint motion is the compiled trajectory, within the verifier's tracking tolerance
    lg = sim.body.log()
    tr = p.trajectory
    cols = [lg["joints"].index(j) for j in tr.joints]
    want = np.asarray(tr.positions)
    got = np.stack([np.interp(t_motion + np.asarray(tr.times), lg["times"], lg["q"][:, c]) for c in cols], axis=1)
    err = np.degrees(np.abs(got - want))
    rms = np.sqrt((err ** 2).mean(axis=0))
    assert rms.max() < 1.0 and err.max() < 3.0, (tr.joints[int(rms.argmax())], rms.max(), err.max())
    assert np.ptp(want, axis=0).max() > 0.2  # the gesture did move
    # the text went to ALTextToSpeech with a NAOqi bookmark before each word
    spoken = sim.tts.spoken[-1]
    assert spoken["text"].split() == p.text.split() and len(spoken["marks"]) == len(p.text.split())


# -- a script for a real Pepper, unchanged ----------------------------------------------------------


def _doc_script() -> str:
    text = (ROOT / "docs" / "naoqi_sim.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    script = next(b for b in blocks if "qi.Session()" in b)
    assert "laban" not in script  # plain NAOqi: nothing of laban's
    return script


def test_a_plain_qi_script_runs_unchanged(sim, tmp_path):
    path = tmp_path / "hello_pepper.py"
    path.write_text(_doc_script(), encoding="utf-8")
    port = sim.url.rsplit(":", 1)[1]
    r = subprocess.run([sys.executable, str(path), "--ip", "127.0.0.1", "--port", port],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "bookmark 1" in r.stdout and "done" in r.stdout
    assert any(s["text"].startswith("Hello, I am") for s in sim.tts.spoken)


def test_cli_reports_a_bad_listen_address():
    r = subprocess.run([sys.executable, "-m", "laban.cli", "naoqi-sim", "--listen", "udp://x", "--duration", "0"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "tcp://HOST:PORT" in r.stderr and "Traceback" not in r.stderr


def test_bookmark_times_come_from_espeak_ng_when_installed():
    from laban.backends.naoqi_sim.speech import speech_timing
    from laban.backends.runtime import espeak

    if not espeak.available():
        pytest.skip(f"espeak-ng: {espeak.unavailable_reason()}")
    t = parse_tagged("Would you like \\mrk=1\\ some coffee \\mrk=2\\ before we leave? \\mrk=3\\")
    timing = speech_timing(t)
    marks = dict(timing.marks)
    assert timing.source == "espeak-ng" and timing.wav[:4] == b"RIFF"
    assert 0 < marks["1"] < marks["2"] < marks["3"] == pytest.approx(timing.duration)
    assert len(timing.word_starts) == len(t.words)
    # the mark before "some" fires at that word's onset in the audio
    assert marks["1"] == pytest.approx(timing.word_starts[3], abs=0.03)
