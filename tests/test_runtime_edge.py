"""EdgeRuntime: open-loop and synchronized timing, velocity limits, the cache, the
re-check before a driver, and the server with its local fallback (real HTTP servers on
loopback: the real `laban serve` app, and small stdlib servers that misbehave)."""

from __future__ import annotations

import io
import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import numpy as np
import pytest

from laban.backends.runtime import EdgeRuntime
from laban.backends.runtime.drivers import JsonlDriver
from laban.backends.runtime.local_service import free_port
from laban.backends.trajectory import check_limits
from laban.lang.errors import LabanError


@pytest.fixture(scope="module")
def rt():
    return EdgeRuntime("pepper")


def codes(p) -> list[str]:
    return [d.code for d in p.diagnostics]


def test_open_loop(rt):
    p = rt.perform("Hello, nice to meet you")
    s = p.schedule
    assert (p.concept, p.trigger_word, p.source) == ("hello", "nice to meet you", "local")
    assert (s.mode, s.speech_start, s.motion_start) == ("open-loop", 0.0, 0.0)
    assert s.speech_duration == pytest.approx(2.0)  # 5 words at 150 wpm
    assert s.motion_duration == pytest.approx(p.trajectory.duration)
    assert check_limits(p.trajectory, rt.robot) == []
    kf = max(p.trajectory.keyframes, key=lambda k: abs(k.time - s.stroke_time))
    assert min(abs(k.time - s.stroke_time) for k in p.trajectory.keyframes) < 1e-9  # the stroke is a key frame
    assert kf.time > 0


def test_slow_speech_stretches_the_gesture_to_the_utterance():
    slow = EdgeRuntime("pepper", wpm=40, warm=False)
    p = slow.perform("Thank you very much")
    assert p.schedule.motion_duration == pytest.approx(p.schedule.speech_duration, abs=0.03)
    assert "RUN-W001" not in codes(p)
    assert check_limits(p.trajectory, slow.robot) == []


def test_fast_speech_slows_down_instead_of_breaking_limits():
    fast = EdgeRuntime("pepper", wpm=1500, warm=False)
    for text in ("Hello, nice to meet you", "Thank you very much", "I don't like that"):
        p = fast.perform(text)
        assert "RUN-W001" in codes(p)
        assert p.schedule.motion_duration > p.schedule.speech_duration
        tr = p.trajectory
        vmax = np.array([fast.robot.limits[j].velocity for j in tr.joints])
        assert (np.abs(np.array(tr.velocities)) <= vmax * (1 + 1e-6)).all()
        assert check_limits(tr, fast.robot) == []


def _tts_marks(text: str, start: float = 0.0, step: float = 0.35) -> list:
    return [(w, start + i * step, start + i * step + 0.3) for i, w in enumerate(text.split())]


SYNC = [
    "Well, hello there, nice to meet you",
    "So in the end I don't like it at all",
    "I told you that I cannot do that today",
    "And now I am so happy to see you",
]


@pytest.mark.parametrize("text", SYNC)
def test_synchronized_stroke_lands_on_the_trigger_word(rt, text):
    marks = _tts_marks(text)
    p = rt.perform(text, word_times=marks)
    s = p.schedule
    assert s.mode == "synchronized"
    assert s.trigger_time is not None and s.stroke_time == pytest.approx(s.trigger_time, abs=1e-6)
    if p.trigger_word:  # the word the stroke lands on is (the start of) the trigger
        from laban.stdlib_gestures.engine.text import normalize

        assert normalize(s.trigger_word).split()[0] == normalize(p.trigger_word).split()[0]
    assert check_limits(p.trajectory, rt.robot) == []


def test_trigger_on_the_first_word_delays_the_speech(rt):
    p = rt.perform("Hello", word_times=[("Hello", 0.0, 0.5)])
    s = p.schedule
    assert s.speech_start > 0 and s.motion_start == 0.0
    assert s.stroke_time == pytest.approx(s.trigger_time) and s.trigger_time == pytest.approx(s.speech_start)
    assert "RUN-N003" in codes(p)


def test_missing_trigger_goes_to_the_first_word(rt):
    p = rt.perform("Thank you very much", word_times=[("Many", 0.0), ("words", 0.3), ("here", 0.6, 0.9)])
    assert "RUN-N002" in codes(p)
    assert p.schedule.stroke_time == pytest.approx(p.schedule.trigger_time)


def test_bad_word_times_are_a_labanerror(rt):
    with pytest.raises(LabanError) as e:
        rt.perform("hi", word_times=[("hi", -1.0)])
    assert e.value.diagnostics[0].code == "RUN-E002"
    with pytest.raises(LabanError):
        rt.perform(42)  # type: ignore[arg-type]


def test_cache_hits_and_lru_bound():
    small = EdgeRuntime("pepper", cache_size=2, warm=False)
    a = small.perform("Thank you very much")
    assert not a.cache_hit
    small.gesturer.reset()
    assert small.perform("Thank you very much").cache_hit
    for text in ("I cannot do that", "Let's go over there", "Come here please"):
        small.perform(text)
    assert len(small.cache) == 2
    keys = list(small.cache._data)
    assert all(k[1] == "pepper" and k[2] == 0 for k in keys)  # (score hash, robot, seed, rate, ...)


def test_cache_key_has_the_seed():
    a, b = EdgeRuntime("pepper", seed=1, warm=False), EdgeRuntime("pepper", seed=2, warm=False)
    a.precompile(["hello4"])
    b.precompile(["hello4"])
    assert {k[2] for k in a.cache._data} == {1} and {k[2] for k in b.cache._data} == {2}


def test_precompile():
    r = EdgeRuntime("pepper", precompile=["hello4", "thanks"], warm=False)
    assert len(r.cache) == 2


def test_play_rechecks_every_trajectory(rt):
    p = rt.perform("Thank you very much")
    buf = io.StringIO()
    bad = p.trajectory.__class__.from_dict(p.trajectory.to_dict())
    bad.velocities = [[v * 50 for v in row] for row in bad.velocities]
    p.trajectory = bad
    with pytest.raises(LabanError) as e:
        rt.play(p, JsonlDriver(buf))
    assert e.value.diagnostics[0].code == "RUN-E005" and buf.getvalue() == ""
    other = rt.perform("Thank you very much")
    other.trajectory.robot = "nao"
    with pytest.raises(LabanError, match="this edge drives 'pepper'"):
        rt.play(other, JsonlDriver(buf))


# -- the server --------------------------------------------------------------------------------


class _Scripted:
    """A real HTTP server on loopback answering /v1/gesture with a scripted reply."""

    def __init__(self, reply, status: int = 200, delay: float = 0.0):
        outer = self

        class H(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *a):
                pass

            def do_POST(self):
                self.rfile.read(int(self.headers.get("Content-Length", 0)))
                outer.requests += 1  # counted when it arrives, before the scripted delay
                time.sleep(delay)
                data = (reply if isinstance(reply, bytes) else json.dumps(reply).encode())
                self.send_response(status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

        self.requests = 0
        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), H)
        self.httpd.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        threading.Thread(target=self.httpd.serve_forever, daemon=True).start()

    def close(self):
        self.httpd.shutdown()
        self.httpd.server_close()


WAVE = "score wave {\n  timing ms\n  pose 400 { left_arm: left high }\n  pose 400 { left_arm: place low }\n}\n"
BOMB = "score x {\n  phrase w { pose 1 { left_arm: left high } }\n  repeat 100000000 { play w }\n}\n"


def _reply(score_lab: str, gesture: str = "wave") -> dict:
    return {"text": "t", "concept": "hello", "gesture": gesture, "trigger_word": "hello", "score_lab": score_lab,
            "score_json": {}}


@pytest.mark.parametrize("reply,status,delay,code", [
    (_reply(WAVE), 200, 0.0, None),
    (_reply(BOMB), 200, 0.0, "RUN-W004"),  # a score bomb never gets built
    (_reply("score x {"), 200, 0.0, "RUN-W004"),
    ({"concept": 3}, 200, 0.0, "RUN-W003"),
    (b"<html>oops</html>", 200, 0.0, "RUN-W003"),
    ({"error": {}}, 500, 0.0, "RUN-W003"),
    (_reply(WAVE), 200, 1.5, "RUN-W003"),  # too slow: the local engine answers
], ids=["good", "bomb", "syntax", "fields", "not-json", "5xx", "timeout"])
def test_server_answer_or_local_fallback(reply, status, delay, code):
    srv = _Scripted(reply, status, delay)
    try:
        edge = EdgeRuntime("pepper", server=srv.url, server_timeout=0.3, warm=False)
        p = edge.perform("Hello, nice to meet you")  # (a slow server: RUN-W003 says it timed out)
        if code is None:
            assert (p.source, p.gesture, p.trajectory.gesture) == ("server", "wave", "wave")
        else:
            assert p.source == "local" and code in codes(p) and p.concept == "hello"
        assert check_limits(p.trajectory, edge.robot) == []
    finally:
        srv.close()


def test_no_server_listening_falls_back():
    edge = EdgeRuntime("pepper", server=f"http://127.0.0.1:{free_port()}", server_timeout=0.3, warm=False)
    p = edge.perform("Thank you very much")
    assert p.source == "local" and "RUN-W003" in codes(p)


def test_a_slow_server_costs_one_timeout_then_is_retried_later():
    srv = _Scripted(_reply(WAVE), 200, 0.6)
    try:
        edge = EdgeRuntime("pepper", server=srv.url, server_timeout=0.2, server_retry=60.0, warm=False)
        for _ in range(3):
            assert edge.perform("Thank you very much").source == "local"
        assert srv.requests == 1  # one timeout, then straight to the local engine (no wall-clock bound:
        # the first local perform compiles, and how long that takes depends on the machine)
        edge._server_down_until = 0.0  # the back-off ran out (rather than sleeping server_retry)
        edge.client.timeout = 2.0
        edge.client.close()
        assert edge.perform("Thank you very much").source == "server"
    finally:
        srv.close()


def test_with_the_real_service():
    from laban.backends.runtime.local_service import serve_in_thread
    from laban.backends.runtime.server import create_app

    with serve_in_thread(create_app(), log_level="error") as url:
        edge = EdgeRuntime("pepper", server=url, server_timeout=2.0, warm=False)
        local = EdgeRuntime("pepper", warm=False)
        for text in ("Hello, nice to meet you", "I don't like that"):
            p, q = edge.perform(text), local.perform(text)
            assert p.source == "server" and (p.concept, p.gesture, p.trigger_word) == (q.concept, q.gesture, q.trigger_word)
            np.testing.assert_allclose(p.trajectory.positions, q.trajectory.positions, atol=1e-9)
