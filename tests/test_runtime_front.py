"""The start-up front of `laban serve` (runtime.front): what it answers before the
FastAPI app is built is what the app answers (status, body, every header; the
``Server-Timing`` value aside), behind the same door (token, size, media type, slow
bodies), and answering it imports neither FastAPI nor pydantic."""

from __future__ import annotations

import asyncio
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

pytest.importorskip("fastapi")

from laban.backends.runtime.front import THIN_ROUTES, Front  # noqa: E402
from laban.backends.runtime.service import ServiceConfig  # noqa: E402

TOKEN = "front-test-token-0123456789"
AUTH = [("authorization", f"Bearer {TOKEN}"), ("content-type", "application/json")]


class _NoCompiles(ThreadPoolExecutor):
    def submit(self, *a, **k):
        raise AssertionError("compiled, though the answer was stored")


def _call(app, method: str, path: str, headers=(), body: bytes = b"", stall: bool = False) -> tuple:
    """One request through the ASGI ``app``: (status, headers, body); ``stall``: the body
    never arrives."""
    headers = list(headers)
    if body and not any(k == "content-length" for k, _ in headers):
        headers.append(("content-length", str(len(body))))
    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": method, "scheme": "http",
             "path": path, "raw_path": path.encode(), "query_string": b"", "root_path": "",
             "headers": [(k.lower().encode("latin-1"), v.encode("latin-1")) for k, v in headers],
             "client": ("127.0.0.1", 40000), "server": ("127.0.0.1", 8700)}
    out: dict = {"body": b""}
    given = False

    async def receive() -> dict:
        nonlocal given
        if stall:
            await asyncio.sleep(60)
        if not given:
            given = True
            return {"type": "http.request", "body": body, "more_body": False}
        await asyncio.sleep(60)
        return {"type": "http.disconnect"}

    async def send(msg: dict) -> None:
        if msg["type"] == "http.response.start":
            out["status"], out["headers"] = msg["status"], list(msg["headers"])
        elif msg["type"] == "http.response.body":
            out["body"] += msg.get("body", b"")

    async def run() -> None:
        await app(scope, receive, send)

    asyncio.run(run())
    hs = [(k, b"app;dur=*" if k == b"server-timing" else v) for k, v in out["headers"]]
    return out["status"], hs, out["body"]


def _compile(**kw) -> bytes:
    return json.dumps({"gesture": "hello4", "robot": "pepper", **kw}).encode()


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    """A compile store holding hello4 on Pepper (JSON and CSV), filled through a front."""
    cache = tmp_path_factory.mktemp("front") / "compiled"
    filler = Front(ServiceConfig(token=TOKEN, compile_cache=str(cache)))
    answers = {}
    for fmt in ("json", "csv"):
        status, _, body = _call(filler, "POST", "/v1/compile", AUTH, _compile(format=fmt))
        assert status == 200, body
        answers[fmt] = body
    for _ in range(250):  # entries are written on a thread after the answer
        if len([n for n in os.listdir(cache) if not n.startswith(".")]) == 2:
            break
        time.sleep(0.02)
    assert filler.app is None  # the front answered them: the app was never built
    return cache, answers, filler.svc.store.fingerprint()


def test_the_front_answers_a_stored_compile_before_the_app_exists(stored):
    cache, answers, _ = stored
    front = Front(ServiceConfig(token=TOKEN, compile_cache=str(cache)), pool=_NoCompiles(1))
    got = _call(front, "POST", "/v1/compile", AUTH, _compile())
    assert got[0] == 200 and got[2] == answers["json"]
    assert front.app is None and front.svc.store.hits == 1  # from the store, no app built, nothing compiled
    front.build()
    assert _call(front.app, "POST", "/v1/compile", AUTH, _compile()) == got  # the app's answer: the same bytes


CASES = {
    "healthz": ("GET", "/healthz", [], b""),
    "healthz with a wrong token": ("GET", "/healthz", [("authorization", "Bearer nope")], b""),
    "stored compile": ("POST", "/v1/compile", AUTH, _compile()),
    "stored compile as CSV (text/csv; charset)": ("POST", "/v1/compile", AUTH, _compile(format="csv")),
    "stored compile, explicit defaults": ("POST", "/v1/compile", AUTH,
                                          _compile(format="json", seed=0, rate=50.0)),
    "seed 0.0 (the app decides)": ("POST", "/v1/compile", AUTH, _compile(seed=0.0)),
    "rate 50 (the app decides)": ("POST", "/v1/compile", AUTH, _compile(rate=50)),
    "compile queue full (429, Retry-After)": ("POST", "/v1/compile", AUTH, _compile(seed=5)),
    "no token (401)": ("POST", "/v1/compile", AUTH[1:], _compile()),
    "wrong token (401)": ("POST", "/v1/compile", [("authorization", "Bearer " + "x" * 27), AUTH[1]], _compile()),
    "not a bearer (401)": ("POST", "/v1/compile", [("authorization", f"Basic {TOKEN}"), AUTH[1]], _compile()),
    "text/plain (415)": ("POST", "/v1/compile", [AUTH[0], ("content-type", "text/plain")], _compile()),
    "no content type": ("POST", "/v1/compile", AUTH[:1], _compile()),
    "declared too large (413)": ("POST", "/v1/compile", [*AUTH, ("content-length", "100000")], b""),
    "too large (413)": ("POST", "/v1/compile", AUTH, _compile(score_lab="x" * 5000)[:-1] + b"}"),
    "not JSON (400)": ("POST", "/v1/compile", AUTH, b"{nope"),
    "neither field (422)": ("POST", "/v1/compile", AUTH, b"{}"),
    "both fields (422)": ("POST", "/v1/compile", AUTH, _compile(score_lab="score a {}")),
    "unknown gesture (422)": ("POST", "/v1/compile", AUTH, _compile(gesture="no_such_gesture")),
    "unknown robot (422)": ("POST", "/v1/compile", AUTH, _compile(robot="r2d2")),
    "unknown field (422)": ("POST", "/v1/compile", AUTH, _compile(colour="red")),
    "duration null (422)": ("POST", "/v1/compile", AUTH, _compile(duration=None)),
}
GESTURES = {
    "gesture": ("POST", "/v1/gesture", AUTH, b'{"text": "Hello, nice to meet you"}'),
    "gesture with a seed": ("POST", "/v1/gesture", AUTH, b'{"text": "I don\'t like that", "seed": 7}'),
    "gesture, seed null, timings false": ("POST", "/v1/gesture", AUTH, b'{"text": "Hi", "seed": null, "timings": false}'),
    "gesture, seed 7.0 (the app decides)": ("POST", "/v1/gesture", AUTH, b'{"text": "Hi", "seed": 7.0}'),
    "gesture with a voice (the app decides)": ("POST", "/v1/gesture", AUTH, b'{"text": "Hi", "voice": "en"}'),
    "gesture, text too long (422)": ("POST", "/v1/gesture", AUTH, json.dumps({"text": "a" * 4001}).encode()),
    "gesture, seed too big (422)": ("POST", "/v1/gesture", AUTH, b'{"text": "Hi", "seed": 2147483648}'),
    "gesture, no text (422)": ("POST", "/v1/gesture", AUTH, b'{"seed": 1}'),
    "gesture, no token (401)": ("POST", "/v1/gesture", AUTH[1:], b'{"text": "Hi"}'),
}
CASES.update({f"{k}, engine loading": v for k, v in GESTURES.items()})


@pytest.fixture(scope="module")
def built(stored):
    cache, _, _ = stored
    # max_queue 0: a compile the store lacks is refused (429) rather than compiled
    front = Front(ServiceConfig(token=TOKEN, compile_cache=str(cache), max_body=4096, body_timeout=0.3, max_queue=0),
                  pool=_NoCompiles(1))
    front.build()
    return front


@pytest.mark.parametrize("case", list(CASES))
def test_the_fronts_answers_are_the_apps(built, case):
    method, path, headers, body = CASES[case]
    thin = _call(built.thin, method, path, headers, body)  # the front's own path, whatever the app's state
    full = _call(built.app, method, path, headers, body)
    assert thin == full
    assert thin[0] != 500


def test_the_fronts_gestures_are_the_apps_once_the_engine_is_in(built):
    assert built.svc.load_engine(lint=False)
    for case, (method, path, headers, body) in GESTURES.items():
        thin = _call(built.thin, method, path, headers, body)
        assert thin == _call(built.app, method, path, headers, body), case
        assert thin[0] in (200, 401, 422), (case, thin)


def test_a_stalled_body_is_the_same_408(built):
    thin = _call(built.thin, "POST", "/v1/compile", [*AUTH, ("content-length", "40")], stall=True)
    full = _call(built.app, "POST", "/v1/compile", [*AUTH, ("content-length", "40")], stall=True)
    assert thin == full and thin[0] == 408


def test_the_front_knows_which_of_its_routes_take_json(built):
    routes = {(m, r.path) for r in built.api.routes for m in getattr(r, "methods", ())}
    for route, js in THIN_ROUTES.items():
        assert route in routes and (route in built.app.json_routes) == js, route


def test_answering_imports_no_fastapi_nor_pydantic(stored):
    cache, answers, fingerprint = stored
    code = f"""
import asyncio, json, sys
sys.path[:0] = {[p for p in sys.path if p]!r}
from laban.backends.runtime.front import Front
from laban.backends.runtime.service import ServiceConfig
front = Front(ServiceConfig(token={TOKEN!r}, compile_cache={str(cache)!r}))
front.svc.store._fingerprint = {fingerprint!r}  # this interpreter's sys.path may name other folders
out = {{}}
async def call(path, method, body):
    got = {{"body": b""}}
    headers = [(b"authorization", b"Bearer {TOKEN}"), (b"content-type", b"application/json")]
    async def receive():
        return {{"type": "http.request", "body": body, "more_body": False}}
    async def send(m):
        if m["type"] == "http.response.start": got["status"] = m["status"]
        else: got["body"] += m.get("body", b"")
    await front({{"type": "http", "method": method, "path": path, "headers": headers}}, receive, send)
    return got
h = asyncio.run(call("/healthz", "GET", b""))
c = asyncio.run(call("/v1/compile", "POST", {_compile()!r}))
front.svc.load_engine(lint=False)
g = asyncio.run(call("/v1/gesture", "POST", b'{{"text": "Hello, nice to meet you"}}'))
print(json.dumps({{"healthz": h["status"], "compile": c["status"], "same": c["body"] == {answers["json"]!r},
                  "gesture": g["status"], "gesture_name": json.loads(g["body"])["gesture"],
                  "built": front.app is not None, "fastapi": "fastapi" in sys.modules,
                  "pydantic": "pydantic" in sys.modules, "starlette": "starlette" in sys.modules}}))
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout.strip().splitlines()[-1])
    assert got == {"healthz": 200, "compile": 200, "same": True, "gesture": 200, "gesture_name": "hello",
                   "built": False, "fastapi": False,
                   "pydantic": False, "starlette": False}, got
