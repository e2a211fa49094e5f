"""`laban serve` against its own OpenAPI document, as a client nobody here wrote sees it:
schemathesis' own command line, ``st run URL --checks all``, against a live `laban serve`
started here on loopback with a token (bounded: examples per operation and seconds).

Zero failures expected from every check (no 5xx, status codes, content types and
headers as documented, bodies matching the response schemas, schema-valid requests
accepted, schema-violating ones rejected, undeclared methods answered 405 with `Allow`,
the token not ignored). The one allowance is in ../schemathesis.toml: a `score_lab` (or
`text`) that is a string but not a score is a 422 on the three operations that take .lab
text. No schema can say it: positive_data_acceptance compares the status with a fixed list
(2xx, 3xx, 401, 403, 404, 409, 429, 5xx), not with the responses the document declares, so
a declared 422 does not help; and which strings are scores is not a JSON Schema string
constraint (nested braces are not a regular language, `play w` needs an earlier `phrase w`,
and the sample limit ties the score's duration to the sibling field `rate`).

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


def _get(url: str, token: str | None = None) -> tuple[int, dict]:
    req = urllib.request.Request(url, headers={"Authorization": f"Bearer {token}"} if token else {})
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def test_st_run_checks_all_finds_nothing(live, tmp_path):
    assert ST is not None, "schemathesis (the dev extra) installs the `st` command"
    url, token = live
    status, doc = _get(url + "/openapi.json", token)
    assert status == 200
    n_ops = sum(1 for item in doc["paths"].values() for m in item if m in ("get", "post", "put", "patch", "delete"))
    cmd = [ST, "--config-file", str(ROOT / "schemathesis.toml"), "run", url + "/openapi.json", "--checks", "all",
           # Bounded by examples, not by time: with --max-time, fuzzing and stateful testing
           # repeat until the budget is spent (the run took all of its 240 s). Every phase runs:
           # examples, coverage (~1000 cases the document fixes: each enum value, boundary,
           # missing field and undeclared method), fuzzing (6 cases an operation) and stateful.
           # One worker: hypothesis' lambda-description cache is not thread-safe (-w 2 raised
           # FlakyFailure in the coverage phase here).
           "-H", f"Authorization: Bearer {token}", "--max-examples", "6", "--seed", "20",
           "--generation-database", "none", "--no-color", "--request-timeout", "25",
           # ST112's default limit is 10 s: a timing bound, which tests do not hold (the machine
           # sets it; benchmarks/bench_serve.py measures latency). The largest compile the
           # limits allow (60000 samples) takes ~11-13 s on this machine under load.
           "--max-response-time", "60"]
    env = dict(os.environ, NO_COLOR="1")
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=400, cwd=tmp_path, env=env)
    out = run.stdout + run.stderr
    assert token not in out  # schemathesis filters the header; so does the service
    assert run.returncode == 0, out[-6000:]
    assert re.search(rf"Tested:\s+{n_ops}\b", out), out[-3000:]  # every operation of the document, on every path
    for phase in ("Examples", "Coverage", "Fuzzing", "Stateful"):  # every phase ran (none skipped for lack of time)
        assert re.search(rf"\b{phase} \(in [\d.]+s\)", out), (phase, out[-3000:])
    assert re.search(r"\bno issues found\b|\b\d+ passed\b", out, re.I), out[-3000:]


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
    assert sorted(ERRORS) == [400, 401, 404, 405, 408, 413, 415, 422, 429, 503]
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
