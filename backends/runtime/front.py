"""The start-up front of `laban serve`: answers from the first moment the server
listens, while the FastAPI app is still being imported and built.

Importing FastAPI and building the app's routes, models and OpenAPI pieces is most of a
restarted service's own start-up CPU (0.6-0.7 s of its 0.8-0.9 s to listening, on this
machine). The front is a pure ASGI application that imports neither FastAPI nor
pydantic. uvicorn listens with it at once; from the lifespan's start a thread loads the
gesture engine, then builds the full app (``runtime.server.build_app``) as soon as a
request needs it or the compile process is warm (so a restart's first fresh compile
does not share the CPU with FastAPI's import; at most :data:`APP_DEFERRAL` s); once the
app is built every request goes to it, the front only forwards.

Before that, the front answers three operations itself, on the same
:class:`~laban.backends.runtime.service.Service` object the app uses (one implementation
of the work, the app's routes call the same methods):

- ``GET /healthz``: ``Service.health_body``;
- ``POST /v1/compile`` when the front can tell the body valid without pydantic
  (:func:`compile_request`: a JSON object with the schema's fields, each of exactly its
  type and in its range, a library gesture and a bundled robot): ``Service.compile_body``,
  so a compile the compile store holds is answered at once and one it does not as soon
  as the compile process is warm (same caches, single-flight, queue bound (429) and
  compile-process restart (503));
- ``POST /v1/gesture`` with what an edge sends (:func:`gesture_request`: ``{"text",
  "seed"?}``): ``Service.gesture_answer`` (503 RUN-E113 until the engine is in, as the
  app answers).

Anything else (a body the front is not sure of, any other path or method) waits for the
app, which answers it with its own validation and errors.

All of it runs behind the SAME door as the app: ``runtime.guard.guard`` with the same
:func:`~laban.backends.runtime.service.guard_config` (token in constant time, size,
media type, slow clients, timeout, ``Server-Timing``), so a refusal is the same bytes
whichever path gives it. Answers are sent with the headers Starlette's ``Response``
would (:func:`respond`). ``tests/test_runtime_front.py`` checks that the front's answers
are the app's (status, body, headers) and that answering them imports no FastAPI.
"""

from __future__ import annotations

import asyncio
import json
import logging
import sys
import threading
import time
from concurrent.futures import Executor, Future
from types import SimpleNamespace
from typing import Any, Awaitable, Callable

from .guard import guard, replay, send_error
from .service import MAX_TEXT, ApiError, Service, ServiceConfig, api_error_body, guard_config
from .wire import error_body

__all__ = ["Front", "THIN_ROUTES", "compile_request", "gesture_request", "respond", "app_factory"]

log = logging.getLogger("laban.serve")

# what the front answers before the app is built: (METHOD, path) -> whether the route has a
# JSON body (the guard's media-type check; a test holds it equal to the app's routes)
THIN_ROUTES: dict[tuple[str, str], bool] = {("GET", "/healthz"): False, ("POST", "/v1/compile"): True,
                                             ("POST", "/v1/gesture"): True}

# /v1/compile's fields (runtime.server.CompileRequest), as the front checks them
_FORMATS = ("json", "csv", "naoqi")
# [s] the longest the app's build waits for the compile process's warm-up (and the compiles
# in flight) when no request needs it
APP_DEFERRAL = 10.0
# [s] the longest a held compile process (``compile_worker.CompileProcess(hold=True)``)
# waits for the gesture engine before its warm-up starts anyway (from the front's
# creation, ~0.3-0.5 s after the process's): on a quiet machine the engine is in by then;
# on a loaded one, longer would only delay compiles without bringing the gesture within 2 s
COMPILER_HOLD = 1.5
# [cores] idle CPU over the last ~0.2 s that releases a held compile process at once: its
# warm-up would then run on a core nobody uses, not take the engine's
IDLE_CORES = 0.75
_SEED_MAX = 2**31 - 1


async def respond(send: Callable[[dict], Awaitable[None]], status: int, body: bytes, media: str,
                  headers: dict[str, str] | None = None) -> None:
    """Send ``body`` with the headers Starlette's ``Response(body, status, headers,
    media)`` sends: the given ones (lower-cased), then ``content-length``, then
    ``content-type`` (``; charset=utf-8`` on a ``text/`` type without one)."""
    raw = [(k.lower().encode("latin-1"), v.encode("latin-1")) for k, v in (headers or {}).items()]
    raw.append((b"content-length", str(len(body)).encode("latin-1")))
    if media.startswith("text/") and "charset=" not in media.lower():
        media += "; charset=utf-8"
    raw.append((b"content-type", media.encode("latin-1")))
    await send({"type": "http.response.start", "status": status, "headers": raw})
    await send({"type": "http.response.body", "body": body})


def _text(v: Any) -> bool:
    if type(v) is not str:
        return False
    try:
        v.encode("utf-8")  # a lone surrogate: left to the app
    except UnicodeEncodeError:
        return False
    return True


def _is_json_media(headers: Any) -> bool:
    """Exactly one ``Content-Type``, ``application/json`` (parameters allowed): the app's
    FastAPI then parses the body with ``json.loads`` as :func:`compile_request` does."""
    media = [v for k, v in headers if k == b"content-type"]
    if len(media) != 1:
        return False
    return media[0].decode("latin-1").split(";", 1)[0].strip().lower() == "application/json"


def _json_object(body: bytes, headers: Any) -> dict | None:
    """``body`` as a JSON object when it is declared JSON and is one; None otherwise."""
    if not _is_json_media(headers):
        return None
    try:
        d = json.loads(body)
    except (ValueError, RecursionError):
        return None
    return d if type(d) is dict else None


def compile_request(body: bytes, headers: Any, svc: Service) -> SimpleNamespace | None:
    """The /v1/compile request ``body`` as the app's ``CompileRequest`` would hold it
    (every field, defaults filled), when it is certainly one the app accepts and answers
    with ``svc.compile_body``; None when it is not or the front cannot be sure (an integer
    where a float is asked, 3.0 for a seed, an unknown gesture...): the app decides those."""
    d = _json_object(body, headers)
    if d is None or not d.keys() <= {"score_lab", "gesture", "robot", "format", "seed", "rate", "duration"}:
        return None
    if ("score_lab" in d) == ("gesture" in d):  # exactly one of them (the schema's oneOf)
        return None
    score_lab, gesture = d.get("score_lab"), d.get("gesture")
    if "score_lab" in d and not _text(score_lab):
        return None
    if "gesture" in d and not (_text(gesture) and svc.library.find(gesture) is not None):
        return None
    robot, fmt = d.get("robot", "pepper"), d.get("format", "json")
    if not (_text(robot) and robot in svc.robot_names and robot not in svc.robot_paths):
        return None
    if not (_text(fmt) and fmt in _FORMATS):
        return None
    seed, rate = d.get("seed", 0), d.get("rate", 50.0)
    if not (type(seed) is int and 0 <= seed <= _SEED_MAX and type(rate) is float and 1.0 <= rate <= 1000.0):
        return None
    duration = d.get("duration")
    if "duration" in d and not (type(duration) is float and 0.0 < duration <= 120.0):
        return None
    return SimpleNamespace(score_lab=score_lab, gesture=gesture, robot=robot, format=fmt, seed=seed, rate=rate,
                           duration=duration)


def gesture_request(body: bytes, headers: Any) -> tuple[str, int | None] | None:
    """The (text, seed) of a /v1/gesture ``body`` an edge sends (``{"text", "seed"?}``,
    ``timings`` false at most) when it is certainly one the app accepts; None otherwise
    (voices, robots, timings and anything unsure: the app decides)."""
    d = _json_object(body, headers)
    if d is None or "text" not in d or not d.keys() <= {"text", "seed", "timings"}:
        return None
    text, seed = d["text"], d.get("seed")
    if not (_text(text) and len(text) <= MAX_TEXT) or d.get("timings", False) is not False:
        return None
    if seed is not None and not (type(seed) is int and 0 <= seed <= _SEED_MAX):
        return None
    return text, seed


class Front:
    """The ASGI application ``laban serve`` runs (see the module docstring). ``pool``:
    the compile executor; ``on_failure``: called (from the build's thread) when the app
    cannot be built, after which every request but the front's gets a 500 (``laban
    serve`` stops the server). ``build()`` builds the app on this thread (tests)."""

    def __init__(self, config: ServiceConfig, pool: Executor | None = None, *,
                 on_failure: Callable[[], None] | None = None) -> None:
        self.svc = Service(config, pool)
        self.app: Any = None  # the app (guard + FastAPI, runtime.server.build_app) once built
        self.api: Any = None  # its FastAPI object (behind the front's own door)
        self.failed = False
        self.on_failure = on_failure
        self._built: Future = Future()
        self._needed = threading.Event()  # a request waits for the app: build it now
        self._started = False
        self._lock = threading.Lock()
        self.thin = guard(self._thin, guard_config(config, frozenset(r for r, js in THIN_ROUTES.items() if js)))
        self._engine_done = threading.Event()  # the engine's load ended (in, or failed)
        if getattr(self.svc.pool, "held", False):
            threading.Thread(target=self._release_compiler, name="laban-compile-release", daemon=True).start()

    async def __call__(self, scope: dict, receive: Callable[[], Awaitable[dict]],
                       send: Callable[[dict], Awaitable[None]]) -> None:
        app = self.app
        if app is not None:
            return await app(scope, receive, send)
        if scope["type"] == "lifespan":
            return await self._lifespan(receive, send)
        if scope["type"] == "http" and (scope["method"], scope["path"]) in THIN_ROUTES:
            return await self.thin(scope, receive, send)
        if not await self._wait():
            return await self._unavailable(send)
        return await self.app(scope, receive, send)

    # -- the app, built on a thread --------------------------------------------------------

    def start(self) -> None:
        """On a thread (once): load the gesture engine, then build the app (``_build_then_load``)."""
        with self._lock:
            if self._started:
                return
            self._started = True
        threading.Thread(target=self._build_then_load, name="laban-app-build", daemon=True).start()

    def build(self) -> Any:
        """Build the app on this thread (once) and return it; raises what the build raised."""
        with self._lock:
            started, self._started = self._started, True
        if not started:
            self._build()
        return self._built.result()

    def _release_compiler(self) -> None:
        """Release the held compile process's warm-up once the gesture engine is in (or
        failed), at most :data:`COMPILER_HOLD` s after the start, and at once when the
        machine has an idle core (:func:`idle_cores`). On a machine with a core to spare
        the two load in parallel; on a busy one (a restart under its edges' load: every
        core taken) they would share one core's worth, and the first gesture, what every
        edge asks, would wait for the compiler's imports too."""
        deadline = time.monotonic() + COMPILER_HOLD
        last = _cpu_times()
        while not self._engine_done.wait(0.2) and time.monotonic() < deadline:
            now = _cpu_times()
            if idle_cores(last, now) >= IDLE_CORES:
                break
            last = now
        self.svc.pool.release()

    def _build_then_load(self) -> None:
        # the engine first: /v1/gesture (what an edge asks) is the front's once it is in;
        # then the app, for everything else, once the compile process is warm and no
        # compile is in flight (so a fresh compile does not share the CPU with it) or a
        # request needs it, whichever is first; then the studio's first lint (the app's
        # modules)
        try:
            self.svc.load_engine(lint=False)
        finally:
            self._engine_done.set()
        from .compile_worker import warming

        svc = self.svc
        deadline = time.monotonic() + APP_DEFERRAL
        while ((warming(svc.pool) or svc.waiting) and not self._needed.is_set()
               and time.monotonic() < deadline):
            self._needed.wait(0.05)
        if self._build():
            try:
                from .authoring import lint_text

                lint_text("score warm {\n  pose 500 { head: forward middle }\n}\n", "<warm>")
            except Exception:  # noqa: BLE001  # a first lint is a warm-up, not a service
                log.exception("the first lint failed")
            import gc

            gc.freeze()  # the app's objects leave the GC's scans

    def _build(self) -> bool:
        # the build holds the GIL for most of its imports: hand it to the event loop every
        # 0.5 ms instead of 5, so what the front answers meanwhile waits little
        switch = sys.getswitchinterval()
        sys.setswitchinterval(min(switch, 0.0005))
        try:
            from .server import build_app

            app = build_app(self.svc, engine="later")
        except BaseException as e:  # noqa: BLE001  # a bug in laban: said, and the server stops
            log.exception("the service's app could not be built")
            self.failed = True
            self._built.set_exception(e)
            if self.on_failure is not None:
                self.on_failure()
            return False
        finally:
            sys.setswitchinterval(switch)
        self.api, self.app = app.api, app
        self._built.set_result(app)
        return True

    async def _wait(self) -> bool:
        """Until the app is built (starting its build if nobody has); False if it failed."""
        self._needed.set()
        self.start()
        try:
            await asyncio.wrap_future(self._built)
        except Exception:  # noqa: BLE001  # logged by _build
            return False
        return True

    @staticmethod
    async def _unavailable(send: Callable[[dict], Awaitable[None]]) -> None:
        await send_error(send, 500, error_body("RUN-E500", "internal error: the service did not start", None))

    async def _lifespan(self, receive: Callable[[], Awaitable[dict]], send: Callable[[dict], Awaitable[None]]) -> None:
        while True:
            msg = await receive()
            if msg["type"] == "lifespan.startup":
                self.svc.serving.set()
                self.start()
                await send({"type": "lifespan.startup.complete"})
            elif msg["type"] == "lifespan.shutdown":
                await send({"type": "lifespan.shutdown.complete"})
                return

    # -- what the front answers itself (behind the guard: the body is read) ----------------

    async def _thin(self, scope: dict, receive: Callable[[], Awaitable[dict]],
                    send: Callable[[dict], Awaitable[None]]) -> None:
        msg = await receive()  # the guard's replay of the whole body
        body = msg.get("body", b"")
        svc = self.svc
        path, headers = scope["path"], scope.get("headers", ())
        if path == "/healthz":
            return await respond(send, 200, svc.health_body(), "application/json")
        req = compile_request(body, headers, svc) if path == "/v1/compile" else gesture_request(body, headers)
        if req is None:  # the app's validation decides (and words its error)
            if not await self._wait():
                return await self._unavailable(send)
            return await self.api(scope, replay(body, receive), send)
        try:
            if path == "/v1/gesture":
                data, media = svc.gesture_answer(*req), "application/json"
            else:
                data, media = await svc.compile_body(req)
        except ApiError as e:
            return await respond(send, e.status, json.dumps(api_error_body(e)).encode(), "application/json", e.headers)
        except Exception as e:  # noqa: BLE001  # a bug in laban: said as the app's handler says it
            log.exception("internal error on %s", scope["path"])
            body = error_body("RUN-E500", f"internal error: {type(e).__name__}", None)
            return await respond(send, 500, json.dumps(body).encode(), "application/json")
        return await respond(send, 200, data, media)


def _cpu_times() -> tuple[int, int] | None:
    """(idle, total) jiffies of all CPUs from /proc/stat (None where there is none)."""
    try:
        with open("/proc/stat", "rb") as f:
            fields = f.readline().split()
    except OSError:
        return None
    if not fields or fields[0] != b"cpu":
        return None
    ticks = [int(x) for x in fields[1:9]]  # user nice system idle iowait irq softirq steal
    return ticks[3] + ticks[4], sum(ticks)


def idle_cores(before: tuple[int, int] | None, after: tuple[int, int] | None) -> float:
    """Cores' worth of idle CPU between two :func:`_cpu_times` (0 when unknown: hold)."""
    if before is None or after is None or after[1] <= before[1]:
        return 0.0
    import os

    return (os.cpu_count() or 1) * (after[0] - before[0]) / (after[1] - before[1])


def app_factory() -> Front:
    """For ``uvicorn --factory`` (``laban serve --workers N``): config from the environment;
    each worker listens with the front at once and builds its app on a thread (it stops
    itself, SIGTERM, if the app cannot be built)."""
    import os
    import signal

    from .auth import load_token

    return Front(ServiceConfig(
        max_body=int(os.environ.get("LABAN_MAX_BODY", 64 * 1024)),
        timeout=float(os.environ.get("LABAN_TIMEOUT", 10.0)),
        body_timeout=float(os.environ.get("LABAN_BODY_TIMEOUT", 5.0)),
        engine=os.environ.get("LABAN_ENGINE", "default"),
        token=load_token(None),
        compile_cache=os.environ.get("LABAN_COMPILE_CACHE") or None,
    ), on_failure=lambda: os.kill(os.getpid(), signal.SIGTERM))
