"""The state of `laban serve` and what it does, without the web framework: the
configuration, the error a handler raises (:class:`ApiError`) and its body, and the
service (:class:`Service`: the engine, the library, the caches, the compile executor, the
compile store, /healthz's answer).

Importing this module imports neither FastAPI nor pydantic: the start-up front
(``runtime.front``) answers /healthz and compiles from it while the FastAPI app
(``runtime.server``) is still being imported and built, on the same :class:`Service`
object, so both paths run one implementation.
"""

from __future__ import annotations

import asyncio
import json
import logging
import threading
from concurrent.futures import BrokenExecutor, Executor
from dataclasses import dataclass
from typing import Any, Callable

from laban.lang.errors import LabanError

from .cache import LRUCache
from .guard import GuardConfig
from .wire import error_body, score_to_json

__all__ = ["ServiceConfig", "ApiError", "api_error_body", "Service", "PUBLIC_PATHS", "guard_config"]

log = logging.getLogger("laban.serve")

PUBLIC_PATHS = ("/healthz", "/studio", "/studio/")  # the studio's static pages: no data of the service
MAX_TEXT = 4000  # characters of one sentence (/v1/gesture's `text`)


@dataclass(frozen=True)
class ServiceConfig:
    """``max_body`` [bytes] of a request; ``timeout`` [s] to start answering a request;
    ``body_timeout`` [s] to receive its body; ``engine``: the gesture engine;
    ``cache_size``: entries of each response cache; ``max_queue``: compiles that may
    wait for the compile thread (429 beyond); ``token``: the bearer token (None: open;
    ``runtime.auth`` says where it comes from)."""

    max_body: int = 64 * 1024
    timeout: float = 10.0
    body_timeout: float = 5.0
    engine: str = "default"
    cache_size: int = 1024
    max_queue: int = 64
    token: str | None = None
    robots: tuple[str, ...] = ()  # robot.toml paths served beside the bundled robots (laban studio --robot)
    workspace: str | None = None  # a folder of .lab files the authoring endpoints may edit (laban studio DIR)
    compile_cache: str | None = None  # a folder of compiled answers kept across restarts (runtime.compile_store)

    def __repr__(self) -> str:  # the token never reaches a log line through a repr
        return (f"ServiceConfig(max_body={self.max_body}, timeout={self.timeout}, body_timeout={self.body_timeout}, "
                f"engine={self.engine!r}, cache_size={self.cache_size}, max_queue={self.max_queue}, "
                f"token={'set' if self.token else None}, robots={self.robots!r}, workspace={self.workspace!r}, "
                f"compile_cache={self.compile_cache!r})")


def guard_config(config: ServiceConfig, json_routes: frozenset[tuple[str, str]]) -> GuardConfig:
    """The door's settings for ``config`` (``runtime.guard``): the same for the FastAPI
    app and the start-up front. ``json_routes``: (METHOD, path) of the routes with a JSON
    body."""
    from .docs_ui import PUBLIC as DOCS_PUBLIC

    return GuardConfig(max_body=config.max_body, timeout=config.timeout, body_timeout=config.body_timeout,
                       token=config.token, public=frozenset(PUBLIC_PATHS + DOCS_PUBLIC), json_routes=json_routes)


class ApiError(Exception):
    """An error answer of a handler: ``ApiError(422, "RUN-E100", "...", field="robot")``."""

    def __init__(self, status: int, code: str = "RUN-E100", message: str = "", field: str | None = None,
                 err: LabanError | None = None, hint: str | None = None, headers: dict[str, str] | None = None):
        self.status, self.code, self.message, self.field = status, code, message, field
        self.err, self.hint, self.headers = err, hint, headers or {}


def api_error_body(exc: ApiError) -> dict:
    """The error model's body of ``exc`` (what every path answers for it)."""
    if exc.err is not None:
        d = exc.err.diagnostics[0] if exc.err.diagnostics else None
        return error_body(d.code if d else exc.code, d.message if d else str(exc.err), exc.field,
                          exc.err.diagnostics, d.hint if d else None)
    return error_body(exc.code, exc.message, exc.field, None, exc.hint)


class Service:
    """The app's state. ``pool``: the compile executor (``runtime.compile_worker``: a
    process under ``laban serve``, else a thread). The gesture engine (the word vectors)
    is loaded by :meth:`warm`, :meth:`load_engine` or :meth:`warm_in_background`; until
    it is in (``ready``), /v1/gesture answers 503 RUN-E113 (``Retry-After: 1``) and
    everything else is served."""

    def __init__(self, config: ServiceConfig, pool: Executor | None = None) -> None:
        from laban import __version__
        from laban.backends.robots import list_robots
        from laban.stdlib_gestures import library
        from laban.stdlib_gestures.engine import get_engine

        from . import compile_worker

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
        self.store = None  # compiled answers on disk, across restarts (runtime.compile_store)
        if config.compile_cache:
            from .compile_store import CompileStore

            self.store = CompileStore(config.compile_cache)
            self.store.prime()
        self.inflight: dict[tuple, asyncio.Future] = {}  # compiles running now, by compile_key
        self.pool = pool or compile_worker.thread()
        # what must run in this process (speech alignment builds an IK model here): a thread,
        # the compile thread itself when compiles run in this process
        self.local_pool = compile_worker.thread() if compile_worker.is_process(self.pool) else self.pool
        self.waiting = 0  # jobs submitted to the compile executor and not finished
        self.ready = threading.Event()  # the gesture engine is loaded
        self.serving = threading.Event()  # the ASGI server has started the app (lifespan startup)
        idx = self.engine.index
        self.gestures_body = json.dumps({
            "gestures": [{"name": n, "concepts": [c.name for c in idx if n in c.gestures]} for n in self.library.names()],
            "concepts": [{"name": c.name, "kind": c.kind, "gestures": list(c.gestures)} for c in idx],
        }).encode()
        self._robots_body: bytes | None = None
        self._voices: list[str] | None = None

    async def on_compile_thread(self, fn: Callable[..., Any], *args: Any, local: bool = False) -> Any:
        """Run ``fn`` on the compile executor (``local``: on this process's compile thread);
        the loop keeps serving meanwhile. At most ``max_queue`` jobs wait: beyond, a 429 (a
        timed-out job still runs to its end, so the bound is what keeps a flood of slow
        compiles from piling up). A compile process that died is started again (503)."""
        if self.waiting >= self.config.max_queue:
            raise ApiError(429, "RUN-E109", f"{self.waiting} compiles are waiting; try again shortly", None,
                           headers={"Retry-After": "1"})
        pool = self.local_pool if local else self.pool
        self.waiting += 1
        try:
            fut = asyncio.get_running_loop().run_in_executor(pool, fn, *args)
        except BrokenExecutor:
            self.waiting -= 1
            self._restart(pool)
            raise ApiError(503, "RUN-E114", "the compile process had stopped; it is starting again", None,
                           headers={"Retry-After": "2"})
        fut.add_done_callback(self._done)
        try:
            return await asyncio.shield(fut)
        except BrokenExecutor:
            self._restart(pool)
            raise ApiError(503, "RUN-E114", "the compile process stopped during this request; it is starting again",
                           None, headers={"Retry-After": "2"})

    def _restart(self, pool: Executor) -> None:
        from . import compile_worker

        if pool is self.pool and compile_worker.is_process(pool):
            self.pool = compile_worker.start_process()

    def _done(self, _fut: Any) -> None:
        self.waiting -= 1

    def voices(self) -> list[str]:
        """espeak-ng's voices here (names and identifiers), [] without the library."""
        if self._voices is None:
            from . import espeak

            vs = espeak.list_voices() if espeak.available() else []
            self._voices = sorted({v.name for v in vs} | {v.identifier.split("/")[-1] for v in vs})
        return self._voices

    def check_voice(self, voice: str) -> None:
        """422 RUN-E045 when ``voice`` is not one of espeak-ng's here (the document's enum;
        without espeak-ng every voice passes, and speech says why it cannot)."""
        voices = self.voices()
        if voices and voice not in voices:
            import difflib

            close = difflib.get_close_matches(voice, voices, n=3)
            raise ApiError(422, "RUN-E045", f"unknown espeak-ng voice {voice!r}", "voice",
                           hint=f"did you mean {', '.join(map(repr, close))}?" if close else "the document's enum lists them")

    def gesture_answer(self, text: str, seed: int | None, voice: str = "en", robot: str | None = None) -> bytes:
        """/v1/gesture's answer without timings: the robot and voice checked (422), 503
        RUN-E113 while the engine loads, then :meth:`gesture_body`."""
        if robot is not None and robot not in self.robot_names:  # the document's enum, timings or not
            raise ApiError(422, "ROB-E001", f"unknown robot {robot!r}; robots are " + ", ".join(self.robot_names),
                           "robot")
        self.check_voice(voice)
        if not self.ready.is_set():
            raise ApiError(503, "RUN-E113", "the gesture engine is still loading its word vectors (the service "
                                            "started moments ago); compiles are served", None,
                           headers={"Retry-After": "1"})
        return self.gesture_body(text, seed)

    def warm(self) -> None:
        """Load the gesture engine (gensim, the word vectors) and answer a first sentence;
        then /v1/gesture is open (``ready``)."""
        self.engine.warm()
        self.gesture_body("Hello, nice to meet you", None)
        self.ready.set()

    def load_engine(self, lint: bool = True) -> bool:
        """:meth:`warm` on this thread, yielding the GIL to the event loop often (the
        loader holds it for most of its imports: every 0.5 ms instead of 5, so requests
        meanwhile wait little); ``lint``: also a first lint (the studio's, which imports
        the FastAPI app's modules); then the start-up objects leave the GC's scans. False
        (and logged) when it fails: /v1/gesture keeps answering 503."""
        import gc
        import sys

        switch = sys.getswitchinterval()
        sys.setswitchinterval(min(switch, 0.0005))
        try:
            self.warm()
            if lint:
                from .authoring import lint_text

                lint_text("score warm {\n  pose 500 { head: forward middle }\n}\n", "<warm>")
        except Exception:  # noqa: BLE001  # a bug in laban: logged; /v1/gesture keeps saying 503
            log.exception("the gesture engine did not load")
            return False
        finally:
            sys.setswitchinterval(switch)
        gc.freeze()  # the engine's objects (vectors' index, matrices) leave the GC's scans
        log.info("gesture engine ready")
        return True

    def warm_in_background(self) -> threading.Thread:
        """:meth:`load_engine` on a thread, once the server has started (``serving``)."""

        def run() -> None:
            self.serving.wait(10)  # first the server's own start-up (imports, the socket), uncontended
            self.load_engine()

        th = threading.Thread(target=run, name="laban-engine-load", daemon=True)
        th.start()
        return th

    def health_body(self) -> bytes:
        """/healthz's answer: liveness, and what is still coming (the engine, the compile
        process's warm-up)."""
        from . import compile_worker

        return json.dumps({"status": "ok", "version": self.version, "gestures": len(self.library.names()),
                           "robots": len(self.robot_names), "engine": "ready" if self.ready.is_set() else "loading",
                           "compiler": "warming" if compile_worker.warming(self.pool) else "ready"}).encode()

    def score_of(self, text: str | None, gesture: str | None, seed: int, filename: str) -> Any:
        """A request's score: ``text`` (refused past the size limits before it is built) or
        the library's ``gesture``. Raises LabanError."""
        from laban.compiler.pipeline import score_from_source

        from .limits import check_source

        if text is not None:
            check_source(text, filename)
            return score_from_source(text, filename, seed=seed)
        return self.library.get(gesture, seed=seed)

    def robot_ref(self, name: str) -> str:
        """What get_robot takes for a served robot name: a bundled name or a robot.toml path."""
        return self.robot_paths.get(name, name)

    async def robots_body(self) -> bytes:
        if self._robots_body is None:
            from .compile_worker import robots_job

            self._robots_body = await self.on_compile_thread(robots_job, [self.robot_ref(n) for n in self.robot_names])
        return self._robots_body

    # /v1/gesture: the engine, then the score's two spellings from a cache (and from the
    # compile store across restarts: building them imports the language's parser and the
    # compiler's front end, 0.1-0.2 s of CPU on a restart's first gesture otherwise)
    SCORE_MEDIA = "application/x-laban-score-fragments"

    def score_fragments(self, gesture: str, seed: int) -> tuple[str, str]:
        def make() -> tuple[str, str]:
            key = ("\0score", gesture, seed)  # never a compile's key (those have 6 fields)
            if self.store is not None:
                hit = self.store.get(key)
                if hit is not None and hit[1] == self.SCORE_MEDIA:
                    lab, sep, sj = hit[0].decode().partition("\n")  # the .lab text is a JSON string: no raw newline
                    if sep:
                        return lab, sj
            from laban.compiler.emit import score_to_lab

            score = self.library.get(gesture, seed=seed)
            lab, sj = json.dumps(score_to_lab(score)), json.dumps(score_to_json(score), separators=(",", ":"))
            if self.store is not None:
                self.store.put(key, (f"{lab}\n{sj}".encode(), self.SCORE_MEDIA))
            return lab, sj

        return self.scores.get_or_make((gesture, seed), make)[0]

    def gesture_body(self, text: str, seed: int | None) -> bytes:
        from laban.stdlib_gestures.engine import Gesturer

        sel = Gesturer(self.engine, seed=seed).say(text)  # a fresh history: stateless
        lab, sj = self.score_fragments(sel.gesture, 0 if seed is None else seed)
        return ('{"text":%s,"concept":%s,"gesture":%s,"trigger_word":%s,"score_lab":%s,"score_json":%s}' % (
            json.dumps(text), json.dumps(sel.concept), json.dumps(sel.gesture), json.dumps(sel.trigger_word), lab, sj)).encode()

    # /v1/compile: on the compile thread
    @staticmethod
    def compile_key(req: Any) -> tuple:
        return (req.score_lab if req.score_lab is not None else "\0" + str(req.gesture), req.robot, req.format, req.seed,
                req.rate, req.duration)

    async def compile_body(self, req: Any) -> tuple[bytes, str]:
        """The answer of /v1/compile (cached): the trajectory, or NotBuilt when the score
        does not build (``compile_worker.compile_job``)."""
        key = self.compile_key(req)
        hit = self.compiled.get(key)
        if hit is not None:
            return hit
        if req.gesture is not None and self.library.find(req.gesture) is None:  # not in the document's enum
            try:
                self.library.get(req.gesture)
            except LabanError as e:
                raise ApiError(422, field="gesture", err=e)
        # a user's robot.toml is outside the store's fingerprint: never stored
        store = self.store if self.store is not None and req.robot not in self.robot_paths else None
        if store is not None:
            hit = store.get(key)  # a small file, in the page cache after the first read: not worth a thread hop
            if hit is not None:
                self.compiled.put(key, hit)
                return hit
        job = self.inflight.get(key)
        if job is None:  # one compile per key at a time: identical requests meanwhile share its answer
            from .compile_worker import compile_job

            job = asyncio.ensure_future(self.on_compile_thread(
                compile_job, req.score_lab, req.gesture, self.robot_ref(req.robot), req.format, req.seed, req.rate,
                req.duration))
            self.inflight[key] = job

            def settle(done: asyncio.Future, key: tuple = key) -> None:
                self.inflight.pop(key, None)
                if not done.cancelled() and done.exception() is None:
                    self.compiled.put(key, done.result())
                    if store is not None:
                        done.get_loop().run_in_executor(None, store.put, key, done.result())

            job.add_done_callback(settle)
        return await asyncio.shield(job)  # a request that times out leaves the compile to the others
