"""Faults on a live `laban serve` (a process on 127.0.0.1 with a token; every loop bounded
in count and time):

- slow clients (slowloris headers, trickled bodies) hold connections while other
  clients are served; a trickled body gets 408 and its connection is closed;
- a request that outlives the timeout is a 503 with the error model and Retry-After;
- the server SIGKILLed during a load of 32 edge clients: every utterance is performed
  (the edges choose locally while it is down), no 5xx; restarted, the service answers a
  fresh client's compile before its gesture engine is in (the engine loads on a thread,
  /v1/gesture says 503 RUN-E113 meanwhile), the times from the process's start to the
  first compile (from the compile store), a compile never asked before and the first
  gesture are printed (the 2 s target is a figure of benchmarks/bench_serve.py
  --restarts --restart-load 32: tests hold no timing bounds); every utterance an
  edge begins `server_retry` after the gesture answers is the server's again (the edges'
  retry policy).
"""

from __future__ import annotations

import json
import os
import secrets
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request

import pytest

import uvicorn  # noqa: F401  # the dev extra: a hard dependency of the suite

SENTENCES = ["Hello, nice to meet you", "Thank you very much", "I don't like that at all", "Let's go over there",
             "Goodbye, see you tomorrow", "I am so happy today", "Come here please", "Go away!"]
SLOW = ("score slow {\n  timing ms\n  phrase w { pose 50 { left_arm: left high } pose 50 { left_arm: place low } }\n"
        "  repeat 900 { play w }\n}\n")  # 1800 symbols: seconds of IK, far over a 1 s timeout


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Served:
    """`laban serve` as a process; ``start()`` again after ``kill()`` reuses the port."""

    def __init__(self, tmp, token: str) -> None:
        self.port, self.token = _free_port(), token
        self.url = f"http://127.0.0.1:{self.port}"
        self.token_file = tmp / "token"
        self.token_file.write_text(token)
        self.proc: subprocess.Popen | None = None
        self.logs: list[str] = []
        self._dir, self._err = tmp, None

    def start(self) -> dict[str, float]:
        """Start; wait until a compile, a compile never answered before and a gesture are
        answered (three pollers at once). Returns the seconds from the process's start to
        each (``compile``: hello4 on Pepper, which the service's compile store has from the
        earlier start; ``fresh``: hello4 at a seed never asked, which waits for the compile
        process; ``gesture``) and whether /healthz said the engine was still loading when
        the compile was answered (``loading``: 1 or 0); ``compile_refused``: when the
        compile poller's last ask that was not answered 200 went out (0 if none)."""
        env = {k: v for k, v in os.environ.items() if k != "LABAN_TOKEN"}
        t0 = time.monotonic()
        # Both streams (uvicorn's access lines go to stdout) to a file: a pipe nobody reads until
        # the end fills (64 KiB, ~900 access lines) and then blocks the server on its next line.
        self._err = open(self._dir / f"serve-{len(self.logs)}.log", "w+b")
        self.proc = subprocess.Popen([sys.executable, "-m", "laban.cli", "serve", "--port", str(self.port),
                                      "--token-file", str(self.token_file), "--timeout", "1", "--body-timeout", "1",
                                      "--access-log"], env=env, stdout=self._err, stderr=subprocess.STDOUT)
        marks: dict[str, float] = {}
        refused: dict[str, float] = {}  # when the last ask that was not answered 200 went out
        failures: list[str] = []
        fresh_seed = secrets.randbelow(2**31 - 1) + 1

        def poll(name: str, path: str, body: dict, busy: tuple[int, str | None]) -> None:
            """Until ``path`` answers 200; meanwhile only ``busy`` (a 503 with its code) or no answer."""
            try:
                while time.monotonic() - t0 < 120 and self.proc.poll() is None:
                    sent = time.monotonic() - t0
                    try:
                        code, headers, got = _post(self, path, body, timeout=10)
                    except OSError:  # not listening yet
                        refused[name] = sent
                        time.sleep(0.02)
                        continue
                    if code == 200:
                        marks[name] = time.monotonic() - t0
                        if name == "compile":
                            assert got["joints"], got
                            health = json.loads(urllib.request.urlopen(self.url + "/healthz", timeout=30).read())  # informational
                            marks["loading"] = float(health["engine"] == "loading")
                        return
                    refused[name] = sent
                    assert code == busy[0] and (busy[1] is None or got["error"]["code"] == busy[1]), (code, got)
                    assert headers["retry-after"], headers
                    time.sleep(0.05)
            except AssertionError as e:
                failures.append(f"{name}: {e}")

        pollers = [threading.Thread(target=poll, args=a, daemon=True) for a in (
            ("compile", "/v1/compile", {"gesture": "hello4", "robot": "pepper"}, (503, None)),
            ("fresh", "/v1/compile", {"gesture": "hello4", "robot": "pepper", "seed": fresh_seed}, (503, None)),
            ("gesture", "/v1/gesture", {"text": "Hello"}, (503, "RUN-E113")))]  # the engine loading
        for t in pollers:
            t.start()
        for t in pollers:
            t.join(130)
        assert not failures and {"compile", "fresh", "gesture"} <= set(marks), (failures, marks, self._log())
        marks["compile_refused"] = refused.get("compile", 0.0)
        return marks

    def _log(self) -> str:
        self._err.seek(0)
        return self._err.read().decode(errors="replace")

    def kill(self) -> None:
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)
        self.logs.append(self._log())
        self._err.close()

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
            self.logs.append(self._log())
            self._err.close()


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    s = Served(tmp_path_factory.mktemp("faults"), secrets.token_urlsafe(24))
    s.start()
    yield s
    s.stop()
    log = "\n".join(s.logs)
    assert '"POST /v1/gesture HTTP/1.1" 200' in log  # the access log is on: it has every request line,
    assert s.token not in log  # never the token
    assert " 500 " not in log and "Traceback" not in log


def _post(s: Served, path: str, body: dict, timeout: float = 10.0) -> tuple[int, dict, dict]:
    req = urllib.request.Request(s.url + path, data=json.dumps(body).encode(), method="POST", headers={
        "Authorization": f"Bearer {s.token}", "Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, {k.lower(): v for k, v in r.headers.items()}, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, {k.lower(): v for k, v in e.headers.items()}, json.loads(e.read())


def _slowloris(port: int, n: int, stop: threading.Event, socks: list) -> None:
    """``n`` connections that send a request head a byte at a time, never finishing it."""
    for _ in range(n):
        c = socket.create_connection(("127.0.0.1", port), timeout=5)
        c.sendall(b"POST /v1/gesture HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ")
        socks.append(c)
    while not stop.wait(0.1):
        for c in socks:
            try:
                c.sendall(b"a")
            except OSError:
                pass


def _trickled_body(s: Served) -> tuple[bytes, float]:
    """Full headers, then the body a byte every 0.3 s: (the answer, when it came [s])."""
    body = json.dumps({"text": "Hello, nice to meet you"}).encode()
    c = socket.create_connection(("127.0.0.1", s.port), timeout=10)
    t0 = time.monotonic()
    c.sendall(f"POST /v1/gesture HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer {s.token}\r\n"
              f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n".encode())
    got = b""
    try:
        for i in range(len(body)):
            c.sendall(body[i:i + 1])
            c.settimeout(0.3)
            try:
                chunk = c.recv(65536)
            except socket.timeout:
                continue
            got += chunk
            if not chunk or b"\r\n\r\n" in got:
                break
        c.settimeout(5)
        while True:  # the rest of the answer, then the server closes the connection
            chunk = c.recv(65536)
            if not chunk:
                break
            got += chunk
    except OSError:
        pass
    finally:
        c.close()
    return got, time.monotonic() - t0


def test_slow_clients_do_not_starve_others(served):
    stop, socks = threading.Event(), []
    loris = threading.Thread(target=_slowloris, args=(served.port, 64, stop, socks), daemon=True)
    loris.start()
    results: dict[str, tuple[bytes, float]] = {}
    trick = [threading.Thread(target=lambda i=i: results.__setitem__(i, _trickled_body(served))) for i in range(8)]
    for t in trick:
        t.start()
    try:
        time.sleep(0.3)
        codes = []
        for i in range(40):  # other clients, while 72 connections are held open
            code, _, body = _post(served, "/v1/gesture", {"text": SENTENCES[i % len(SENTENCES)]}, timeout=5)
            codes.append((code, body.get("concept")))
        assert all(c == 200 and concept for c, concept in codes), codes
        for t in trick:
            t.join(30)
        for got, took in results.values():
            head = got.split(b"\r\n\r\n", 1)
            assert head[0].startswith(b"HTTP/1.1 408"), got[:300]
            assert json.loads(head[1])["error"]["code"] == "RUN-E107"
            assert b"connection: close" in head[0].lower()
        assert len(results) == 8
    finally:
        stop.set()
        loris.join(5)
        for c in socks:
            c.close()
    assert _post(served, "/v1/gesture", {"text": "Hello"})[0] == 200


def test_request_timeout_is_503_with_the_error_model(served):
    code, headers, body = _post(served, "/v1/compile", {"score_lab": SLOW}, timeout=30)
    assert code == 503, body
    assert body["error"]["code"] == "RUN-E102" and "1 s" in body["error"]["message"]
    assert int(headers["retry-after"]) >= 1
    assert _post(served, "/v1/gesture", {"text": "Hello"})[0] == 200  # the loop never blocked


RETRY = 0.5  # [s] the edges' server_retry


def test_server_killed_and_restarted_under_32_edge_clients(served):
    from laban.backends.runtime import EdgeRuntime

    # The edges' compile caches are shared and filled first, so the test measures the
    # service and the fallback, not 32 threads each building an IK model.
    template = EdgeRuntime("pepper", wpm=60)
    engine = template.gesturer.engine
    concepts = {template.gesturer.say(t).concept for t in SENTENCES}
    template.precompile(sorted({g for c in engine.index if c.name in concepts for g in c.gestures}))
    edges = []
    for _ in range(32):
        # A killed server refuses at once, so the timeout only bounds a live answer: it is
        # generous because the 32 edges share this one interpreter (a real edge has its own).
        e = EdgeRuntime("pepper", wpm=60, server=served.url, server_timeout=5.0, server_retry=RETRY,
                        server_token=served.token, warm=False)
        e.cache, e._scores, e._strokes = template.cache, template._scores, template._strokes
        edges.append(e)
    phase = {"name": "up"}
    done: list[tuple[int, str, str, float]] = []  # (edge, phase at its end, source, when the perform began)
    errors: list[str] = []
    stop = threading.Event()

    def client(i: int, edge: EdgeRuntime) -> None:
        n = 0
        while not stop.is_set() and n < 400:
            text = SENTENCES[(i + n) % len(SENTENCES)]
            try:
                began = time.monotonic()
                p = edge.perform(text)
                edge.validate(p.trajectory)
                done.append((i, phase["name"], p.source, began))
                assert p.text == text and p.trajectory.times
            except Exception as e:  # an utterance lost
                errors.append(f"{type(e).__name__}: {e}")
            n += 1
            time.sleep(0.02)

    threads = [threading.Thread(target=client, args=(i, e), daemon=True) for i, e in enumerate(edges)]
    for t in threads:
        t.start()
    try:
        time.sleep(1.0)
        phase["name"] = "down"
        served.kill()
        down_until = time.monotonic() + 60  # only the harness's pace: down until some edge has chosen locally
        while time.monotonic() < down_until and not any(p2 == "down" and src == "local" for _, p2, src, _ in done):
            time.sleep(0.05)
        time.sleep(0.5)
        phase["name"] = "restarting"
        marks = served.start()  # a fresh client (fresh connections): first a compile, then a gesture
        ready = time.monotonic()  # the restarted server answered a gesture (it may have been able a little earlier)
        phase["name"] = "restarted"
        print(f"restart under 32 edge clients: compile answered {marks['compile']:.2f} s after the process started "
              f"(engine {'still loading' if marks['loading'] else 'already in'}), a compile never asked before "
              f"{marks['fresh']:.2f} s, gesture {marks['gesture']:.2f} s "
              f"[the 2 s figure: benchmarks/bench_serve.py --restarts --restart-load 32]")
        code, _, body = _post(served, "/v1/gesture", {"text": "Hello"}, timeout=5.0)
        due = ready + RETRY  # from here on, every utterance an edge begins asks the server (its retry policy)
        deadline = ready + 60  # only the harness's pace: each edge must begin one utterance after `due`
        while time.monotonic() < deadline:
            if len({i for i, _, _, began in done if began >= due}) == 32:
                break
            time.sleep(0.05)
    finally:
        stop.set()
        for t in threads:
            t.join(30)
    assert not errors, errors[:5]  # no utterance lost
    assert code == 200 and body["concept"], (code, body)
    # Compiles do not wait for the gesture engine: no compile ask was refused (or unheard)
    # once a gesture had been answered. (Not `compile <= gesture`: when both come in the
    # same instant, which of the two racing pollers hears back first is the scheduler's.)
    assert marks["compile_refused"] < marks["gesture"], marks
    by_phase = {ph: [src for _, p2, src, _ in done if p2 == ph] for ph in ("up", "down", "restarted")}
    assert by_phase["up"].count("server") > 0
    assert by_phase["down"] and set(by_phase["down"]) <= {"local", "server"} and "local" in by_phase["down"]
    # Each edge's last failed ask went out before the server was back (a killed server
    # refuses at once), so it backs off until at most RETRY after `ready`: every utterance
    # it began after that was the server's, however slowly this shared interpreter ran it.
    after = {}
    for i, _, src, began in done:
        if began >= due:
            after.setdefault(i, []).append(src)
    assert len(after) == 32, f"{32 - len(after)} edges began no utterance after the restart"
    local = {i: srcs.count("local") for i, srcs in after.items() if "local" in srcs}
    assert not local, f"edges that chose locally {RETRY} s after the server was back: {local}"
