"""Where `laban serve` compiles: one executor, one job at a time (the IK model is not
thread-safe), either a thread of the service's process or a process of its own.

``laban serve`` uses the process (:func:`start_process`, called first thing, before the
service imports uvicorn or the gesture engine): it imports the compiler and builds the
default robot's IK model *in parallel* with the server's own start-up, on the other
core, so a restarted service compiles within its first second or two instead of after
every import has run in one interpreter; and a compile's CPU never holds the event
loop's GIL. Tests that build the app in-process use the thread (:func:`thread`).

The process is a plain ``subprocess`` with a pipe each way (:class:`CompileProcess`), not
``multiprocessing``: a spawned pool also started multiprocessing's resource tracker (a
third interpreter, 0.05-0.1 s of CPU), imported ``multiprocessing`` in the service
(0.05-0.1 s) and re-imported ``laban.cli`` in the child as its ``__main__``, all on a
restart's path, for features a one-job-at-a-time pipe does not use.

The jobs are module functions of plain arguments (picklable), answering bytes: a
compile's body and media type, or :func:`not_built` JSON when the score does not build.
"""

from __future__ import annotations

import json
import os
import pickle
import struct
import subprocess
import sys
import threading
from collections import deque
from concurrent.futures import BrokenExecutor, Executor, Future, ThreadPoolExecutor
from typing import Any, BinaryIO, Callable

__all__ = ["start_process", "thread", "is_process", "compile_job", "robots_job", "warm", "warming", "CompileProcess",
           "ping", "single_threaded_blas"]

WARM = ("hello4", "pepper")  # the default robot's IK model and a first gesture, at start
_HEADER = struct.Struct("<Q")  # each message: its length, then a pickle


def warm(gesture: str = WARM[0], robot: str = WARM[1]) -> None:
    """Import the compiler and build ``robot``'s IK model: a first /v1/compile of
    ``gesture`` (every import and first call a request would make)."""
    compile_job(None, gesture, robot, "json", 0, 50.0, None)


def ping() -> int:
    """The process's id (a job that imports nothing: tests, and a liveness check)."""
    return os.getpid()


class CompileProcess(Executor):
    """A compile process of its own: ``python -c ...`` (this interpreter, laban's folder
    first on its path), jobs pickled down its stdin, answers (in order: one job at a
    time) pickled up its stdout, read by a thread here. Only this process talks to it,
    so the pickles are trusted.

    ``warmup``: the first job (:func:`warm`: the compiler's imports, the default robot's
    IK model, a first compile). ``hold``: it (and any job) is not sent until :meth:`release` (the child's
    interpreter starts now and waits): ``laban serve`` releases it once its gesture
    engine is in, or earlier when the machine has an idle core (``runtime.front``), so
    a restart's first gesture does not share the CPU with the compiler's imports.

    When the child dies, every job not answered, and every later ``submit``, raises
    :class:`concurrent.futures.BrokenExecutor` (the service starts a new process)."""

    def __init__(self, *, hold: bool = False, warmup: Callable[[], Any] | None = warm) -> None:
        env = dict(os.environ)
        # the same laban as this process: the folder holding the package first on the
        # child's path when the package is a folder named laban (this file is
        # <folder>/laban/backends/runtime/compile_worker.py; not resolved, it may be a
        # link); otherwise (an editable install's finder) the environment finds it as here
        pkg = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        if os.path.basename(pkg) == "laban":
            env["PYTHONPATH"] = os.pathsep.join([os.path.dirname(pkg), *filter(None, [env.get("PYTHONPATH")])])
        # no OpenGL: MuJoCo runs in the child only for the contact model's collision
        # queries, and with MUJOCO_GL unset or egl its import also loads PyOpenGL's EGL
        # bindings for a renderer it never makes (0.05-0.1 s of its start-up)
        env["MUJOCO_GL"] = "disable"
        single_threaded_blas(env)
        code = f"from laban.backends.runtime.compile_worker import _child_main; _child_main({os.getpid()})"
        self._proc = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                      env=env, close_fds=True)
        self._lock = threading.Lock()
        self._pending: deque[Future] = deque()  # sent, in order
        self._held: list[tuple[Future, bytes]] | None = [] if hold else None
        self._broken: str | None = None
        self._down = False
        threading.Thread(target=self._read, name="laban-compile-answers", daemon=True).start()
        # /healthz's "compiler": warming until done (``warmup``: the job, None for none)
        self.warmup: Future | None = self.submit(warmup) if warmup is not None else None

    @property
    def pid(self) -> int:
        return self._proc.pid

    @property
    def held(self) -> bool:
        return self._held is not None

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        msg = pickle.dumps((fn, args, kwargs), protocol=pickle.HIGHEST_PROTOCOL)
        fut: Future = Future()
        with self._lock:
            if self._broken is not None or self._down:
                raise BrokenExecutor(self._broken or "the compile process was shut down")
            if self._held is not None:
                self._held.append((fut, msg))
            else:
                self._send(fut, msg)
        return fut

    def release(self) -> None:
        """Send what :meth:`submit` held; later jobs go at once. When jobs wait behind the
        warm-up, the warm-up's own compile is not sent: the first of them makes every
        import and first call it would (it is the warm-up; ``warmup`` is done with it)."""
        with self._lock:
            held, self._held = self._held, None
            if held and len(held) > 1 and self.warmup is not None and held[0][0] is self.warmup:
                warmup, _ = held.pop(0)
                first = held[0][0]

                def done(f: Future, warmup: Future = warmup) -> None:
                    if warmup.set_running_or_notify_cancel():
                        warmup.set_result(None)

                first.add_done_callback(done)
            for fut, msg in held or ():
                if self._broken is None:
                    self._send(fut, msg)
                else:
                    fut.set_exception(BrokenExecutor(self._broken))

    def _send(self, fut: Future, msg: bytes) -> None:  # under the lock
        self._pending.append(fut)
        try:
            self._proc.stdin.write(_HEADER.pack(len(msg)) + msg)
            self._proc.stdin.flush()
        except (OSError, ValueError):  # the child is gone: its answers' reader says so
            pass

    def _read(self) -> None:
        out = self._proc.stdout
        while True:
            got = _read_message(out)
            if got is None:
                break
            with self._lock:
                fut = self._pending.popleft() if self._pending else None
            if fut is None:
                continue
            ok, value = got
            if fut.set_running_or_notify_cancel():
                (fut.set_result if ok else fut.set_exception)(value)
        self._proc.wait()
        with self._lock:
            self._broken = f"the compile process stopped (exit {self._proc.returncode})"
            pending, self._pending = list(self._pending), deque()
            pending += [f for f, _ in self._held or ()]
            self._held = [] if self._held is not None else None
        for fut in pending:
            if not fut.done():
                fut.set_exception(BrokenExecutor(self._broken))

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            self._down = True
            if cancel_futures and self._held:
                for fut, _ in self._held:
                    fut.cancel()
                self._held = []
        try:
            self._proc.stdin.close()  # the child ends after its job in hand
        except OSError:
            pass
        if cancel_futures:
            self._proc.kill()
        if wait:
            self._proc.wait()


def single_threaded_blas(env: dict[str, str] | None = None) -> None:
    """One OpenBLAS thread (numpy's BLAS) in ``env`` (default: this process's environment,
    which counts only before numpy is imported), unless the user chose a number. The
    service's matrices are small (a compile's joints, the engine's 300 x 5000 similarity
    at start), and OpenBLAS's extra threads spin-wait after each product: on a busy
    machine that is CPU taken from everything else. Measured: the engine to its first
    sentence 0.51-0.54 -> 0.36-0.44 s of CPU, the compile process's warm-up 1.23-1.24 ->
    1.05-1.22 s, a compile 0.09 -> 0.06 s, a /v1/gesture answer 0.27-0.29 -> 0.19-0.26 ms."""
    (os.environ if env is None else env).setdefault("OPENBLAS_NUM_THREADS", "1")


def _read_message(f: BinaryIO) -> Any | None:
    """One message of :class:`CompileProcess`'s pipes, None at their end."""
    head = f.read(_HEADER.size)
    if len(head) < _HEADER.size:
        return None
    (n,) = _HEADER.unpack(head)
    body = f.read(n)
    if len(body) < n:
        return None
    return pickle.loads(body)


def _watch_parent(parent: int) -> None:
    """Exit as soon as the service is gone (even SIGKILLed, in the middle of a job: its
    pipe's end is seen only between jobs). ``synth_worker.watch_parent``, without that
    module's imports (multiprocessing) on a restart's path."""
    import time

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(0)

    threading.Thread(target=watch, name="laban-watch-parent", daemon=True).start()


def _child_main(parent: int) -> None:
    """The compile process: no orphan when the service dies (even SIGKILLed), then each
    job read from stdin answered on stdout (``(True, result)`` or ``(False, error)``).
    The pipes are kept on file descriptors of their own: stdout and stdin become stderr
    and /dev/null, so a library's print (C or Python) never enters the answers."""
    _watch_parent(parent)
    jobs = os.fdopen(os.dup(0), "rb")
    answers = os.fdopen(os.dup(1), "wb")
    os.dup2(os.open(os.devnull, os.O_RDONLY), 0)
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    while True:
        job = _read_message(jobs)
        if job is None:
            return
        fn, args, kwargs = job
        try:
            msg = (True, fn(*args, **kwargs))
        except BaseException as e:  # noqa: BLE001  # the service's request gets it
            msg = (False, e)
        try:
            data = pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception as e:  # noqa: BLE001  # an error that does not pickle: said as one that does
            data = pickle.dumps((False, RuntimeError(f"{type(msg[1]).__name__}: {msg[1]} ({e})")))
        answers.write(_HEADER.pack(len(data)) + data)
        answers.flush()


def start_process(*, hold: bool = False) -> Executor:
    """The compile process (:class:`CompileProcess`), its warm-up already submitted (held
    until ``release()`` with ``hold``)."""
    return CompileProcess(hold=hold)


def warming(pool: Executor) -> bool:
    """Whether ``pool``'s warm-up (imports, the default robot's IK model, a first compile)
    is still to come or running: a compile sent now waits for it."""
    fut = getattr(pool, "warmup", None)
    return fut is not None and not fut.done()


def thread() -> Executor:
    return ThreadPoolExecutor(max_workers=1, thread_name_prefix="laban-compile")


def compile_job(score_lab: str | None, gesture: str | None, robot_ref: str, fmt: str, seed: int, rate: float,
                duration: float | None) -> tuple[bytes, str]:
    """One /v1/compile: (body, media type). A score that does not build (or is over the
    size limits) is the NotBuilt answer, not an exception."""
    from laban.backends.compile import compile_score
    from laban.backends.robots import get_robot
    from laban.compiler.passes.retime import retime
    from laban.compiler.pipeline import score_from_source
    from laban.lang.errors import LabanError
    from laban.stdlib_gestures import library

    from .limits import check_score, check_source
    from .wire import not_built

    field = "score_lab" if score_lab is not None else "gesture"
    try:
        if score_lab is not None:
            check_source(score_lab, "<score_lab>")
            score = score_from_source(score_lab, "<score_lab>", seed=seed)
        else:
            score = library().get(gesture, seed=seed)
        check_score(score, rate=rate, target_duration=duration)
        robot = get_robot(robot_ref)
        if duration is not None and score.duration:
            score = retime(score, duration)
        traj = compile_score(score, robot, rate=rate)
    except LabanError as e:
        return not_built(e, field), "application/json"
    if fmt == "csv":
        return traj.to_csv().encode(), "text/csv"
    if fmt == "naoqi":
        return json.dumps(traj.to_naoqi()).encode(), "application/json"
    return traj.to_json().encode(), "application/json"


def robots_job(robot_refs: list[str]) -> bytes:
    """``GET /v1/robots``: every served robot's summary."""
    from laban.backends.robots import get_robot

    return json.dumps({"robots": [get_robot(r).summary() for r in robot_refs]}).encode()


def is_process(pool: Any) -> bool:
    return isinstance(pool, CompileProcess)
