"""`laban serve`: the gesture service (FastAPI on uvicorn), stateless.

    POST /v1/gesture  {"text", "seed"?, "timings"?, "robot"?, "voice"?, "rate"?, "pitch"?}
                                          -> {"text", "concept", "gesture", "trigger_word",
                                             "score_lab", "score_json"[, "words", "speech_duration",
                                             "timeline"]}
    POST /v1/speech   {"text", "voice"?, "rate"?, "pitch"?, "format"?}
                                          -> {"words", "marks", "duration", "wav_base64", ...}
                                             (format wav: audio/wav)
    POST /v1/compile  {"score_lab" | "gesture", "robot", "format"?, "seed"?, "rate"?,
                       "duration"?}      -> the trajectory (the JSON of `laban compile`;
                                             format csv -> text/csv, naoqi -> its JSON)
    GET  /v1/gestures, GET /v1/robots, GET /healthz, GET /openapi.json, GET /docs

Every error is JSON ``{"error": {"code", "message", "field", "line"?, "col"?,
"diagnostics": [...]}}``: 422 for a bad field (a bad score carries the diagnostic with
its line and column), 413 for a body over the limit, 404/405 for a wrong path or method,
504 when a request outlives the timeout. Nothing a client sends can stop the process:
scores are size-checked before they are built (``runtime.limits``), compiles run on one
worker thread (the IK model is not thread-safe) under the request timeout.

No state survives a request (caches aside), so any number of workers or machines can
serve behind a load balancer: ``laban serve --workers N``.
"""

from __future__ import annotations

import asyncio
import json
import logging
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Literal

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field
from starlette.exceptions import HTTPException as StarletteHTTPException

from laban.lang.errors import LabanError

from .cache import LRUCache
from .wire import error_body, score_to_json

__all__ = ["ServiceConfig", "create_app", "app_factory"]

log = logging.getLogger("laban.serve")

MAX_TEXT = 4000  # characters of one sentence


@dataclass(frozen=True)
class ServiceConfig:
    """``max_body`` [bytes] of a request; ``timeout`` [s] per request; ``engine``: the
    gesture engine; ``cache_size``: entries of each response cache."""

    max_body: int = 64 * 1024
    timeout: float = 10.0
    engine: str = "default"
    cache_size: int = 1024
    robots: tuple[str, ...] = ()  # robot.toml paths served beside the bundled robots (laban studio --robot)
    workspace: str | None = None  # a folder of .lab files the authoring endpoints may edit (laban studio DIR)


# -- schemas (they are the OpenAPI document) ---------------------------------------------------


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)  # no coercion: `false` is not a seed


class _Voice(_Strict):
    voice: str = Field("en", min_length=1, max_length=50, description="an espeak-ng voice (en, en-us, fr, ...)")
    rate: int = Field(175, ge=80, le=450, description="[words/min] speech rate")
    pitch: int = Field(50, ge=0, le=99, description="espeak-ng pitch")


class GestureRequest(_Voice):
    text: str = Field(..., max_length=MAX_TEXT, description="the sentence the agent is about to say")
    seed: int | None = Field(None, ge=0, le=2**31 - 1,
                             description="None: deterministic choice; else reproducible draws (also the variation seed)")
    timings: bool = Field(False, description="also return espeak-ng's word times (and, with `robot`, the aligned timeline)")
    robot: str | None = Field(None, max_length=100, description="with `timings`: align the gesture for this bundled robot")


class WordTiming(BaseModel):
    word: str
    start: float = Field(..., description="[s] onset in the speech audio")
    end: float = Field(..., description="[s] the next word's onset (or the audio's end)")
    stressed: bool | None = None


class GestureResponse(BaseModel):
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
    text: str = Field(..., max_length=MAX_TEXT, description="what to say")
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


class CompileRequest(_Strict):
    # No maxLength: the body limit bounds it (413), and limits.check_source bounds what it expands to.
    score_lab: str | None = Field(None, description=".lab text of the score (or give `gesture`)")
    gesture: str | None = Field(None, max_length=200, description="a library gesture name (or give `score_lab`)")
    robot: str = Field("pepper", max_length=100, description="a bundled robot (GET /v1/robots)")
    format: Literal["json", "csv", "naoqi"] = "json"
    seed: int = Field(0, ge=0, le=2**31 - 1, description="seed of the score's variation blocks")
    rate: float = Field(50.0, ge=1.0, le=1000.0, description="[Hz] sampling rate")
    duration: float | None = Field(None, gt=0.0, le=120.0, description="[s] retime the score to this length first")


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
    error: ErrorDetail


class TrajectoryResponse(BaseModel):
    """The schema of `laban compile` (docs/backends.md); ``format: naoqi`` returns
    ``names``/``angleLists``/``timeLists``/``isAbsolute``/``start`` instead."""

    model_config = ConfigDict(extra="allow")
    schema_: int | None = Field(None, alias="schema")
    robot: str | None = None
    gesture: str | None = None
    joints: list[str] | None = None
    times: list[float] | None = None
    positions: list[list[float]] | None = None
    velocities: list[list[float]] | None = None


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


_ERRORS = {
    413: {"model": ErrorResponse, "description": "request body over the size limit"},
    422: {"model": ErrorResponse, "description": "a bad field (named in error.field); a bad score carries line and col"},
    504: {"model": ErrorResponse, "description": "the request outlived the timeout"},
}


class _FieldError(Exception):
    def __init__(self, field: str | None, err: LabanError | None = None, code: str = "RUN-E100", message: str = "",
                 hint: str | None = None, status: int = 422):
        self.field, self.err, self.code, self.message, self.hint, self.status = field, err, code, message, hint, status


def _error_response(status: int, body: dict) -> Response:
    return Response(json.dumps(body), status_code=status, media_type="application/json")


# -- the service ------------------------------------------------------------------------------


class _Service:
    def __init__(self, config: ServiceConfig) -> None:
        from laban import __version__
        from laban.backends.robots import list_robots
        from laban.stdlib_gestures import library
        from laban.stdlib_gestures.engine import get_engine

        self.config = config
        self.version = __version__
        self.engine = get_engine(config.engine)
        self.library = library()
        self.robot_names = list_robots()
        self.robot_paths: dict[str, str] = {}
        for path in config.robots:  # a user's robot.toml: served under its own name
            from laban.backends.robots import get_robot as _get

            name = _get(path).name
            self.robot_paths[name] = path
            if name not in self.robot_names:
                self.robot_names.append(name)
        self.scores: LRUCache[tuple[str, str]] = LRUCache(config.cache_size)  # (gesture, seed) -> json fragments
        self.compiled: LRUCache[tuple[bytes, str]] = LRUCache(config.cache_size)
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="laban-compile")
        idx = self.engine.index
        self.gestures_body = json.dumps({
            "gestures": [{"name": n, "concepts": [c.name for c in idx if n in c.gestures]} for n in self.library.names()],
            "concepts": [{"name": c.name, "kind": c.kind, "gestures": list(c.gestures)} for c in idx],
        }).encode()
        self._robots_body: bytes | None = None

    def warm(self) -> None:
        self.engine.warm()
        self.gesture_body("Hello, nice to meet you", None)

    def robot_ref(self, name: str) -> str:
        """What get_robot takes for a served robot name: a bundled name or a robot.toml path."""
        return self.robot_paths.get(name, name)

    def robots_body(self) -> bytes:
        if self._robots_body is None:
            from laban.backends.robots import get_robot

            self._robots_body = json.dumps({"robots": [get_robot(self.robot_ref(n)).summary()
                                                       for n in self.robot_names]}).encode()
        return self._robots_body

    # /v1/gesture: the engine, then the score's two spellings from a cache
    def score_fragments(self, gesture: str, seed: int) -> tuple[str, str]:
        def make() -> tuple[str, str]:
            from laban.compiler.emit import score_to_lab

            score = self.library.get(gesture, seed=seed)
            return json.dumps(score_to_lab(score)), json.dumps(score_to_json(score), separators=(",", ":"))

        return self.scores.get_or_make((gesture, seed), make)[0]

    def gesture_body(self, text: str, seed: int | None) -> bytes:
        from laban.stdlib_gestures.engine import Gesturer

        sel = Gesturer(self.engine, seed=seed).say(text)  # a fresh history: stateless
        lab, sj = self.score_fragments(sel.gesture, 0 if seed is None else seed)
        return ('{"text":%s,"concept":%s,"gesture":%s,"trigger_word":%s,"score_lab":%s,"score_json":%s}' % (
            json.dumps(text), json.dumps(sel.concept), json.dumps(sel.gesture), json.dumps(sel.trigger_word), lab, sj)).encode()

    # /v1/compile: on the compile thread
    @staticmethod
    def compile_key(req: CompileRequest) -> tuple:
        return (req.score_lab if req.score_lab is not None else "\0" + str(req.gesture), req.robot, req.format, req.seed,
                req.rate, req.duration)

    def compile_body(self, req: CompileRequest) -> tuple[bytes, str]:
        key = self.compile_key(req)
        hit = self.compiled.get(key)
        if hit is not None:
            return hit
        from laban.backends.compile import compile_score
        from laban.backends.robots import get_robot
        from laban.compiler.passes.retime import retime
        from laban.compiler.pipeline import score_from_source

        from .limits import check_score, check_source

        field = "score_lab" if req.score_lab is not None else "gesture"
        try:
            if req.score_lab is not None:
                check_source(req.score_lab, "<score_lab>")
                score = score_from_source(req.score_lab, "<score_lab>", seed=req.seed)
            else:
                score = self.library.get(req.gesture, seed=req.seed)
            check_score(score, rate=req.rate, target_duration=req.duration)
        except LabanError as e:
            raise _FieldError(field, e)
        robot = get_robot(self.robot_ref(req.robot))
        try:
            if req.duration is not None and score.duration:
                score = retime(score, req.duration)
            traj = compile_score(score, robot, rate=req.rate)
        except LabanError as e:
            raise _FieldError(field, e)
        if req.format == "csv":
            out = (traj.to_csv().encode(), "text/csv")
        elif req.format == "naoqi":
            out = (json.dumps(traj.to_naoqi()).encode(), "application/json")
        else:
            out = (traj.to_json().encode(), "application/json")
        self.compiled.put(key, out)
        return out


_NO_TTS = {"model": ErrorResponse, "description": "speech synthesis (espeak-ng) is not installed on the service"}


def _speech_call(fn: Any, field: str, *args: Any) -> Any:
    """``fn(*args)`` with its errors as the service's: a bad text or voice is a 422 on
    ``field`` (or ``voice``), a missing espeak-ng a 503."""
    from .speech_service import SpeechUnavailable

    try:
        return fn(*args)
    except LabanError as e:
        code = e.diagnostics[0].code if e.diagnostics else ""
        raise _FieldError("voice" if code == "RUN-E045" else field, e)
    except SpeechUnavailable as e:
        raise _FieldError(None, code="RUN-E044", message=f"no speech synthesis on this service: {e}", status=503)


async def _with_timings(svc: "_Service", req: GestureRequest, body: bytes) -> bytes:
    from .speech_service import timing_fields

    if req.robot is not None and req.robot not in svc.robot_names:
        raise _FieldError("robot", code="ROB-E001", message=f"unknown robot {req.robot!r}; robots are "
                          + ", ".join(svc.robot_names))
    d = json.loads(body)
    sel = {k: d[k] for k in ("concept", "gesture", "trigger_word")}
    loop = asyncio.get_running_loop()  # the compile thread: the IK model is not thread-safe
    extra = await loop.run_in_executor(svc.pool, _speech_call, timing_fields, "text", req.text, sel, d["score_lab"],
                                       req.robot, req.voice, req.rate, req.pitch)
    d.update(extra)
    return json.dumps(d).encode()


def _guard(app: Any, max_body: int, timeout: float):
    """Pure ASGI middleware: body size limit (Content-Length and streamed bytes) and the
    request timeout (a 504 when the handler has not started its response in time)."""

    async def send_error(send, status: int, body: dict) -> None:
        data = json.dumps(body).encode()
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(data)).encode())]})
        await send({"type": "http.response.body", "body": data})

    async def guarded(scope, receive, send):
        if scope["type"] != "http":
            return await app(scope, receive, send)
        for k, v in scope.get("headers", ()):
            if k == b"content-length":
                try:
                    n = int(v)
                except ValueError:
                    n = -1
                if n < 0 or n > max_body:
                    return await send_error(send, 413, error_body(
                        "RUN-E101", f"request body is {v.decode(errors='replace')} bytes; the limit is {max_body}", "body"))
        # Read the whole body first (at most max_body bytes, chunked or not), then replay it:
        # the app never sees a body over the limit.
        chunks, seen = [], 0
        while True:
            msg = await receive()
            if msg["type"] != "http.request":
                return  # the client went away
            chunks.append(msg.get("body", b""))
            seen += len(chunks[-1])
            if seen > max_body:
                return await send_error(send, 413, error_body(
                    "RUN-E101", f"request body over the limit of {max_body} bytes", "body"))
            if not msg.get("more_body", False):
                break
        body = b"".join(chunks)
        replayed = False

        async def replay_receive():
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        started = False

        async def tracking_send(msg):
            nonlocal started
            if msg["type"] == "http.response.start":
                started = True
            await send(msg)

        try:
            await asyncio.wait_for(app(scope, replay_receive, tracking_send), timeout)
        except asyncio.TimeoutError:
            if not started:
                await send_error(send, 504, error_body("RUN-E102", f"request took longer than {timeout:g} s", None))

    return guarded


def create_app(config: ServiceConfig | None = None) -> Any:
    """The ASGI application (FastAPI wrapped in the size/timeout guard)."""
    config = config or ServiceConfig()
    svc = _Service(config)
    api = FastAPI(title="laban gesture service", version=svc.version,
                  description="Sentences to hardware-independent Labanotation scores, and scores to robot trajectories.")
    api.state.service = svc

    @api.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> Response:
        errs = exc.errors()
        first = errs[0] if errs else {"loc": ("body",), "msg": "invalid request"}
        loc = [str(p) for p in first.get("loc", ()) if p != "body"] if first.get("type") != "json_invalid" else []
        field = ".".join(loc) or "body"
        msg = first.get("msg", "invalid request")
        if first.get("type") == "missing":
            msg = f"missing field {field!r}"
        elif first.get("type") == "extra_forbidden":
            msg = f"unknown field {field!r}"
        elif first.get("type") == "json_invalid":
            msg = f"request body is not valid JSON: {first.get('ctx', {}).get('error', msg)}"
        return _error_response(422, error_body("RUN-E100", f"{field}: {msg}" if field != "body" else msg, field))

    @api.exception_handler(_FieldError)
    async def _field(request: Request, exc: _FieldError) -> Response:
        if exc.err is not None:
            d = exc.err.diagnostics[0] if exc.err.diagnostics else None
            body = error_body(d.code if d else exc.code, d.message if d else str(exc.err), exc.field,
                              exc.err.diagnostics, d.hint if d else None)
        else:
            body = error_body(exc.code, exc.message, exc.field, None, exc.hint)
        return _error_response(exc.status, body)

    @api.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> Response:
        if exc.status_code == 400:  # a body FastAPI cannot decode (not UTF-8, not JSON): a bad field like any other
            return _error_response(422, error_body("RUN-E100", f"request body: {exc.detail}", "body"))
        return _error_response(exc.status_code, error_body(f"RUN-H{exc.status_code}", str(exc.detail), None))

    @api.exception_handler(Exception)
    async def _internal(request: Request, exc: Exception) -> Response:  # a bug in laban: say so, keep serving
        log.exception("internal error on %s", request.url.path)
        return _error_response(500, error_body("RUN-E500", f"internal error: {type(exc).__name__}", None))

    @api.post("/v1/gesture", response_model=GestureResponse, responses={**_ERRORS, 503: _NO_TTS},
              summary="choose the gesture for a sentence")
    async def gesture(req: GestureRequest) -> Response:
        body = svc.gesture_body(req.text, req.seed)
        if req.timings:
            body = await _with_timings(svc, req, body)
        return Response(body, media_type="application/json")

    @api.post("/v1/speech", response_model=SpeechResponse, summary="speak a sentence: WAV and word times",
              responses={**_ERRORS, 503: _NO_TTS, 200: {"content": {"application/json": {}, "audio/wav": {}},
                                                         "description": "the speech"}})
    async def speech(req: SpeechRequest) -> Response:
        from .speech_service import speech_body

        loop = asyncio.get_running_loop()
        body, media = await loop.run_in_executor(None, _speech_call, speech_body, "text",
                                                 req.text, req.voice, req.rate, req.pitch, req.format)
        return Response(body, media_type=media)

    @api.post("/v1/compile", response_model=TrajectoryResponse, summary="compile a score for a robot",
              responses={**_ERRORS, 200: {"content": {"application/json": {}, "text/csv": {"schema": {"type": "string"}}},
                                          "description": "the trajectory"}})
    async def compile_(req: CompileRequest) -> Response:
        if (req.score_lab is None) == (req.gesture is None):
            raise _FieldError("score_lab" if req.score_lab is None else "gesture", code="RUN-E103",
                              message="give exactly one of score_lab and gesture")
        if req.robot not in svc.robot_names:
            import difflib

            close = difflib.get_close_matches(req.robot, svc.robot_names, n=1)
            raise _FieldError("robot", code="ROB-E001", message=f"unknown robot {req.robot!r}; robots are "
                              + ", ".join(svc.robot_names), hint=f"did you mean {close[0]!r}?" if close else None)
        hit = svc.compiled.get(svc.compile_key(req))
        if hit is None:  # compile on the one compile thread; the loop keeps serving
            loop = asyncio.get_running_loop()
            hit = await loop.run_in_executor(svc.pool, svc.compile_body, req)
        return Response(hit[0], media_type=hit[1])

    @api.get("/v1/gestures", response_model=GesturesResponse, summary="the gesture library and its concepts")
    async def gestures() -> Response:
        return Response(svc.gestures_body, media_type="application/json")

    @api.get("/v1/robots", response_model=RobotsResponse, summary="the bundled robots")
    async def robots() -> Response:
        loop = asyncio.get_running_loop()
        return Response(await loop.run_in_executor(svc.pool, svc.robots_body), media_type="application/json")

    @api.get("/healthz", response_model=Health, summary="liveness")
    async def healthz() -> Response:
        return Response(json.dumps({"status": "ok", "version": svc.version, "gestures": len(svc.library.names()),
                                    "robots": len(svc.robot_names)}), media_type="application/json")

    from .authoring import Workspace, register_authoring_routes
    from .studio import mount_studio

    register_authoring_routes(api, svc, workspace=Workspace.open(config.workspace) if config.workspace else None,
                              errors=_ERRORS)
    mount_studio(api)
    svc.warm()
    import gc

    gc.freeze()  # start-up objects (engine, library, vectors' index) leave the GC's scans
    app = _guard(api, config.max_body, config.timeout)
    app.api = api  # type: ignore[attr-defined]  # tests reach the FastAPI object (OpenAPI)
    return app


def app_factory() -> Any:
    """For ``uvicorn --factory`` (``laban serve --workers N``): config from the environment."""
    import os

    return create_app(ServiceConfig(
        max_body=int(os.environ.get("LABAN_MAX_BODY", 64 * 1024)),
        timeout=float(os.environ.get("LABAN_TIMEOUT", 10.0)),
        engine=os.environ.get("LABAN_ENGINE", "default"),
    ))
