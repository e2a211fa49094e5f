"""`laban serve` against its own OpenAPI document, as a client nobody here wrote sees it:
schemathesis' own command line, bare (``st run URL --checks all``: no config file, no
allowance; bounded only by examples per operation and a seed, and by the subprocess's
timeout) against a live `laban serve` started here on loopback, as a new user starts it.

Zero failures expected from every check (no 5xx, status codes, content types and
headers as documented, bodies matching the response schemas, schema-valid requests
accepted, schema-violating ones rejected, undeclared methods answered 405 with `Allow`).
Schema-valid requests are accepted because the service answers what the schema admits:
a .lab text that does not build is answered 200 with its diagnostics
(``contract.NotBuilt``), not refused. A second run against a service with a token (the
header given on the command line, as a user gives it) adds the token checks.

Also the document itself: every example it gives validates against its schema and is
accepted by the service, and every operation carries the error responses.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest

import schemathesis  # noqa: F401  # the dev extra: a hard dependency of the suite
import uvicorn  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]
ST = shutil.which("st", path=str(Path(sys.executable).parent)) or shutil.which("st")


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    """A `laban serve` process on 127.0.0.1 with a token file: (base URL, token)."""
    from laban.backends.runtime.local_service import serve_process

    token = secrets.token_urlsafe(24)
    tf = tmp_path_factory.mktemp("serve") / "token"
    tf.write_text(token + "\n")
    env = {k: v for k, v in os.environ.items() if k != "LABAN_TOKEN"}
    with serve_process(["--token-file", str(tf), "--timeout", "20"], env=env) as sp:
        yield sp.url, token
    assert token not in sp.log  # the token never reaches a log line


@pytest.fixture(scope="module")
def open_live():
    """`laban serve` as a new user starts it on loopback: no token, default options."""
    from laban.backends.runtime.local_service import serve_process

    env = {k: v for k, v in os.environ.items() if k != "LABAN_TOKEN"}
    with serve_process([], env=env) as sp:
        yield sp.url


def _get(url: str, token: str | None = None) -> tuple[int, dict]:
    req = urllib.request.Request(url, headers={"Authorization": f"Bearer {token}"} if token else {})
    try:
        # the first request the start-up front does not answer waits for the FastAPI app's
        # build, which shares the CPU with the compile process's warm-up once the engine is
        # in (runtime.front): seconds on a loaded 2-core runner, not a hang
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def _n_ops(doc: dict) -> int:
    return sum(1 for item in doc["paths"].values() for m in item if m in ("get", "post", "put", "patch", "delete"))


def _st(args: list[str], cwd: Path) -> str:
    """``st ARGS`` in ``cwd`` (a fresh folder: no schemathesis.toml there or above it);
    its output, after asserting it found nothing."""
    assert ST is not None, "schemathesis (the dev extra) installs the `st` command"
    for d in (cwd, *cwd.parents):
        assert not (d / "schemathesis.toml").exists(), d  # bare: st reads no config file
    run = subprocess.run([ST, *args], capture_output=True, text=True, timeout=400, cwd=cwd,
                         env=dict(os.environ, NO_COLOR="1"))
    out = run.stdout + run.stderr
    assert run.returncode == 0, out[-6000:]
    assert re.search(r"\bno issues found\b|\b\d+ passed\b", out, re.I), out[-3000:]
    return out


# Bounds only (no allowance): examples per operation, a seed, no example database in the
# folder. Every phase runs: examples, coverage (~1000 cases the document fixes: each enum
# value, boundary, missing field and undeclared method), fuzzing and stateful. (With
# --max-time, fuzzing and stateful would repeat until the budget is spent.)
BOUNDS = ["--max-examples", "6", "--seed", "20", "--generation-database", "none", "--no-color"]


def test_bare_st_run_checks_all_finds_nothing(open_live, tmp_path):
    url = open_live
    status, doc = _get(url + "/openapi.json")
    assert status == 200
    out = _st(["run", url + "/openapi.json", "--checks", "all", *BOUNDS], tmp_path)
    assert re.search(rf"Tested:\s+{_n_ops(doc)}\b", out), out[-3000:]  # every operation of the document
    for phase in ("Examples", "Coverage", "Fuzzing", "Stateful"):  # every phase ran (none skipped for lack of time)
        assert re.search(rf"\b{phase} \(in [\d.]+s\)", out), (phase, out[-3000:])


def test_st_run_with_the_token_finds_nothing(live, tmp_path):
    url, token = live
    status, doc = _get(url + "/openapi.json", token)
    assert status == 200 and doc["components"]["securitySchemes"]
    out = _st(["run", url + "/openapi.json", "--checks", "all", "-H", f"Authorization: Bearer {token}",
               "--phases", "examples,fuzzing", "--max-examples", "3", "--seed", "20", "--generation-database", "none",
               "--no-color"], tmp_path)
    assert token not in out  # schemathesis filters the header; so does the service
    assert re.search(rf"Tested:\s+{_n_ops(doc)}\b", out), out[-3000:]


def test_the_client_tells_a_trajectory_from_a_score_that_does_not_build(open_live):
    from laban.backends.runtime.client import GestureClient, ScoreNotBuilt

    c = GestureClient(open_live, timeout=30)
    traj = c.compile(gesture="hello4", robot="nao", rate=25)
    assert traj["robot"] == "nao" and traj["joints"] and "built" not in traj
    with pytest.raises(ScoreNotBuilt) as e:
        c.compile(score_lab="score x {\n  pose 500 { left_arm: lefty high }\n}\n")
    assert (e.value.error["code"], e.value.error["line"], e.value.error["col"]) == ("LAB-E008", 2, 24)
    assert "line 2, col 24" in str(e.value)
    c.close()


def test_every_example_validates_and_is_accepted(live):
    import jsonschema_rs  # schemathesis' own validator

    url, token = live
    _, doc = _get(url + "/openapi.json", token)
    schemas = doc["components"]["schemas"]
    resolver_doc = {"components": doc["components"]}
    sent = 0
    for path, item in doc["paths"].items():
        for method, op in item.items():
            body = op.get("requestBody", {}).get("content", {}).get("application/json", {}).get("schema")
            if body is None:
                continue
            schema = schemas[body["$ref"].rsplit("/", 1)[1]]
            if path in ("/v1/gesture", "/v1/compile", "/v1/speech"):  # the service's own bodies have examples
                assert schema.get("examples"), f"{method.upper()} {path}: no request examples"
            for ex in schema.get("examples", ()):
                jsonschema_rs.validate({**schema, **resolver_doc}, ex)
                req = urllib.request.Request(url + path, data=json.dumps(ex).encode(), method=method.upper(), headers={
                    "Authorization": f"Bearer {token}", "Content-Type": "application/json"})
                with urllib.request.urlopen(req, timeout=60) as r:
                    assert 200 <= r.status < 300
                sent += 1
    assert sent >= 2


def test_every_operation_has_the_error_model(live):
    url, token = live
    _, doc = _get(url + "/openapi.json", token)
    from laban.backends.runtime.contract import ERRORS

    responses = doc["components"]["responses"]
    assert sorted(ERRORS) == [400, 401, 403, 404, 405, 408, 413, 415, 422, 429, 503]
    for status, (name, _, _) in ERRORS.items():
        r = responses[name]
        assert r["content"]["application/json"]["schema"] == {"$ref": "#/components/schemas/ErrorResponse"}
        assert r["content"]["application/json"]["example"]["error"]["code"]
    for path, item in doc["paths"].items():
        for method, op in item.items():
            codes = set(op["responses"])
            assert {"408", "413", "503"} <= codes, (method, path, codes)
            if "requestBody" in op:
                assert {"400", "415", "422"} <= codes, (method, path, codes)
            assert ("401" in codes) == (path != "/healthz"), (method, path, codes)
            for c in codes - {"200"}:
                assert op["responses"][c]["$ref"].startswith("#/components/responses/"), (method, path, c)
    # no keyword that is not JSON Schema (a pydantic constraint lost in an anyOf, say)
    text = json.dumps(doc["components"]["schemas"])
    assert not re.search(r'"(ge|le|gt|lt)":', text), "pydantic constraint names in the schemas"
