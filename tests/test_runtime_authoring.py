"""The authoring endpoints the studio uses (documented service API): lint, format, staff,
library sources, robot models, and the workspace's file access."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import fastapi  # noqa: F401  # the dev extra: a hard dependency of the suite
from fastapi.testclient import TestClient  # noqa: E402

from laban.backends.runtime.server import ServiceConfig, create_app  # noqa: E402

SCORE = "score s {\n  timing ms\n\n  pose 500 { right_arm: forward high }\n  pose 500 { right_arm: place low }\n}\n"


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    ws = tmp_path_factory.mktemp("ws")
    (ws / "a.lab").write_text(SCORE, encoding="utf-8")
    (ws / "notes.txt").write_text("not a score", encoding="utf-8")
    app = create_app(ServiceConfig(workspace=str(ws)))
    with TestClient(app) as c:
        c.ws = ws
        yield c


@pytest.fixture(scope="module")
def plain():
    with TestClient(create_app(ServiceConfig())) as c:
        yield c


def test_lint_locates_a_mistake_with_its_end(client):
    r = client.post("/v1/lint", json={"text": SCORE.replace("forward high", "froward high")})
    d = r.json()["diagnostics"][0]
    assert r.status_code == 200 and d["code"] == "LAB-E008" and (d["line"], d["col"]) == (4, 25)
    assert (d["end_line"], d["end_col"]) == (4, 32) and "forward" in d["hint"]
    clean = client.post("/v1/lint", json={"text": SCORE}).json()["diagnostics"]
    assert not [x for x in clean if x["severity"] == "error"]


def test_format_and_its_syntax_error(client):
    r = client.post("/v1/format", json={"text": SCORE.replace("  pose", "pose")})
    assert r.status_code == 200 and r.json() == {"text": SCORE, "changed": True}
    bad = client.post("/v1/format", json={"text": "score s { pose }"})
    assert bad.status_code == 200 and bad.json()["built"] is False and bad.json()["error"]["line"] == 1


def test_staff_gives_the_picture_and_its_time_axis(client):
    r = client.post("/v1/staff", json={"text": SCORE}).json()
    assert r["svg"].startswith("<svg") and 'data-line="4"' in r["svg"]
    assert [(s["column"], s["line"], s["start"], s["end"]) for s in r["symbols"]] == [
        ("right_arm", 4, 0.0, 0.5), ("right_arm", 5, 0.5, 1.0)]
    assert r["duration"] == 1.0 and r["px_per_s"] > 0 and r["y0"] > 0
    assert client.post("/v1/staff", json={"gesture": "hello"}).status_code == 200
    assert client.post("/v1/staff", json={}).json()["error"]["code"] == "RUN-E103"
    assert client.post("/v1/staff", json={"gesture": "helo"}).status_code == 422  # not in the enum: refused
    bad = client.post("/v1/staff", json={"text": "score s { pose }"})  # a text that does not build: its diagnostics
    assert bad.status_code == 200 and bad.json()["built"] is False and bad.json()["error"]["code"].startswith("LAB-")


def test_library_source_and_robot_model(client):
    g = client.get("/v1/gestures/hello").json()
    assert g["file"].endswith(".lab") and "score hello" in g["source"] and "hello" in g["concepts"]
    assert client.get("/v1/gestures/nope").json()["error"]["code"] == "RUN-E110"
    u = client.get("/v1/robots/pepper/urdf")
    assert u.status_code == 200 and "<robot" in u.text and u.headers["content-type"].startswith("application/xml")
    assert client.get("/v1/robots/r2d2/urdf").status_code == 404


def test_mesh_robots_serve_the_meshes_their_urdf_names(client):
    u = client.get("/v1/robots/talos/urdf").text
    assert "package://" not in u and "/v1/robots/talos/files/" in u
    key = u.split("/v1/robots/talos/files/", 1)[1].split('"', 1)[0]
    f = client.get(f"/v1/robots/talos/files/{key}")
    assert f.status_code == 200 and len(f.content) > 100
    assert client.get("/v1/robots/talos/files/../../etc/passwd").status_code == 404


def test_workspace_reads_and_writes_lab_files_inside_it_only(client):
    assert client.get("/v1/workspace").json()["files"] == ["a.lab"]
    assert client.get("/v1/workspace/files/a.lab").json()["text"] == SCORE
    new = SCORE.replace("500", "600")
    assert client.put("/v1/workspace/files/a.lab", json={"text": new}).status_code == 200
    assert (client.ws / "a.lab").read_text(encoding="utf-8") == new
    for bad in ("notes.txt", "../outside.lab", "%2e%2e/outside.lab"):
        r = client.put(f"/v1/workspace/files/{bad}", json={"text": "x"})
        assert r.status_code in (403, 404), bad
    assert not (client.ws.parent / "outside.lab").exists()
    assert (client.ws / "notes.txt").read_text() == "not a score"


def test_no_workspace_on_a_plain_service(plain):
    r = plain.get("/v1/workspace")
    assert r.status_code == 404 and r.json()["error"]["code"] == "RUN-E111"
    assert plain.get("/studio/").status_code == 200 and "laban studio" in plain.get("/studio/").text
    assert plain.get("/studio/vendor/three/build/three.module.js").status_code == 200


def test_a_users_robot_toml_is_served_beside_the_bundled_robots(tmp_path):
    from laban.backends.robots import get_robot

    src = get_robot("gesturebot")
    toml = Path(src.path).read_text(encoding="utf-8").replace('name = "gesturebot"', 'name = "mybot"', 1)
    (tmp_path / "robot.toml").write_text(toml, encoding="utf-8")
    shutil.copy(src.urdf_path, tmp_path / Path(src.urdf_path).name)
    with TestClient(create_app(ServiceConfig(robots=(str(tmp_path / "robot.toml"),)))) as c:
        assert "mybot" in {r["name"] for r in c.get("/v1/robots").json()["robots"]}
        t = c.post("/v1/compile", json={"gesture": "hello", "robot": "mybot"})
        assert t.status_code == 200 and t.json()["robot"] == "mybot"
        assert "<robot" in c.get("/v1/robots/mybot/urdf").text
