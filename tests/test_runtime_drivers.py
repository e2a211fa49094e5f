"""Drivers: JSON lines, naoqi (errors here; played over real qi in test_naoqi_sim.py), MuJoCo
(real-time playback on the verification model), and the driver registry."""

from __future__ import annotations

import io
import json
import time
from pathlib import Path

import numpy as np
import pytest

from laban.backends.runtime import EdgeRuntime
from laban.backends.runtime.drivers import JsonlDriver, NaoqiDriver, get_driver
from laban.backends.runtime.speech import NullSpeech, default_speech
from laban.lang.errors import LabanError

FIXTURES = Path(__file__).parent / "fixtures" / "runtime"


@pytest.fixture(scope="module")
def rt():
    return EdgeRuntime("pepper")


@pytest.fixture(scope="module")
def short():
    """A short performance (fast speech: the gesture compressed to the robot's limits)."""
    p = EdgeRuntime("pepper", wpm=600, warm=False).perform("I cannot do that")
    assert 0.3 < p.schedule.end < 2.5
    return p


@pytest.fixture(scope="module")
def perf(rt):
    return rt.perform("Thank you very much")


@pytest.fixture(scope="module")
def delayed(rt):
    p = rt.perform("Hello", word_times=[("Hello", 0.0, 0.5)])
    assert p.schedule.speech_start > 0
    return p


# -- jsonl --------------------------------------------------------------------------------------


def test_jsonl_lines(rt, perf):
    buf = io.StringIO()
    speech = NullSpeech()
    rt.play(perf, JsonlDriver(buf, speech=speech))
    lines = [json.loads(x) for x in buf.getvalue().splitlines()]
    assert lines[0]["type"] == "performance" and lines[0]["joints"] == perf.trajectory.joints
    assert lines[-1]["type"] == "end"
    samples = [x for x in lines if x["type"] == "sample"]
    assert len(samples) == len(perf.trajectory.times)
    np.testing.assert_allclose([s["positions"] for s in samples], perf.trajectory.positions, atol=1e-6)
    ts = [x["t"] for x in lines[1:]]
    assert ts == sorted(ts)
    assert [x["text"] for x in lines if x["type"] == "say"] == [perf.text] == speech.spoken


def test_jsonl_puts_delayed_speech_in_time_order(rt, delayed):
    buf = io.StringIO()
    rt.play(delayed, JsonlDriver(buf))
    lines = [json.loads(x) for x in buf.getvalue().splitlines()]
    i = next(i for i, x in enumerate(lines) if x["type"] == "say")
    assert lines[i]["t"] == pytest.approx(delayed.schedule.speech_start, abs=1e-6)
    assert lines[1]["type"] == "sample" and lines[i - 1]["t"] <= lines[i]["t"]


def test_jsonl_realtime_paces_the_lines(rt, short):
    p = short
    out = io.StringIO()
    t0 = time.perf_counter()
    rt.play(p, JsonlDriver(out, realtime=True))
    assert time.perf_counter() - t0 >= p.schedule.end - 0.05


def test_jsonl_to_a_file(rt, perf, tmp_path):
    path = tmp_path / "out.jsonl"
    with JsonlDriver(str(path)) as d:
        rt.play(perf, d)
    assert path.read_text().count("\n") == len(perf.trajectory.times) + 3


# -- naoqi ----------------------------------------------------------------------------------------


# The call shape against real qi: tests/test_naoqi_sim.py plays performances through this
# driver on `laban naoqi-sim` (a standalone qi session on loopback).


def test_naoqi_without_the_sdk_is_a_clear_error(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "qi", None)  # `import qi` raises ImportError
    with pytest.raises(LabanError) as e:
        NaoqiDriver()
    assert e.value.diagnostics[0].code == "RUN-E010" and "pip install qi" in e.value.diagnostics[0].hint


def test_naoqi_unreachable_robot_is_a_clear_error():
    import qi  # noqa: F401  # the dev extra: a hard dependency of the suite
    with pytest.raises(LabanError) as e:
        NaoqiDriver("tcp://127.0.0.1:1")
    assert e.value.diagnostics[0].code == "RUN-E011" and "127.0.0.1:1" in e.value.diagnostics[0].message


# -- mujoco ----------------------------------------------------------------------------------------


def test_mujoco_plays_and_tracks(rt, perf):
    d = get_driver("mujoco", rt.robot, realtime=False)
    rt.play(perf, d)
    last = d.last
    assert last["times"][-1] == pytest.approx(perf.schedule.end, abs=0.03)
    err = np.abs(last["q"] - last["q_ref"]).max()
    assert err < 0.1, err  # the verification controller tracks within 0.1 rad


def test_mujoco_realtime(rt, short):
    p = short
    d = get_driver("mujoco", rt.robot, realtime=True)
    t0 = time.perf_counter()
    rt.play(p, d)
    wall = time.perf_counter() - t0
    assert p.schedule.end - 0.05 <= wall <= p.schedule.end + 0.5
    assert d.last["realtime_lag_max"] < 0.1


def test_mujoco_render(rt, short, tmp_path):
    import imageio  # noqa: F401  # the dev extra: a hard dependency of the suite
    p = short
    out = tmp_path / "go.gif"
    d = get_driver("mujoco", rt.robot, realtime=False, render=str(out), size=(96, 128), fps=10)
    try:
        rt.play(p, d)
    except Exception as e:  # no offscreen OpenGL on this machine
        if "OpenGL" in str(e) or "EGL" in str(e) or "gl" in type(e).__name__.lower():
            pytest.skip(f"no offscreen rendering: {e}")
        raise
    import imageio.v2 as imageio

    frames = imageio.mimread(out)
    assert abs(len(frames) - round(p.schedule.end * 10)) <= 2
    assert frames[0].shape[1] == 128 and frames[0].shape[0] >= 96  # the renderer adds a caption band


# -- registry, speech ---------------------------------------------------------------------------------


def test_unknown_driver_lists_the_drivers():
    with pytest.raises(LabanError) as e:
        get_driver("mujuco")
    d = e.value.diagnostics[0]
    assert d.code == "RUN-E009" and "mujoco, naoqi, jsonl" in d.message and "mujoco" in d.hint


def test_speech_default():
    assert isinstance(default_speech(enabled=False), NullSpeech)
    s = default_speech()
    from laban.backends.runtime.speech import EspeakSpeech

    assert isinstance(s, EspeakSpeech) == EspeakSpeech.available()
