"""`laban serve`: endpoints, JSON errors naming the field (with line/col for scores),
body limit, timeout. The real app (engine, library, compiler) through Starlette's
TestClient; no network."""

from __future__ import annotations

import json
import re

import pytest

import fastapi  # noqa: F401  # the dev extra: a hard dependency of the suite

import warnings  # noqa: E402

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient  # noqa: E402

BAD_LAB = "score x {\n  pose 500 { left_arm: lefty high }\n}\n"
BOMB = "score x {\n  phrase w { pose 1 { left_arm: left high } }\n  repeat 1000000000 { play w }\n}\n"
LONG = "score x {\n  pose 99999999 { left_arm: left high }\n}\n"
WAVE = "score wave {\n  timing ms\n  pose 500 { left_arm: left high }\n  pose 500 { left_arm: place low }\n}\n"


@pytest.fixture(scope="module")
def client():
    from laban.backends.runtime.server import ServiceConfig, create_app

    with TestClient(create_app(ServiceConfig(max_body=16 * 1024))) as c:
        yield c


# (path, body, status, error code, field, line, col)
ERRORS = [
    ("/v1/gesture", {}, 422, "RUN-E100", "text", None, None),
    ("/v1/gesture", {"text": 3}, 422, "RUN-E100", "text", None, None),
    ("/v1/gesture", {"text": "hi", "seed": -1}, 422, "RUN-E100", "seed", None, None),
    ("/v1/gesture", {"text": "hi", "seed": True}, 422, "RUN-E100", "seed", None, None),
    ("/v1/gesture", {"text": "hi", "seed": "3"}, 422, "RUN-E100", "seed", None, None),
    ("/v1/gesture", {"text": "hi", "colour": "red"}, 422, "RUN-E100", "colour", None, None),
    ("/v1/gesture", {"text": "x" * 5000}, 422, "RUN-E100", "text", None, None),
    ("/v1/gesture", b"{not json", 400, "RUN-E105", "body", None, None),
    ("/v1/gesture", b"\xff\xfe", 400, "RUN-E105", "body", None, None),
    ("/v1/gesture", b"[1, 2]", 422, "RUN-E100", "body", None, None),
    ("/v1/compile", {"robot": "pepper"}, 422, "RUN-E103", "score_lab", None, None),
    ("/v1/compile", {"gesture": "hello4", "score_lab": WAVE}, 422, "RUN-E103", "gesture", None, None),
    ("/v1/compile", {"gesture": "helo4"}, 422, "LAB-E022", "gesture", None, None),
    ("/v1/compile", {"gesture": "hello4", "robot": "peper"}, 422, "ROB-E001", "robot", None, None),
    ("/v1/compile", {"gesture": "hello4", "robot": "../robots/pepper/robot.toml"}, 422, "ROB-E001", "robot", None, None),
    ("/v1/compile", {"gesture": "hello4", "format": "xml"}, 422, "RUN-E100", "format", None, None),
    ("/v1/compile", {"gesture": "hello4", "rate": 0}, 422, "RUN-E100", "rate", None, None),
    ("/v1/compile", {"gesture": "hello4", "duration": -1}, 422, "RUN-E100", "duration", None, None),
]

# Well-formed requests whose score does not build (or is too big): answered 200 with the
# diagnostics (contract.NotBuilt), whatever the format: (body, error code, field, line, col)
NOT_BUILT = [
    ({"score_lab": BAD_LAB}, "LAB-E008", "score_lab", 2, 24),
    ({"score_lab": BAD_LAB, "format": "csv"}, "LAB-E008", "score_lab", 2, 24),
    ({"score_lab": "score x {\n  pose 500 { left_arm: left high }\n"}, "LAB-E011", "score_lab", 2, 35),
    ({"score_lab": BOMB}, "RUN-E020", "score_lab", 3, 3),
    ({"score_lab": LONG}, "RUN-E021", "score_lab", None, None),
    ({"score_lab": WAVE, "rate": 1000, "duration": 100}, "RUN-E022", "score_lab", None, None),
]


@pytest.mark.parametrize("path,body,status,code,field,line,col", ERRORS)
def test_errors_name_the_field(client, path, body, status, code, field, line, col):
    if isinstance(body, bytes):
        r = client.post(path, content=body, headers={"content-type": "application/json"})
    else:
        r = client.post(path, json=body)
    assert r.status_code == status, r.text
    assert r.headers["content-type"].startswith("application/json")
    err = r.json()["error"]
    assert (err["code"], err["field"]) == (code, field), err
    assert err["message"]
    if line is not None:
        assert (err["line"], err["col"]) == (line, col), err
        assert err["diagnostics"][0]["line"] == line


@pytest.mark.parametrize("body,code,field,line,col", NOT_BUILT)
def test_a_score_that_does_not_build_is_answered_with_its_diagnostics(client, body, code, field, line, col):
    r = client.post("/v1/compile", json=body)
    assert r.status_code == 200 and r.headers["content-type"].startswith("application/json"), r.text
    d = r.json()
    assert set(d) == {"built", "error"} and d["built"] is False
    err = d["error"]
    assert (err["code"], err["field"]) == (code, field) and err["message"], err
    assert err["diagnostics"] and err["diagnostics"][0]["code"] == code
    if line is not None:
        assert (err["line"], err["col"]) == (line, col), err
        assert err["diagnostics"][0]["line"] == line
    assert client.post("/v1/compile", json=body).json() == d  # the same answer (cached)


def test_unknown_path_and_method_are_json(client):
    for r, status in ((client.get("/v1/nothing"), 404), (client.get("/v1/gesture"), 405)):
        assert r.status_code == status
        assert r.json()["error"]["code"] == f"RUN-H{status}"


def test_body_limit_by_header_and_by_stream(client):
    r = client.post("/v1/gesture", content=json.dumps({"text": "x" * 20000}), headers={"content-type": "application/json"})
    assert r.status_code == 413 and r.json()["error"]["field"] == "body"

    def chunks():  # no Content-Length: the guard counts the bytes as they arrive
        yield b'{"text": "'
        for _ in range(40):
            yield b"y" * 1000
        yield b'"}'

    r = client.post("/v1/gesture", content=chunks(), headers={"content-type": "application/json"})
    assert r.status_code == 413 and r.json()["error"]["code"] == "RUN-E101"
    assert client.get("/healthz").json()["status"] == "ok"  # still serving


def test_gesture(client):
    from laban.compiler.pipeline import score_from_source
    from laban.stdlib_gestures import library

    r = client.post("/v1/gesture", json={"text": "Hello, nice to meet you"})
    assert r.status_code == 200
    d = r.json()
    assert list(d) == ["text", "concept", "gesture", "trigger_word", "score_lab", "score_json"]
    assert (d["text"], d["concept"], d["trigger_word"]) == ("Hello, nice to meet you", "hello", "nice to meet you")
    built = score_from_source(d["score_lab"])
    assert built.name == d["gesture"] == d["score_json"]["name"]
    assert dict(built.columns) == dict(library().get(d["gesture"]).columns)  # the text is the library's score
    cols = d["score_json"]["columns"]
    assert cols and all({"start", "duration", "value", "line", "col"} <= set(s) for c in cols.values() for s in c)
    again = client.post("/v1/gesture", json={"text": "Hello, nice to meet you"}).json()
    assert again == d  # stateless: no history between requests
    assert re.fullmatch(r"app;dur=\d+\.\d{3}", r.headers["server-timing"])  # the service's own time [ms]


def test_gesture_seed_is_reproducible(client):
    a = [client.post("/v1/gesture", json={"text": "hello there", "seed": s}).json()["gesture"] for s in range(6)]
    b = [client.post("/v1/gesture", json={"text": "hello there", "seed": s}).json()["gesture"] for s in range(6)]
    assert a == b


def test_empty_text_is_a_beat(client):
    d = client.post("/v1/gesture", json={"text": ""}).json()
    assert d["concept"] == "beat" and d["trigger_word"] is None


def test_compile_matches_laban_compile(client):
    from laban.backends.compile import compile_gesture

    r = client.post("/v1/compile", json={"gesture": "hello4", "robot": "nao"})
    assert r.status_code == 200
    assert r.json() == json.loads(compile_gesture("hello4", "nao").to_json())
    r = client.post("/v1/compile", json={"score_lab": WAVE, "robot": "pepper", "duration": 2.0, "rate": 25})
    d = r.json()
    assert d["gesture"] == "wave" and d["rate"] == 25 and d["duration"] >= 2.0 - 1e-6
    from laban.backends.trajectory import Trajectory, check_limits

    assert check_limits(Trajectory.from_dict(d), "pepper") == []


def test_compile_formats(client):
    r = client.post("/v1/compile", json={"gesture": "hello4", "format": "csv"})
    assert r.headers["content-type"].startswith("text/csv") and r.text.startswith("time,HeadYaw")
    d = client.post("/v1/compile", json={"gesture": "hello4", "format": "naoqi"}).json()
    assert set(d) >= {"names", "angleLists", "timeLists", "isAbsolute"}


def test_listings(client):
    g = client.get("/v1/gestures").json()
    names = {x["name"] for x in g["gestures"]}
    assert "hello4" in names and any(c["name"] == "hello" for c in g["concepts"])
    robots = {r["name"] for r in client.get("/v1/robots").json()["robots"]}
    assert {"pepper", "nao"} <= robots
    h = client.get("/healthz").json()
    assert h["status"] == "ok" and h["gestures"] == len(names) and h["engine"] == "ready"
    doc = client.get("/openapi.json").json()
    assert set(doc["paths"]) == {"/v1/gesture", "/v1/compile", "/v1/speech", "/v1/gestures", "/v1/robots", "/healthz",
                                 "/v1/lint", "/v1/format", "/v1/staff", "/v1/gestures/{name}", "/v1/robots/{name}/urdf",
                                 "/v1/robots/{name}/files/{key}", "/v1/workspace", "/v1/workspace/files/{path}"}
    assert "ErrorResponse" in doc["components"]["schemas"]


def test_request_timeout_then_still_serving():
    from laban.backends.runtime.server import ServiceConfig, create_app

    slow = "score slow {\n  timing ms\n  phrase w { pose 50 { left_arm: left high } pose 50 { left_arm: place low } }\n" \
           "  repeat 400 { play w }\n}\n"  # 800 symbols: about a second of IK
    with TestClient(create_app(ServiceConfig(timeout=0.05))) as c:
        r = c.post("/v1/compile", json={"score_lab": slow})
        assert r.status_code == 503 and r.json()["error"]["code"] == "RUN-E102"
        assert int(r.headers["retry-after"]) >= 1
        assert float(r.headers["server-timing"].split("dur=")[1]) >= 50  # it waited its timeout [ms]
        assert c.get("/healthz").status_code == 200


# -- the token ------------------------------------------------------------------------------------

TOKEN = "s3cret-token-for-the-tests-0123"


@pytest.fixture(scope="module")
def locked():
    from laban.backends.runtime.server import ServiceConfig, create_app

    with TestClient(create_app(ServiceConfig(token=TOKEN, max_body=16 * 1024))) as c:
        yield c


@pytest.mark.parametrize("method,path", [("POST", "/v1/gesture"), ("POST", "/v1/compile"), ("GET", "/v1/gestures"),
                                         ("GET", "/v1/robots"), ("GET", "/openapi.json"), ("GET", "/v1/nothing"),
                                         ("TRACE", "/v1/gesture")])
@pytest.mark.parametrize("auth", [None, "Bearer wrong-token-of-the-same-len", "Basic " + TOKEN, TOKEN,
                                  "Bearer " + TOKEN[:-1], "Bearer " + TOKEN + "x"])
def test_every_path_but_healthz_needs_the_token(locked, method, path, auth):
    headers = {"Authorization": auth} if auth else {}
    r = locked.request(method, path, headers=headers, json={"text": "hi"} if method == "POST" else None)
    assert r.status_code == 401, r.text
    assert r.headers["www-authenticate"].startswith("Bearer")
    assert "server-timing" not in r.headers  # a refusal says nothing of how long the check took
    err = r.json()["error"]
    assert err["code"] == "RUN-E106" and err["field"] == "Authorization"
    assert TOKEN not in r.text and "wrong-token" not in r.text  # nothing of what was sent comes back


def test_the_token_opens_the_door(locked):
    ok = {"Authorization": f"Bearer {TOKEN}"}
    assert locked.get("/healthz").status_code == 200  # no token needed
    assert locked.post("/v1/gesture", json={"text": "Hello"}, headers=ok).json()["concept"] == "hello"
    assert locked.post("/v1/gesture", json={"text": "Hello"}, headers={"Authorization": f"bearer  {TOKEN} "}).status_code == 200
    doc = locked.get("/openapi.json", headers=ok).json()
    assert doc["components"]["securitySchemes"]["bearer"]["scheme"] == "bearer"
    assert doc["paths"]["/v1/compile"]["post"]["security"] == [{"bearer": []}]
    assert "security" not in doc["paths"]["/healthz"]["get"]
    r = locked.post("/v1/gesture", content=b"x" * 20000, headers={**ok, "content-type": "application/json"})
    assert r.status_code == 413  # the other doors stay shut behind the first
    assert locked.request("TRACE", "/v1/gesture", headers=ok).status_code == 405


def test_token_sources_and_exposure(tmp_path, monkeypatch):
    from laban.backends.runtime.auth import check_exposure, is_loopback, load_token
    from laban.lang.errors import LabanError

    f = tmp_path / "token"
    f.write_text(f"  {TOKEN}\n")
    assert load_token(f, env={}) == TOKEN
    assert load_token(None, env={"LABAN_TOKEN": TOKEN}) == TOKEN
    assert load_token(f, env={"LABAN_TOKEN": "other-token-0123456789"}) == TOKEN  # the file wins
    assert load_token(None, env={}) is None
    for bad in ("xyzzy", "has-a-space-in the-middle-of-it", ""):
        f.write_text(bad)
        with pytest.raises(LabanError) as e:
            load_token(f, env={})
        assert bad not in str(e.value.diagnostics[0].message) or not bad
    with pytest.raises(LabanError):
        load_token(tmp_path / "missing", env={})
    assert all(is_loopback(h) for h in ("127.0.0.1", "127.8.0.1", "::1", "[::1]", "localhost"))
    assert not any(is_loopback(h) for h in ("0.0.0.0", "::", "10.0.0.1", "192.168.1.2", "robot.local"))
    check_exposure("127.0.0.1", None, False)
    check_exposure("0.0.0.0", TOKEN, False)
    check_exposure("0.0.0.0", None, True)
    with pytest.raises(LabanError) as e:
        check_exposure("0.0.0.0", None, False)
    assert "--no-auth" in e.value.diagnostics[0].hint


def test_allow_header_on_405(client):
    for method, path, allow in (("TRACE", "/v1/gesture", {"POST"}), ("DELETE", "/v1/compile", {"POST"}),
                                ("PUT", "/healthz", {"GET"}), ("POST", "/v1/robots", {"GET"})):
        r = client.request(method, path)
        assert r.status_code == 405 and r.json()["error"]["code"] == "RUN-H405"
        assert {m.strip() for m in r.headers["allow"].split(",")} == allow


@pytest.mark.parametrize("body,expect", [
    ({"text": "hello there", "seed": 12.0}, 200),  # JSON Schema's integer: 12.0 is 12
    ({"text": "hello there", "seed": 1e3}, 200),
    ({"text": "hello there", "seed": None}, 200),
    ({"text": "hello there", "seed": 12.5}, 422),
])
def test_integers_as_json_schema_counts_them(client, body, expect):
    r = client.post("/v1/gesture", json=body)
    assert r.status_code == expect, r.text
    if expect == 200 and body["seed"] is not None:
        assert r.json() == client.post("/v1/gesture", json={**body, "seed": int(body["seed"])}).json()


def test_compile_one_of_and_null_fields(client):
    assert client.post("/v1/compile", json={"gesture": "hello4", "seed": 3.0}).status_code == 200
    for body, field in (({}, "score_lab"), ({"gesture": "hello4", "score_lab": WAVE}, "gesture"),
                        ({"gesture": None}, "gesture"), ({"gesture": "hello4", "duration": None}, "duration")):
        r = client.post("/v1/compile", json=body)
        assert r.status_code == 422 and r.json()["error"]["field"] == field, (body, r.text)


def test_media_type(client):
    for c in (client,):
        r = c.post("/v1/gesture", content=b'{"text": "hi"}', headers={"content-type": "text/plain"})
        assert r.status_code == 415 and r.json()["error"]["code"] == "RUN-E108"
        assert c.post("/v1/gesture", content=b'{"text": "hi"}',
                      headers={"content-type": "application/json; charset=utf-8"}).status_code == 200
        assert c.get("/healthz").status_code == 200
