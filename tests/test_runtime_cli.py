"""`laban perform`, `laban edge` (stdin and POST /v1/say), `laban serve` end to end."""

from __future__ import annotations

import io
import json
import os
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

import pytest

from laban.cli import main


def _lines(path) -> list[dict]:
    return [json.loads(x) for x in open(path, encoding="utf-8")]


def test_perform_jsonl_to_stdout(capsys):
    assert main(["perform", "Hello, nice to meet you", "--robot", "pepper", "--driver", "jsonl", "--no-realtime"]) == 0
    out = capsys.readouterr()
    lines = [json.loads(x) for x in out.out.splitlines()]
    assert lines[0]["type"] == "performance" and lines[0]["concept"] == "hello" and lines[-1]["type"] == "end"
    assert "hello/" in out.err and "stroke at" in out.err


def test_perform_synchronized_json(tmp_path, capsys):
    marks = json.dumps([["I", 0.0], ["really", 0.3], ["don't", 0.7], ["like", 1.0], ["that", 1.3, 1.6]])
    out = tmp_path / "p.jsonl"
    code = main(["perform", "I really don't like that", "--driver", "jsonl", "-o", str(out), "--no-realtime",
                 "--word-times", marks, "--json"])
    assert code == 0
    p = json.loads(capsys.readouterr().out)
    s = p["schedule"]
    assert s["mode"] == "synchronized" and s["trigger_word"] == "don't"
    assert s["stroke_time"] == pytest.approx(s["trigger_time"], abs=1e-3)
    assert _lines(out)[0]["schedule"] == s


def test_perform_render(tmp_path, capsys):
    import imageio  # noqa: F401  # the dev extra: a hard dependency of the suite
    out = tmp_path / "hello.gif"
    try:
        code = main(["perform", "I cannot do that", "--wpm", "600", "--render", str(out), "--no-speech"])
    except Exception as e:  # pragma: no cover - machines without EGL
        pytest.skip(f"no offscreen rendering: {e}")
    if code == 3 and "GL" in capsys.readouterr().err:
        pytest.skip("no offscreen rendering here")
    assert code == 0 and out.stat().st_size > 1000


@pytest.mark.parametrize("argv,code,needle", [
    (["perform", "hi", "--driver", "jsonl", "--render", "x.mp4"], 2, "RUN-E003"),
    (["perform", "hi", "--robot", "pepperoni", "--driver", "jsonl"], 2, "pepper"),
    (["perform", "hi", "--word-times", "[[1, 2]]", "--driver", "jsonl"], 2, "RUN-E002"),
    (["perform", "hi", "--word-times", "[oops", "--driver", "jsonl"], 2, "RUN-E002"),
    (["perform", "hi", "--driver", "naoqi"], 2, "RUN-E010"),
])
def test_perform_errors(argv, code, needle, capsys, monkeypatch):
    if "naoqi" in argv:  # the dev extra installs qi: hide it (None in sys.modules: import fails)
        monkeypatch.setitem(sys.modules, "qi", None)
    assert main(argv) == code
    assert needle in capsys.readouterr().err


def test_edge_reads_stdin(tmp_path, monkeypatch, capsys):
    out = tmp_path / "edge.jsonl"
    monkeypatch.setattr(sys, "stdin", io.StringIO("Thank you very much\n\nI cannot do that\n"))
    assert main(["edge", "--driver", "jsonl", "-o", str(out), "--no-realtime"]) == 0
    heads = [x for x in _lines(out) if x["type"] == "performance"]
    assert [h["concept"] for h in heads] == ["thanks", "shake_head"]
    assert capsys.readouterr().out.count("->") == 2


def test_commands_module_is_light():
    code = ("import sys, laban.backends.runtime.commands; "
            "bad = [m for m in ('numpy', 'fastapi', 'uvicorn', 'mujoco', 'placo', 'pinocchio') if m in sys.modules]; "
            "sys.exit(1 if bad else 0)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


# -- POST /v1/say -----------------------------------------------------------------------------


def _post(url, body):
    data = body if isinstance(body, bytes) else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def test_say_endpoint():
    from laban.backends.runtime import EdgeRuntime
    from laban.backends.runtime.drivers import JsonlDriver
    from laban.backends.runtime.say_server import SayServer

    buf = io.StringIO()
    srv = SayServer(EdgeRuntime("pepper", warm=False), JsonlDriver(buf), port=0)
    th = threading.Thread(target=srv.serve_forever, daemon=True)
    th.start()
    try:
        url = f"http://127.0.0.1:{srv.port}/v1/say"
        status, body = _post(url, {"text": "Thank you very much"})
        assert status == 200 and body["queued"] and body["concept"] == "thanks"
        status, body = _post(url, {"text": "Hello there", "word_times": [["Hello", 0.0], ["there", 0.4, 0.7]]})
        assert status == 200 and body["schedule"]["mode"] == "synchronized"
        for bad, field in (({"text": 3}, "text"), ({}, "text"), ({"text": "x", "volume": 3}, "volume"),
                           (b"{nope", "body"), ({"text": "x", "word_times": [["x", -2]]}, "word_times")):
            status, body = _post(url, bad)
            assert status == 422 and body["error"]["field"] == field, body
        srv.queue.join()
        assert [p.concept for p in srv.played] == ["thanks", "hello"]
        assert buf.getvalue().count('"type":"performance"') == 2
    finally:
        srv.shutdown()


# -- laban serve + laban edge --server, as processes ------------------------------------------------


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_serve_and_edge_processes(tmp_path):
    import uvicorn  # noqa: F401  # the dev extra: a hard dependency of the suite
    port = _free_port()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    srv = subprocess.Popen([sys.executable, "-m", "laban.cli", "serve", "--port", str(port)], env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.time() + 60
        while True:
            try:
                health = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=1).read())
                if health["engine"] == "ready":  # compiles are served before; gestures once the vectors are in
                    break
                time.sleep(0.2)
            except OSError:
                assert srv.poll() is None and time.time() < deadline, srv.stderr.read().decode()
                time.sleep(0.2)
        assert health["status"] == "ok"
        for junk in (b"\x00\xff garbage\r\n\r\n", b"POST /v1/gesture HTTP/1.1\r\nContent-Length: 99999999\r\n\r\n{",
                     b"GET /" + b"a" * 70000 + b" HTTP/1.1\r\n\r\n"):  # not HTTP, a lying length, a huge line
            with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
                s.sendall(junk)
                try:
                    s.recv(4096)
                except OSError:
                    pass
        assert json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=5).read())["status"] == "ok"
        out = tmp_path / "edge.jsonl"
        edge = subprocess.run([sys.executable, "-m", "laban.cli", "edge", "--server", f"http://127.0.0.1:{port}",
                               "--server-timeout", "5", "--driver", "jsonl", "-o", str(out), "--no-realtime"],
                              input="Hello, nice to meet you\nI don't like that\n", capture_output=True, text=True,
                              env=env, timeout=120)
        assert edge.returncode == 0, edge.stderr
        assert edge.stdout.count("(server") == 2  # both gestures came from the service
        assert [h["concept"] for h in _lines(out) if h["type"] == "performance"] == ["hello", "disgust"]
    finally:
        srv.terminate()
        srv.wait(10)
