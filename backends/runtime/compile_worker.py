"""Where `laban serve` compiles: one executor, one job at a time (the IK model is not
thread-safe), either a thread of the service's process or a process of its own.

``laban serve`` uses the process (:func:`start_process`, called first thing, before the
service imports FastAPI or the gesture engine): it imports the compiler and builds the
default robot's IK model *in parallel* with the server's own start-up, on the other
core, so a restarted service compiles within its first second or two instead of after
every import has run in one interpreter; and a compile's CPU never holds the event
loop's GIL. Tests that build the app in-process use the thread (:func:`thread`).

The jobs are module functions of plain arguments (picklable), answering bytes: a
compile's body and media type, or :func:`not_built` JSON when the score does not build.
"""

from __future__ import annotations

import json
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor
from typing import Any

__all__ = ["start_process", "thread", "is_process", "compile_job", "robots_job", "warm", "warming"]

WARM = ("hello4", "pepper")  # the default robot's IK model and a first gesture, at start


def warm(gesture: str = WARM[0], robot: str = WARM[1]) -> None:
    """Import the compiler and build ``robot``'s IK model: a first /v1/compile of
    ``gesture`` (every import and first call a request would make)."""
    compile_job(None, gesture, robot, "json", 0, 50.0, None)


def start_process() -> Executor:
    """A one-process executor (spawned: a fresh interpreter, safe whatever threads this
    process runs), its warm-up already submitted, so the child starts now."""
    import multiprocessing
    import os

    pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_child_start, initargs=(os.getpid(),))
    pool.warmup = pool.submit(warm)  # type: ignore[attr-defined]  # /healthz's "compiler": warming until done
    return pool


def warming(pool: Executor) -> bool:
    """Whether ``pool``'s warm-up (imports, the default robot's IK model, a first compile)
    is still running: a compile sent now waits for it."""
    fut = getattr(pool, "warmup", None)
    return fut is not None and not fut.done()


def _child_start(parent: int) -> None:
    """In the compile process, before any import: no orphan when the service dies, and no
    OpenGL (MuJoCo runs here only for the contact model's collision queries; with
    ``MUJOCO_GL`` unset or ``egl`` its import also loads PyOpenGL's EGL bindings for a
    renderer this process never makes, 0.05-0.1 s of its start-up). Same CPU priority as
    the service: a lower one (tried: nice +5) starved a restart's fresh compiles on a
    loaded machine (30 s at load average 12, past the request timeout) for no measurable
    gain in its stored ones."""
    import os

    from .synth_worker import watch_parent

    os.environ["MUJOCO_GL"] = "disable"
    watch_parent(parent)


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
    return isinstance(pool, ProcessPoolExecutor)
