"""Property tests of `laban serve` against its own OpenAPI document (schemathesis).

Every operation, with schema-valid and schema-violating requests (bounded examples): no
5xx, status codes and content types as documented, bodies matching the response
schemas, invalid requests rejected. The app is the real one (engine, library, compiler).
(schemathesis' pytest plugin does not load under this pytest; hypothesis drives the
strategies directly.)"""

from __future__ import annotations

import pytest

schemathesis = pytest.importorskip("schemathesis")
pytest.importorskip("fastapi")

from hypothesis import HealthCheck, given, settings  # noqa: E402
from schemathesis import GenerationMode  # noqa: E402
from schemathesis.checks import not_a_server_error  # noqa: E402
from schemathesis.specs.openapi.checks import (  # noqa: E402
    content_type_conformance,
    negative_data_rejection,
    response_schema_conformance,
    status_code_conformance,
)

CHECKS = [not_a_server_error, status_code_conformance, content_type_conformance, response_schema_conformance]
OPERATIONS = [("POST", "/v1/gesture", 40), ("POST", "/v1/compile", 40), ("POST", "/v1/speech", 20), ("GET", "/v1/gestures", 3),
              ("GET", "/v1/robots", 3), ("GET", "/healthz", 3),
              ("POST", "/v1/lint", 15), ("POST", "/v1/format", 15), ("POST", "/v1/staff", 15),
              ("GET", "/v1/gestures/{name}", 5), ("GET", "/v1/robots/{name}/urdf", 5),
              ("GET", "/v1/robots/{name}/files/{key}", 5), ("GET", "/v1/workspace", 3),
              ("GET", "/v1/workspace/files/{path}", 5), ("PUT", "/v1/workspace/files/{path}", 5)]


@pytest.fixture(scope="module")
def api_schema():
    from laban.backends.runtime.server import ServiceConfig, create_app

    app = create_app(ServiceConfig(timeout=20.0))
    return schemathesis.openapi.from_asgi("/openapi.json", app)


def test_document_lists_the_operations(api_schema):
    ops = {(r.ok().method.upper(), r.ok().path) for r in api_schema.get_all_operations()}
    assert ops == {(m, p) for m, p, _ in OPERATIONS}


# GET operations take no input: nothing can violate their schema, so valid requests only.
CASES = [(m, p, n, GenerationMode.POSITIVE) for m, p, n in OPERATIONS] + \
        [(m, p, n, GenerationMode.NEGATIVE) for m, p, n in OPERATIONS if m in ("POST", "PUT")]


@pytest.mark.parametrize("method,path,examples,mode", CASES, ids=[f"{m} {p} {g.value}" for m, p, _, g in CASES])
def test_openapi_contract(api_schema, method, path, examples, mode):
    op = api_schema[path][method]
    checks = CHECKS + ([negative_data_rejection] if mode is GenerationMode.NEGATIVE else [])

    @given(op.as_strategy(generation_mode=mode))
    @settings(max_examples=examples, deadline=None, suppress_health_check=list(HealthCheck), database=None)
    def run(case):
        case.call_and_validate(checks=checks)

    run()
