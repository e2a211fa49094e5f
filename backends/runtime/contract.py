"""The service's HTTP contract in one place: the error model, the table of error
responses, request-body conventions and the finishing pass over the OpenAPI document.

Every endpoint inherits all of it by being a FastAPI route of the app: the finishing
pass (:func:`finish_openapi`) walks every operation of the generated document and adds
the error responses that the guard (``runtime.guard``) and the handlers can give it,
the bearer security requirement when a token is set, the ``oneOf`` of request bodies
that demand exactly one of several fields, and the live enums (robots, gestures). A new
route declares only what is its own (``responses=errors(429)`` when it queues on the
compile thread, examples on its models).

Conventions of request bodies (:class:`Body`):

- no unknown fields, no coercion (``"3"`` is not a seed, ``true`` is not a number);
- an integer field accepts any JSON number with no fractional part (``561043.0``), as
  JSON Schema's ``integer`` does;
- an optional field without a value is absent, not ``null`` (its schema has no ``null``
  and no ``default: null``), unless its type says ``| None`` on purpose;
- ``ONE_OF = ("a", "b")``: exactly one of the fields must be given (``oneOf`` in the
  document, RUN-E103 naming the field otherwise);
- ``EXAMPLES = ({...}, ...)``: request examples, in the document (and valid: a test
  sends each one and expects a 2xx).

Texts that are .lab source (``score_lab`` of /v1/compile, ``text`` of /v1/format and
/v1/staff) are strings to the schema: any string matches it, so any string is accepted,
and one that does not build is answered 200 with :class:`NotBuilt` (``{"built": false,
"error": {...diagnostics}}``), the way ``/v1/lint`` answers with its findings. A 422 is
for a request that does not match its schema (a wrong type, an unknown field, a gesture
or robot not in the enum, neither or both of a oneOf).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar, Iterable, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, model_validator
from pydantic_core import PydanticCustomError

from .wire import error_body, not_built  # noqa: F401  # not_built: the NotBuilt body, re-exported here

__all__ = ["ERRORS", "Body", "JsonInt", "json_int", "ErrorResponse", "NotBuilt", "not_built", "errors", "finish_openapi",
           "ONE_OF_ERROR"]


# -- the error model --------------------------------------------------------------------------


class Diag(BaseModel):
    code: str
    severity: str
    message: str
    line: int | None = None
    col: int | None = None
    hint: str | None = None


class ErrorDetail(BaseModel):
    code: str
    message: str
    field: str | None = None
    line: int | None = None
    col: int | None = None
    hint: str | None = None
    diagnostics: list[Diag] = []


class ErrorResponse(BaseModel):
    """Every answer that is not a 2xx has this body (``application/json``)."""

    model_config = ConfigDict(json_schema_extra={"examples": [{"error": {
        "code": "LAB-E008", "message": "'lefty' is not a direction", "field": "score_lab", "line": 2, "col": 24,
        "hint": "did you mean 'left'?", "diagnostics": [
            {"code": "LAB-E008", "severity": "error", "message": "'lefty' is not a direction", "line": 2, "col": 24}]}}]})
    error: ErrorDetail


class NotBuilt(BaseModel):
    """The answer (200) of an operation that builds .lab text, when that text is not a
    score that builds. The request was well formed (it matched its schema, and JSON
    Schema has no grammar for .lab), so it is not refused: the service did what was asked,
    and what came out is the compiler's diagnostics, with line and col, as ``laban
    compile`` prints them. ``built`` is always ``false`` (what a client tests); ``error``
    has the fields of the error model. Requests that do not match their schema are
    still refused (422)."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"built": False, "error": {
        "code": "LAB-E008", "message": "'lefty' is not a direction", "field": "score_lab", "line": 2, "col": 24,
        "hint": "did you mean 'left'?", "diagnostics": [
            {"code": "LAB-E008", "severity": "error", "message": "'lefty' is not a direction", "line": 2, "col": 24}]}}]})
    built: Literal[False] = Field(..., description="always false: the text did not build (a product has no `built`)")
    error: ErrorDetail


# status -> (name of the reusable response, description, example error code)
ERRORS: dict[int, tuple[str, str, str]] = {
    400: ("BadRequest", "the body is not JSON (or not UTF-8): error.field is `body`", "RUN-E105"),
    401: ("Unauthorized", "no `Authorization: Bearer TOKEN` header, or a wrong token (`WWW-Authenticate: Bearer`)",
          "RUN-E106"),
    403: ("Forbidden", "understood and refused: a workspace path that leaves the workspace or is not a .lab file",
          "RUN-E112"),
    404: ("NotFound", "no such path", "RUN-H404"),
    405: ("MethodNotAllowed", "the path does not take this method; the `Allow` header lists those it takes",
          "RUN-H405"),
    408: ("RequestTimeout", "the request body did not arrive in time (a slow or stalled client)", "RUN-E107"),
    413: ("PayloadTooLarge", "the request body is over the size limit", "RUN-E101"),
    415: ("UnsupportedMediaType", "the body is not `application/json`", "RUN-E108"),
    422: ("UnprocessableContent", "a bad field, named in error.field (a score that does not build carries its "
                                  "diagnostics with line and col)", "RUN-E100"),
    429: ("TooManyRequests", "too many compiles waiting; try again after `Retry-After` seconds", "RUN-E109"),
    503: ("ServiceUnavailable", "the request outlived the server's timeout (`Retry-After` seconds)", "RUN-E102"),
}

# The guard can answer these to any request; a body's operations add 400/415/422.
GUARD_ERRORS = (408, 413, 503)
BODY_ERRORS = (400, 415, 422)
HEADERS = {401: "WWW-Authenticate", 405: "Allow", 429: "Retry-After", 503: "Retry-After"}


def errors(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` of a route for errors that are its own (e.g. ``errors(429)``)."""
    return {s: {"model": ErrorResponse, "description": ERRORS[s][1]} for s in statuses}


# -- request bodies ---------------------------------------------------------------------------


def _integral(v: Any) -> Any:
    """JSON Schema's ``integer`` is any number with a zero fractional part: ``3.0`` is 3."""
    if isinstance(v, float) and math.isfinite(v) and v.is_integer():
        return int(v)
    return v


JsonInt = Annotated[int, BeforeValidator(_integral)]


def json_int(ge: int | None = None, le: int | None = None) -> Any:
    """An integer field with bounds, as JSON Schema counts integers. (The bounds go
    before the validator: after it, pydantic writes them as ``ge``/``le``, which JSON
    Schema does not know, inside an ``anyOf`` with null.)"""
    return Annotated[int, Field(ge=ge, le=le), BeforeValidator(_integral)]

ONE_OF_ERROR = "one_of"


def _body_schema(schema: dict[str, Any], cls: type) -> None:
    props = schema.get("properties", {})
    for name, field in cls.model_fields.items():  # type: ignore[attr-defined]
        p = props.get(field.alias or name)
        if p is not None and "default" in p and p["default"] is None and "anyOf" not in p:
            del p["default"]  # absent means "not given"; null is not a value of the field
    if getattr(cls, "EXAMPLES", ()):
        schema["examples"] = list(cls.EXAMPLES)
    one_of: tuple[str, ...] = getattr(cls, "ONE_OF", ())
    if one_of:
        schema["oneOf"] = [{"required": [n]} for n in one_of]


class Body(BaseModel):
    """Base of request bodies (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", strict=True, json_schema_extra=_body_schema)
    ONE_OF: ClassVar[tuple[str, ...]] = ()
    EXAMPLES: ClassVar[tuple[dict[str, Any], ...]] = ()

    @model_validator(mode="after")
    def _exactly_one(self) -> "Body":
        if self.ONE_OF:
            given = [n for n in self.ONE_OF if n in self.model_fields_set]
            if len(given) != 1:
                names = " and ".join(self.ONE_OF)
                field = given[1] if given else self.ONE_OF[0]
                raise PydanticCustomError(ONE_OF_ERROR, "give exactly one of {names}", {"names": names, "field": field})
        return self


# -- the finishing pass -----------------------------------------------------------------------


def _ref(status: int) -> dict[str, str]:
    return {"$ref": f"#/components/responses/{ERRORS[status][0]}"}


def _response(status: int) -> dict[str, Any]:
    name, description, code = ERRORS[status]
    r: dict[str, Any] = {"description": description, "content": {"application/json": {
        "schema": {"$ref": "#/components/schemas/ErrorResponse"},
        "example": {"error": {"code": code, "message": description, "field": None, "diagnostics": []}}}}}
    if status in HEADERS:
        r["headers"] = {HEADERS[status]: {"schema": {"type": "string"}, "description": {
            401: "`Bearer`", 405: "the methods this path takes", 429: "seconds", 503: "seconds"}[status]}}
    return r


def finish_openapi(doc: dict[str, Any], *, auth: bool, public: Iterable[str], enums: dict[str, list[str]]) -> dict[str, Any]:
    """Complete FastAPI's document in place (see the module docstring). ``public``: paths
    that need no token; ``enums``: ``x-enum`` name -> values (a field declared with
    ``json_schema_extra={"x-enum": name}`` gets ``enum: values``)."""
    public = set(public)
    comps = doc.setdefault("components", {})
    schemas = comps.setdefault("schemas", {})
    if "ErrorResponse" not in schemas:
        from pydantic.json_schema import models_json_schema

        _, defs = models_json_schema([(ErrorResponse, "serialization")], ref_template="#/components/schemas/{model}")
        schemas.update(defs.get("$defs", {}))
    comps["responses"] = {ERRORS[s][0]: _response(s) for s in sorted(ERRORS) if auth or s != 401}
    if auth:
        comps["securitySchemes"] = {"bearer": {"type": "http", "scheme": "bearer",
                                               "description": "`laban serve --token-file F` (or LABAN_TOKEN)"}}
    for schema in schemas.values():
        for p in schema.get("properties", {}).values():
            name = p.pop("x-enum", None)
            if name is not None and enums.get(name):  # none known (no espeak-ng): no enum, not an empty one
                p["enum"] = list(enums[name])
    for path, item in doc.get("paths", {}).items():
        for method, op in item.items():
            if method not in ("get", "put", "post", "delete", "patch", "options", "head", "trace"):
                continue
            resp = op.get("responses", {})
            statuses = set(GUARD_ERRORS) | (set(BODY_ERRORS) if "requestBody" in op else set())
            statuses |= {int(s) for s in resp if s.isdigit() and int(s) >= 400}
            if auth and path not in public:
                statuses.add(401)
                op["security"] = [{"bearer": []}]
            ok = {k: v for k, v in resp.items() if not (k.isdigit() and int(k) >= 400)}
            op["responses"] = {**ok, **{str(s): _ref(s) for s in sorted(statuses)}}
    for unused in ("HTTPValidationError", "ValidationError"):  # FastAPI's own 422 model, replaced above
        schemas.pop(unused, None)
    return doc
