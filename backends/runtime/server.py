"""`laban serve`: the gesture service (FastAPI on uvicorn), stateless.

    POST /v1/gesture  {"text", "seed"?, "timings"?, "robot"?, "voice"?, "rate"?, "pitch"?}
                                          -> {"text", "concept", "gesture", "trigger_word",
                                             "score_lab", "score_json"[, "words", "speech_duration",
                                             "timeline"]}
    POST /v1/speech   {"text", "voice"?, "rate"?, "pitch"?, "format"?}
                                          -> {"words", "marks", "duration", "wav_base64", ...}
                                             (format wav: audio/wav)
    POST /v1/compile  {"score_lab" | "gesture", "robot"?, "format"?, "seed"?, "rate"?,
                       "duration"?}      -> the trajectory (the JSON of `laban compile`;
                                             format csv -> text/csv, naoqi -> its JSON)
    GET  /v1/gestures, GET /v1/robots, GET /healthz, GET /openapi.json, GET /docs, GET /redoc

The contract (error model, error responses, body conventions, the finished OpenAPI
document) is ``runtime.contract``; the door in front of the app (token, size, media
type, slow clients, timeout) is ``runtime.guard``. Nothing a client sends can stop the
process: scores are size-checked before they are built (``runtime.limits``), compiles
run one at a time (the IK model is not thread-safe) under the request timeout, in a
process of their own under ``laban serve`` (``runtime.compile_worker``: it warms up in
parallel with the service's start), and at most ``max_queue`` of them wait (429 beyond);
under ``laban serve`` their answers are also kept on disk (``runtime.compile_store``), so a
restarted service answers the compiles it answered before without its compile process.
Under ``laban serve`` the server listens with the start-up front (``runtime.front``: no
FastAPI) that answers /healthz, compiles and gestures from the same ``runtime.service``
state while a thread loads the gesture engine and then builds this app (``build_app``);
/v1/gesture answers 503 RUN-E113 until the engine is in.

No state survives a request (caches aside), so any number of workers or machines can
serve behind a load balancer: ``laban serve --workers N``.
"""

from __future__ import annotations

import asyncio
import json
import logging
from concurrent.futures import Executor
from typing import Any, Literal

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field
from starlette.exceptions import HTTPException as StarletteHTTPException

from laban.lang.errors import LabanError

from .contract import ONE_OF_ERROR, Body, ErrorResponse, NotBuilt, errors, finish_openapi, json_int, not_built  # noqa: F401
from .guard import guard
from .service import MAX_TEXT, PUBLIC_PATHS, ApiError, Service, ServiceConfig, api_error_body
from .wire import error_body

__all__ = ["ServiceConfig", "ApiError", "create_app", "build_app", "guard_config", "app_factory"]

_Service = Service  # the name the routes' annotations and older callers use

log = logging.getLogger("laban.serve")



# -- schemas (they are the OpenAPI document; conventions in runtime.contract) ----------------

SEED = "seed of the score's variation blocks and of the engine's draws"
Seed = json_int(ge=0, le=2**31 - 1)


# What espeak-ng can speak (runtime.espeak.check_text): something that is not blank, no
# control characters. In the document, so a schema-valid text is a speakable one.
_SPEAKABLE = r"^[^\x00-\x08\x0b\x0c\x0e-\x1f\x7f]*[^\s\x00-\x08\x0b\x0c\x0e-\x1f\x7f][^\x00-\x08\x0b\x0c\x0e-\x1f\x7f]*$"


class _Voice(Body):
    voice: str = Field("en", description="an espeak-ng voice (en, en-us, fr, ...; the enum lists this service's)",
                       json_schema_extra={"x-enum": "voices"})
    rate: json_int(ge=80, le=450) = Field(175, description="[words/min] speech rate")
    pitch: json_int(ge=0, le=99) = Field(50, description="espeak-ng pitch")


class GestureRequest(_Voice):
    EXAMPLES = ({"text": "Hello, nice to meet you"}, {"text": "I don't like that", "seed": 7},
                {"text": "I really don't like that", "timings": True, "robot": "pepper"})
    text: str = Field(..., max_length=MAX_TEXT, description="the sentence the agent is about to say")
    seed: Seed | None = Field(None, description="null or absent: deterministic choice; else reproducible draws (also the variation seed)")
    timings: bool = Field(False, description="also return espeak-ng's word times (and, with `robot`, the aligned timeline)")
    robot: str = Field(None, description="with `timings`: align the gesture for this bundled robot",
                       json_schema_extra={"x-enum": "robots"})


class WordTiming(BaseModel):
    word: str
    start: float = Field(..., description="[s] onset in the speech audio")
    end: float = Field(..., description="[s] the next word's onset (or the audio's end)")
    stressed: bool | None = None


class GestureResponse(BaseModel):
    model_config = ConfigDict(extra="forbid")
    text: str
    concept: str
    gesture: str
    trigger_word: str | None
    score_lab: str = Field(..., description="the score as .lab text (what an edge compiles)")
    score_json: dict[str, Any] = Field(..., description="the same score as flat IR JSON")
    words: list[WordTiming] | None = Field(None, description="with `timings`: espeak-ng's word times")
    speech_duration: float | None = Field(None, description="with `timings`: [s] length of the speech audio")
    timeline: dict[str, Any] | None = Field(
        None, description="with `timings` and `robot`: words, strokes, schedule and trajectory on one clock (docs/runtime.md)")


class SpeechRequest(_Voice):
    EXAMPLES = ({"text": "Would you like some coffee?", "rate": 160}, {"text": "Hello", "format": "wav"})
    text: str = Field(..., max_length=MAX_TEXT, description="what to say (not blank, no control characters)",
                      json_schema_extra={"pattern": _SPEAKABLE})
    format: Literal["json", "wav"] = Field("json", description="json: timings + base64 WAV; wav: the audio file only")


class SpeechMark(BaseModel):
    name: str
    time: float


class SpeechResponse(BaseModel):
    text: str
    sample_rate: int
    duration: float = Field(..., description="[s] of audio")
    voice: str
    rate_wpm: int
    pitch: int
    words: list[WordTiming]
    marks: list[SpeechMark]
    wav_base64: str = Field(..., description="the audio: 16-bit mono PCM WAV, base64")


class CompileRequest(Body):
    """Exactly one of ``score_lab`` and ``gesture``."""

    EXAMPLES = ({"gesture": "hello4", "robot": "nao"},
                {"score_lab": "score wave {\n  timing ms\n  pose 500 { left_arm: left high }\n  pose 500 { left_arm: place low }\n}\n",
                 "robot": "pepper", "format": "naoqi", "duration": 2.0})
    ONE_OF = ("score_lab", "gesture")
    # No maxLength: the body limit bounds it (413), and limits.check_source bounds what it expands to.
    score_lab: str = Field(None, description=".lab text of the score (or give `gesture`): a score that does not "
                                             "build is answered 200 with `NotBuilt` (its diagnostics)")
    gesture: str = Field(None, description="a library gesture (or give `score_lab`)",
                         json_schema_extra={"x-enum": "gestures"})
    robot: str = Field("pepper", description="a bundled robot (GET /v1/robots)", json_schema_extra={"x-enum": "robots"})
    format: Literal["json", "csv", "naoqi"] = "json"
    seed: Seed = Field(0, description=SEED)
    rate: float = Field(50.0, ge=1.0, le=1000.0, description="[Hz] sampling rate; the trajectory has at most "
                                                             "60000 samples (duration x rate; 422 RUN-E022 beyond)")
    duration: float = Field(None, gt=0.0, le=120.0, description="[s] retime the score to this length first "
                                                                 "(the robot's limits may make it longer)")


class TrajectoryResponse(BaseModel):
    """The JSON of `laban compile` (docs/backends.md)."""

    model_config = ConfigDict(extra="allow")
    schema_: int = Field(..., alias="schema")
    robot: str
    gesture: str
    rate: float
    duration: float
    joints: list[str]
    times: list[float]
    positions: list[list[float]]
    velocities: list[list[float]]


class NaoqiResponse(BaseModel):
    """``format: naoqi``: the arguments of ``ALMotion.angleInterpolation``, and the start pose."""

    model_config = ConfigDict(extra="allow")
    names: list[str]
    angleLists: list[list[float]]
    timeLists: list[list[float]]
    isAbsolute: bool
    start: dict[str, float]


class GestureInfo(BaseModel):
    name: str
    concepts: list[str]


class ConceptInfo(BaseModel):
    name: str
    kind: str
    gestures: list[str]


class GesturesResponse(BaseModel):
    gestures: list[GestureInfo]
    concepts: list[ConceptInfo]


class RobotsResponse(BaseModel):
    robots: list[dict[str, Any]]


class Health(BaseModel):
    status: str
    version: str
    gestures: int
    robots: int
    engine: Literal["loading", "ready"] = Field(..., description="the gesture engine: `loading` for the first seconds "
                                                                 "after a start (/v1/gesture answers 503 RUN-E113; "
                                                                 "compiles are served), then `ready`")
    compiler: Literal["warming", "ready"] = Field(..., description="the compile process: `warming` while it imports the "
                                                                   "compiler and builds the default robot's IK model "
                                                                   "(a compile not stored on disk waits for it), then "
                                                                   "`ready`")


def _error_response(status: int, body: dict, headers: dict[str, str] | None = None) -> Response:
    return Response(json.dumps(body), status_code=status, media_type="application/json", headers=headers)


# -- the service ------------------------------------------------------------------------------


def _speech_call(fn: Any, field: str, *args: Any) -> Any:
    """``fn(*args)`` with its errors as the service's: a bad text or voice is a 422 on
    ``field`` (or ``voice``), a missing espeak-ng a 503."""
    from .speech_service import SpeechUnavailable

    try:
        return fn(*args)
    except LabanError as e:
        code = e.diagnostics[0].code if e.diagnostics else ""
        raise ApiError(422, field="voice" if code == "RUN-E045" else field, err=e)
    except SpeechUnavailable as e:
        raise ApiError(503, "RUN-E044", f"no speech synthesis on this service: {e}", None)


def _check_voice(svc: "_Service", voice: str) -> None:
    svc.check_voice(voice)


async def _with_timings(svc: "_Service", req: GestureRequest, body: bytes) -> bytes:
    import re

    from .speech_service import timing_fields

    if req.robot is not None and req.robot not in svc.robot_names:
        raise ApiError(422, "ROB-E001", f"unknown robot {req.robot!r}; robots are " + ", ".join(svc.robot_names), "robot")
    _check_voice(svc, req.voice)
    d = json.loads(body)
    # The text was accepted for the gesture: nothing in it may now refuse its timings. A
    # blank one has no words; control characters are silence to a listener.
    spoken = re.sub(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]", " ", req.text)
    if not spoken.strip():
        d.update(words=[], speech_duration=0.0, timeline=None)
        return json.dumps(d).encode()
    sel = {k: d[k] for k in ("concept", "gesture", "trigger_word")}
    extra = await svc.on_compile_thread(_speech_call, timing_fields, "text", spoken, sel, d["score_lab"],
                                        req.robot, req.voice, req.rate, req.pitch, local=True)
    d.update(extra)
    return json.dumps(d).encode()


def _validation_error(exc: RequestValidationError) -> Response:
    errs = exc.errors()
    first = errs[0] if errs else {"loc": ("body",), "msg": "invalid request"}
    kind = first.get("type")
    if kind in ("json_invalid", "model_attributes_type") or (kind == "dict_type" and tuple(first.get("loc", ())) == ("body",)):
        status = 422 if kind != "json_invalid" else 400
        msg = (f"request body is not valid JSON: {first.get('ctx', {}).get('error', first.get('msg'))}"
               if kind == "json_invalid" else "request body must be a JSON object")
        return _error_response(status, error_body("RUN-E105" if status == 400 else "RUN-E100", msg, "body"))
    if kind == ONE_OF_ERROR:
        ctx = first.get("ctx", {})
        return _error_response(422, error_body("RUN-E103", f"give exactly one of {ctx.get('names')}", ctx.get("field")))
    loc = [str(p) for p in first.get("loc", ()) if p != "body"]
    field = ".".join(loc) or "body"
    msg = first.get("msg", "invalid request")
    if kind == "missing":
        msg = f"missing field {field!r}"
    elif kind == "extra_forbidden":
        msg = f"unknown field {field!r}"
    return _error_response(422, error_body("RUN-E100", f"{field}: {msg}" if field != "body" else msg, field))


def _allowed(app: Any, scope: dict) -> list[str]:
    from starlette.routing import Match

    methods: set[str] = set()
    for route in app.routes:
        if getattr(route, "methods", None) and route.matches({**scope, "method": next(iter(route.methods))})[0] != Match.NONE:
            methods |= set(route.methods)
    return sorted(methods)


def _handlers(api: Any) -> None:
    @api.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> Response:
        return _validation_error(exc)

    @api.exception_handler(ApiError)
    async def _api(request: Request, exc: ApiError) -> Response:
        return _error_response(exc.status, api_error_body(exc), exc.headers)

    @api.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> Response:
        if exc.status_code == 400:  # a body FastAPI cannot decode (not UTF-8, not JSON)
            return _error_response(400, error_body("RUN-E105", f"request body: {exc.detail}", "body"))
        headers = dict(exc.headers or {})
        if exc.status_code == 405:  # Allow: every method of every route on this path (Starlette names one route's)
            headers["Allow"] = ", ".join(_allowed(request.app, request.scope)) or headers.get("Allow", "")
        return _error_response(exc.status_code, error_body(f"RUN-H{exc.status_code}", str(exc.detail), None), headers)

    @api.exception_handler(Exception)
    async def _internal(request: Request, exc: Exception) -> Response:  # a bug in laban: say so, keep serving
        log.exception("internal error on %s", request.url.path)
        return _error_response(500, error_body("RUN-E500", f"internal error: {type(exc).__name__}", None))


def _routes(api: Any, svc: _Service) -> None:
    @api.post("/v1/gesture", response_model=GestureResponse, summary="choose the gesture for a sentence",
              responses=errors(429))
    async def gesture(req: GestureRequest) -> Response:
        body = svc.gesture_answer(req.text, req.seed, req.voice, req.robot)
        if req.timings:
            body = await _with_timings(svc, req, body)
        return Response(body, media_type="application/json")

    @api.post("/v1/speech", response_model=None, summary="speak a sentence: WAV and word times",
              responses={200: {"description": "the speech", "content": {
                  "application/json": {"schema": {"$ref": "#/components/schemas/SpeechResponse"}},
                  "audio/wav": {"schema": {"type": "string", "format": "binary"}}}}})
    async def speech(req: SpeechRequest) -> Response:
        from .speech_service import speech_body

        _check_voice(svc, req.voice)
        loop = asyncio.get_running_loop()
        body, media = await loop.run_in_executor(None, _speech_call, speech_body, "text",
                                                 req.text, req.voice, req.rate, req.pitch, req.format)
        return Response(body, media_type=media)

    compile_200 = {"description": "the trajectory: `laban compile`'s JSON, the naoqi lists, or CSV; or, when the "
                                  "score does not build, `NotBuilt` (JSON, whatever the `format`): its diagnostics",
                   "content": {"application/json": {"schema": {"anyOf": [
                       {"$ref": "#/components/schemas/TrajectoryResponse"}, {"$ref": "#/components/schemas/NaoqiResponse"},
                       {"$ref": "#/components/schemas/NotBuilt"}]}},
                       "text/csv": {"schema": {"type": "string"}, "example": "time,HeadYaw,HeadPitch\n0.0,0.0,0.0\n"}}}

    @api.post("/v1/compile", response_model=None, summary="compile a score for a robot",
              responses={**errors(429), 200: compile_200})
    async def compile_(req: CompileRequest) -> Response:
        if req.robot not in svc.robot_names:
            import difflib

            close = difflib.get_close_matches(req.robot, svc.robot_names, n=1)
            raise ApiError(422, "ROB-E001", f"unknown robot {req.robot!r}; robots are " + ", ".join(svc.robot_names),
                           "robot", hint=f"did you mean {close[0]!r}?" if close else None)
        hit = await svc.compile_body(req)
        return Response(hit[0], media_type=hit[1])



def _catalogue_routes(api: Any, svc: _Service) -> None:
    """What the service holds: the library, the robots, and its health."""

    @api.get("/v1/gestures", response_model=GesturesResponse, summary="the gesture library and its concepts")
    async def gestures() -> Response:
        return Response(svc.gestures_body, media_type="application/json")

    @api.get("/v1/robots", response_model=RobotsResponse, summary="the bundled robots", responses=errors(429))
    async def robots() -> Response:
        return Response(await svc.robots_body(), media_type="application/json")

    @api.get("/healthz", response_model=Health, summary="liveness (needs no token)")
    async def healthz() -> Response:
        return Response(svc.health_body(), media_type="application/json")


def _openapi(api: Any, svc: _Service, config: ServiceConfig) -> None:
    from fastapi.openapi.utils import get_openapi

    def build() -> dict[str, Any]:
        if api.openapi_schema is None:
            doc = get_openapi(title=api.title, version=api.version, description=api.description, routes=api.routes)
            from pydantic.json_schema import models_json_schema

            _, defs = models_json_schema([(TrajectoryResponse, "serialization"), (NaoqiResponse, "serialization"),
                                          (SpeechResponse, "serialization"),
                                          (ErrorResponse, "serialization"), (NotBuilt, "serialization")],
                                         ref_template="#/components/schemas/{model}")
            doc.setdefault("components", {}).setdefault("schemas", {}).update(defs.get("$defs", {}))
            api.openapi_schema = finish_openapi(doc, auth=config.token is not None, public=PUBLIC_PATHS, enums={
                "robots": list(svc.robot_names), "gestures": list(svc.library.names()), "voices": svc.voices()})
        return api.openapi_schema

    api.openapi = build


def create_app(config: ServiceConfig | None = None, *, pool: Executor | None = None, background: bool = False) -> Any:
    """The ASGI application: FastAPI behind the guard (token, size, media type, slow
    clients, timeout; ``runtime.guard``). ``pool``: the compile executor (default: a
    thread; ``laban serve`` gives ``compile_worker.start_process()``). ``background``:
    return before the gesture engine is loaded and load it on a thread (``Service``)."""
    return build_app(Service(config or ServiceConfig(), pool), engine="thread" if background else "now")


def build_app(svc: Service, *, engine: Literal["now", "thread", "later"] = "now") -> Any:
    """:func:`create_app` on an existing :class:`Service` (``runtime.front`` builds the
    app on the service it already answers from). ``engine``: load the gesture engine
    before returning (``now``), on a thread once the server has started (``thread``), or
    leave it to the caller (``later``: ``svc.load_engine()``)."""
    from .docs_ui import mount_docs
    from .service import guard_config

    config = svc.config
    import contextlib

    @contextlib.asynccontextmanager
    async def lifespan(_app: Any) -> Any:
        svc.serving.set()  # the server is about to listen: the background load may take the CPU
        yield

    api = FastAPI(title="laban gesture service", version=svc.version, docs_url=None, redoc_url=None,
                  description=DESCRIPTION, lifespan=lifespan)
    api.state.service = svc
    _handlers(api)
    _routes(api, svc)
    _catalogue_routes(api, svc)
    from .authoring import Workspace, register_authoring_routes
    from .studio import mount_studio

    register_authoring_routes(api, svc, workspace=Workspace.open(config.workspace) if config.workspace else None,
                              warm=engine == "now")
    mount_studio(api)
    mount_docs(api)
    _openapi(api, svc, config)
    json_routes = frozenset((m, r.path) for r in api.routes if getattr(r, "body_field", None) is not None
                            for m in getattr(r, "methods", ()))
    import gc

    if engine == "thread":
        svc.warm_in_background()
    elif engine == "now":
        svc.warm()
        gc.freeze()  # start-up objects (engine, library, vectors' index) leave the GC's scans
    app = guard(api, guard_config(config, json_routes))
    app.api = api  # type: ignore[attr-defined]  # tests reach the FastAPI object (OpenAPI)
    app.json_routes = json_routes  # type: ignore[attr-defined]  # (METHOD, path) of the routes with a JSON body
    return app


DESCRIPTION = """Sentences to hardware-independent Labanotation scores, and scores to robot trajectories.

Every answer that is not a 2xx is `{"error": {"code", "message", "field", "line"?, "col"?, "hint"?,
"diagnostics"}}` (the `ErrorResponse` schema). Besides those listed for each operation, any path
can answer 404 (no such path) and 405 (with `Allow`). With a token (`laban serve --token-file F`),
every path but `/healthz` and the documentation pages needs `Authorization: Bearer TOKEN`."""


from .front import app_factory  # noqa: E402  # `uvicorn --factory`'s name of old
