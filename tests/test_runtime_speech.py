"""Speech on real espeak-ng output: the ctypes binding (audio, word times, marks, bad
input), strokes aligned to word onsets read back from the compiled trajectory, the
open-loop fallback, and `laban perform --speak --render/--wav/--timeline` read back."""

from __future__ import annotations

import io
import json
import threading
import wave

import numpy as np
import pytest

from laban.backends.runtime import espeak
from laban.lang.errors import LabanError

pytestmark = pytest.mark.skipif(not espeak.available(), reason="libespeak-ng1 is not installed")


def code(excinfo) -> str:
    return excinfo.value.diagnostics[0].code


# -- the binding --------------------------------------------------------------------------------


def test_words_and_marks_come_back_in_order_inside_the_audio():
    text = "Would you like some coffee before we leave?"
    s = espeak.synthesize(text, marks=[(text.index("some"), "m1"), (text.index("leave"), "m2")])
    assert s.sample_rate == 22050 and 2.0 < s.duration < 3.0
    assert [w.word for w in s.words] == ["Would", "you", "like", "some", "coffee", "before", "we", "leave"]
    starts = [w.start for w in s.words]
    assert starts == sorted(starts) and len(set(starts)) == len(starts)
    assert all(0 <= w.start < w.end <= s.duration + 1e-9 for w in s.words)
    assert [m.name for m in s.marks] == ["m1", "m2"]
    by_word = {w.word: w.start for w in s.words}
    assert s.marks[0].time == pytest.approx(by_word["some"], abs=0.03)  # a mark sits at the next word's onset
    assert s.marks[1].time == pytest.approx(by_word["leave"], abs=0.03)
    # the audio is speech, not silence: the loudest 10 ms window is well above the quietest
    pcm = np.frombuffer(s.samples, dtype="<i2").astype(float)
    win = pcm[: len(pcm) // 220 * 220].reshape(-1, 220)
    rms = np.sqrt((win ** 2).mean(axis=1))
    assert rms.max() > 1000 and rms.min() < 50


def test_wav_is_a_valid_file_with_the_lead_in():
    s = espeak.synthesize("Hello there")
    with wave.open(io.BytesIO(s.to_wav(lead=0.5))) as w:
        assert (w.getnchannels(), w.getsampwidth(), w.getframerate()) == (1, 2, 22050)
        assert w.getnframes() == round(0.5 * 22050) + len(s.samples) // 2


def test_rate_voice_and_pitch_change_the_audio():
    slow = espeak.synthesize("one two three four five six", rate=100)
    fast = espeak.synthesize("one two three four five six", rate=300)
    assert fast.duration < 0.6 * slow.duration
    assert espeak.synthesize("one two", pitch=10).samples != espeak.synthesize("one two", pitch=90).samples
    fr = espeak.synthesize("bonjour tout le monde", voice="fr")
    assert " ".join(w.word for w in fr.words) == "bonjour tout le monde"
    with pytest.raises(LabanError) as e:
        espeak.synthesize("hello", voice="klingon-xx")
    assert code(e) == "RUN-E045" and "unknown espeak-ng voice" in str(e.value)


def test_non_ascii_words_keep_their_text():
    s = espeak.synthesize("Café crème, naïve señor")
    assert [w.word for w in s.words] == ["Café", "crème", "naïve", "señor"]


@pytest.mark.parametrize("text, expected", [
    ("", "RUN-E040"),
    ("   \n\t ", "RUN-E040"),
    ("x" * 100_000, "RUN-E041"),
    ("word " * 20_000, "RUN-E041"),
    ("bell\x07here", "RUN-E042"),
    ("nul\x00byte", "RUN-E042"),
    (None, "RUN-E040"),
])
def test_bad_text_is_a_clear_error(text, expected):
    with pytest.raises(LabanError) as e:
        espeak.synthesize(text)
    assert code(e) == expected and e.value.diagnostics[0].message


def test_bad_options_are_clear_errors():
    for kw in ({"rate": 10}, {"rate": 1.5}, {"pitch": 120}, {"marks": [(99, "m")]}, {"marks": [(0, 'a"/><x')]}):
        with pytest.raises(LabanError) as e:
            espeak.synthesize("hello there", **kw)
        assert code(e) in ("RUN-E045", "RUN-E046")


def test_ssml_injection_is_spoken_as_text_never_obeyed():
    evil = 'Hi <mark name="evil"/></speak><speak><prosody rate="x-slow">slow</prosody> &amp; "q" it\'s'
    s = espeak.synthesize(evil)
    assert s.marks == []  # the user's <mark> is text, not markup
    said = [w.word for w in s.words]
    assert said[0] == "Hi" and "mark" in said and "slow" in said and "it's" in said
    plain = espeak.synthesize("Hi slow")
    assert s.duration > 2 * plain.duration  # the markup was read out, not applied
    assert all(0 <= w.start <= s.duration for w in s.words)


def test_one_synthesis_at_a_time_across_threads():
    texts = ["Hello, nice to meet you", "I really don't like that", "Would you like some coffee?"]
    ref = {t: espeak.synthesize(t) for t in texts}
    got: list = []

    def run(t):
        for _ in range(3):
            got.append((t, espeak.synthesize(t)))

    threads = [threading.Thread(target=run, args=(t,)) for t in texts]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert len(got) == 9
    for t, s in got:  # espeak-ng varies by a few samples from call to call; never garbled
        assert [w.word for w in s.words] == [w.word for w in ref[t].words]
        assert s.duration == pytest.approx(ref[t].duration, rel=0.05)
        assert np.allclose([w.start for w in s.words], [w.start for w in ref[t].words], atol=0.03)


# -- alignment on the compiled trajectory -------------------------------------------------------


@pytest.fixture(scope="module")
def rt():
    from laban.backends.runtime import EdgeRuntime

    return EdgeRuntime("pepper", speak=True)


ALIGNED = [
    "Would you like some coffee?",
    "Well, hello there, nice to meet you",
    "So in the end I really don't like it at all",
    "I am so happy to see you again after all these years, my old friend",
]


@pytest.mark.parametrize("text", ALIGNED)
def test_stroke_lands_on_the_trigger_words_onset_in_the_trajectory(rt, text):
    from laban.backends.runtime.align import stroke_arrival
    from laban.backends.trajectory import check_limits
    from laban.stdlib_gestures.engine.text import normalize

    p = rt.perform(text)
    s = p.schedule
    assert s.mode == "synchronized" and p.speech is not None
    trig = normalize(p.trigger_word).split()[0]
    onsets = [w.start for w in p.speech.words if normalize(w.word).split()[:1] == [trig]]
    assert onsets, (p.trigger_word, [w.word for w in p.speech.words])
    onset = s.speech_start + onsets[0]  # espeak-ng's word time on the performance clock
    kf = p.strokes[0]["keyframe"]
    arrived = s.motion_start + stroke_arrival(p.trajectory, kf)  # read from the samples
    assert abs(arrived - onset) <= 1.0 / p.trajectory.rate + 1e-9
    i = int(np.argmin(np.abs(np.array(p.trajectory.times) - (arrived - s.motion_start))))
    assert np.allclose(p.trajectory.positions[i], p.trajectory.keyframes[kf].positions, atol=1e-3)
    assert check_limits(p.trajectory, rt.robot) == []
    T, V = np.array(p.trajectory.times), np.array(p.trajectory.velocities)  # the parts meet without a jolt
    acc = np.abs(np.diff(V, axis=0) / np.diff(T)[:, None]).max(axis=0)
    assert (acc <= rt._amax).all(), dict(zip(p.trajectory.joints, acc / rt._amax))
    if s.speech_start > 1.0 / p.trajectory.rate:  # the preparation was longer than the time before the word: said
        assert "RUN-N003" in [d.code for d in p.diagnostics]


def test_stretch_is_bounded_and_said(rt):
    from laban.backends.runtime.align import DEFAULT_MAX_STRETCH

    text = "Hello, " + "and then we walked along the river for a very long time " * 10
    p = rt.perform(text)
    tr0 = rt.compiled(*rt.library_score(p.gesture))[0].trajectory
    assert p.trajectory.duration <= DEFAULT_MAX_STRETCH * tr0.duration + 0.05
    assert "RUN-N005" in [d.code for d in p.diagnostics]


@pytest.mark.parametrize("gesture", ["beat", "beat3"])
def test_beat_strokes_fall_on_stressed_words(rt, gesture):
    from laban.backends.runtime.align import stroke_arrival
    from laban.compiler.emit import score_to_lab
    from laban.stdlib_gestures import library

    lab = score_to_lab(library().get(gesture))
    sel = {"concept": "beat", "gesture": gesture, "trigger_word": None, "rule": "beat"}
    p = rt.perform_score("The meeting is on Tuesday at noon, in the big room upstairs", sel, lab)
    s = p.schedule
    assert p.strokes and all(w.stressed is not None for w in p.speech.words)
    words = {round(s.speech_start + w.start, 4): w for w in p.speech.words}
    for st in p.strokes:
        w = words[st["word_time"]]
        assert w.stressed and w.word == st["word"]
        assert abs(s.motion_start + stroke_arrival(p.trajectory, st["keyframe"]) - st["word_time"]) <= 0.02 + 1e-9


def test_open_loop_fallback_without_the_library_is_said_once(monkeypatch):
    from laban.backends.runtime import EdgeRuntime

    monkeypatch.setattr(espeak, "_LIB_NAMES", ("libespeak-ng-not-here.so.9",))
    monkeypatch.setattr(espeak, "_LIB", espeak._Library())
    assert not espeak.available() and "not installed" in espeak.unavailable_reason()
    rt = EdgeRuntime("pepper", speak=True, warm=False)
    first, second = rt.perform("Hello, nice to meet you"), rt.perform("I really don't like that")
    assert first.schedule.mode == second.schedule.mode == "open-loop" and first.speech is None
    assert [d.code for d in first.diagnostics].count("RUN-N006") == 1
    assert "RUN-N006" not in [d.code for d in second.diagnostics]
    with pytest.raises(LabanError) as e:
        espeak.synthesize("hello")
    assert code(e) == "RUN-E044"


def test_empty_text_to_a_speaking_runtime_is_a_clear_error(rt):
    with pytest.raises(LabanError) as e:
        rt.perform("  ")
    assert code(e) == "RUN-E040"


# -- drivers and the command ----------------------------------------------------------------------


def test_jsonl_say_line_has_the_word_times(rt):
    from laban.backends.runtime.drivers import JsonlDriver

    p = rt.perform("Hello, nice to meet you")
    buf = io.StringIO()
    JsonlDriver(buf).play(p)
    say = [json.loads(x) for x in buf.getvalue().splitlines() if '"say"' in x][0]
    assert [w["word"] for w in say["words"]] == [w.word for w in p.speech.words]
    assert say["words"][0]["t"] == pytest.approx(p.schedule.speech_start, abs=1e-6)


def test_naoqi_text_carries_a_bookmark_per_word():
    from laban.backends.runtime.drivers import bookmarked_text

    assert bookmarked_text("Hi there, you") == "\\mrk=1\\ Hi \\mrk=2\\ there, \\mrk=3\\ you"
    assert bookmarked_text("a \\rspd=400\\ b", ["a", "rspd=400", "b"]).count("\\rspd") == 0


def test_perform_speak_render_wav_timeline(tmp_path, capsys):
    from laban.backends.runtime.media import audio_samples
    from laban.cli import main

    mp4, wav, tl = tmp_path / "o.mp4", tmp_path / "o.wav", tmp_path / "o.json"
    assert main(["perform", "Hello, nice to meet you", "--robot", "pepper", "--speak", "--render", str(mp4),
                 "--wav", str(wav), "--timeline", str(tl), "--no-realtime", "--no-speech"]) == 0
    d = json.loads(tl.read_text())
    with wave.open(str(wav)) as w:
        frames, rate = w.getnframes(), w.getframerate()
    expected = round(d["audio"]["start"] * rate) + round(d["audio"]["duration"] * rate)
    assert abs(frames - expected) <= 2
    assert abs(audio_samples(str(mp4), rate) - frames) <= rate // 100  # the MP4's audio track: the speech's length
    assert [w["word"] for w in d["words"]][:2] == ["Hello", "nice"]
    assert d["strokes"][0]["time"] == pytest.approx(d["strokes"][0]["word_time"], abs=1e-6)
    assert d["trajectory"]["joints"] and d["schedule"]["mode"] == "synchronized"
    assert "wrote" in capsys.readouterr().err


# -- the service ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def client():
    import fastapi  # noqa: F401  # the dev extra: a hard dependency of the suite
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from fastapi.testclient import TestClient
    from laban.backends.runtime.server import ServiceConfig, create_app

    with TestClient(create_app(ServiceConfig())) as c:
        yield c


def test_service_speech_returns_wav_and_timings(client):
    import base64

    r = client.post("/v1/speech", json={"text": "Would you like some coffee?", "rate": 160})
    assert r.status_code == 200, r.text
    d = r.json()
    assert [w["word"] for w in d["words"]] == ["Would", "you", "like", "some", "coffee"]
    with wave.open(io.BytesIO(base64.b64decode(d["wav_base64"]))) as w:
        assert w.getnframes() / w.getframerate() == pytest.approx(d["duration"], abs=1e-3)
    assert all(0 <= x["start"] < x["end"] <= d["duration"] + 1e-3 for x in d["words"])
    r = client.post("/v1/speech", json={"text": "Hello", "format": "wav"})
    assert r.status_code == 200 and r.headers["content-type"] == "audio/wav" and r.content[:4] == b"RIFF"


@pytest.mark.parametrize("body, field, code_", [
    ({"text": ""}, "text", "RUN-E040"),
    ({"text": "bell\u0007"}, "text", "RUN-E042"),
    ({"text": "hi", "voice": "klingon-xx"}, "voice", "RUN-E045"),
    ({"text": "hi", "rate": 20}, "rate", "RUN-E100"),
    ({"text": "x" * 100_000}, "body", "RUN-E101"),
])
def test_service_speech_bad_input_is_a_clear_error(client, body, field, code_):
    r = client.post("/v1/speech", json=body)
    assert r.status_code in (413, 422) and r.json()["error"]["code"] == code_ and r.json()["error"]["field"] == field


def test_service_gesture_timings_and_aligned_timeline(client):
    from laban.backends.runtime.align import stroke_arrival
    from laban.backends.trajectory import Keyframe, Trajectory

    plain = client.post("/v1/gesture", json={"text": "I really don't like that"}).json()
    assert "words" not in plain or plain["words"] is None
    d = client.post("/v1/gesture", json={"text": "I really don't like that", "timings": True}).json()
    assert [w["word"] for w in d["words"]][:3] == ["I", "really", "don't"] and d["timeline"] is None
    d = client.post("/v1/gesture", json={"text": "I really don't like that", "timings": True, "robot": "pepper"}).json()
    tl = d["timeline"]
    assert tl["gesture"] == d["gesture"] and tl["schedule"]["mode"] == "synchronized"
    t = tl["trajectory"]
    traj = Trajectory(t["robot"], t["gesture"], t["joints"], t["times"], t["positions"], t["velocities"],
                      [Keyframe(k["time"], tuple(k["positions"])) for k in t["keyframes"]])
    st = tl["strokes"][0]
    onset = [w["start"] for w in tl["words"] if w["word"] == st["word"]][0]
    assert abs(tl["schedule"]["motion_start"] + stroke_arrival(traj, st["keyframe"]) - onset) <= 0.02 + 1e-3
    r = client.post("/v1/gesture", json={"text": "hi", "timings": True, "robot": "peper"})
    assert r.status_code == 422 and r.json()["error"]["field"] == "robot"
