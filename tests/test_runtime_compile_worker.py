"""The compile process of `laban serve` (runtime.compile_worker.CompileProcess): jobs
answered in order, errors carried back, a held warm-up sent only when released (and
dropped when a compile waits behind it: that compile is the warm-up), a dead child
breaks every pending and later job; and the front's release of a held compile process
(after the gesture engine, or at once with an idle core)."""

from __future__ import annotations

import os
import signal
import threading
import time
from concurrent.futures import BrokenExecutor, ThreadPoolExecutor

import pytest

from laban.backends.runtime import compile_worker as cw
from laban.backends.runtime import front as front_mod


def test_jobs_in_order_and_errors_carried_back(tmp_path):
    warmed = tmp_path / "warmed"
    p = cw.CompileProcess(warmup=warmed.touch)
    try:
        a = p.submit(cw.ping)
        b = p.submit(int, "not a number")
        c = p.submit(divmod, 7, 2)
        assert a.result(30) == p.pid != os.getpid()
        with pytest.raises(ValueError):
            b.result(30)
        assert c.result(30) == (3, 1)
        assert p.warmup.done() and warmed.exists() and not cw.warming(p)
        assert cw.is_process(p) and not cw.is_process(ThreadPoolExecutor(1))
    finally:
        p.shutdown()


def test_a_held_warm_up_waits_for_release(tmp_path):
    warmed = tmp_path / "warmed"
    p = cw.CompileProcess(hold=True, warmup=warmed.touch)
    try:
        time.sleep(0.5)
        assert p.held and cw.warming(p) and not warmed.exists()
        p.release()
        assert p.warmup.result(30) is None and warmed.exists() and not p.held
        assert p.submit(cw.ping).result(30) == p.pid  # later jobs go at once
    finally:
        p.shutdown()


def test_a_compile_waiting_behind_a_held_warm_up_is_the_warm_up(tmp_path):
    warmed = tmp_path / "warmed"
    p = cw.CompileProcess(hold=True, warmup=warmed.touch)
    try:
        job = p.submit(cw.ping)
        assert cw.warming(p)
        p.release()
        assert job.result(30) == p.pid
        p.warmup.result(5)
        assert not cw.warming(p) and not warmed.exists()  # its own job was never sent
    finally:
        p.shutdown()


def test_a_dead_compile_process_breaks_its_jobs():
    p = cw.CompileProcess(warmup=None)
    assert p.warmup is None and not cw.warming(p)
    assert p.submit(cw.ping).result(30) == p.pid
    slow = p.submit(time.sleep, 30)
    os.kill(p.pid, signal.SIGKILL)
    with pytest.raises(BrokenExecutor):
        slow.result(30)
    with pytest.raises(BrokenExecutor):
        p.submit(cw.ping)


def test_idle_cores_from_proc_stat_ticks():
    n = os.cpu_count() or 1
    assert front_mod.idle_cores((100, 1000), (150, 1100)) == pytest.approx(n * 0.5)
    assert front_mod.idle_cores(None, (1, 2)) == 0.0 and front_mod.idle_cores((5, 9), (5, 9)) == 0.0
    got = front_mod._cpu_times()
    if got is not None:  # Linux
        idle, total = got
        assert 0 <= idle <= total


class _Held(ThreadPoolExecutor):
    """A held compile executor that records whether the engine was in when released."""
    held = True

    def __init__(self) -> None:
        super().__init__(1)
        self.released = threading.Event()
        self.engine_in: list[bool] = []
        self.front = None

    def release(self) -> None:
        self.engine_in.append(self.front.svc.ready.is_set())
        self.released.set()


def _front(pool: _Held):
    from laban.backends.runtime.service import ServiceConfig

    f = front_mod.Front.__new__(front_mod.Front)
    pool.front = f  # before __init__ starts the release thread
    front_mod.Front.__init__(f, ServiceConfig(), pool=pool)
    return f


def test_the_front_releases_a_held_compiler_after_the_engine(monkeypatch):
    monkeypatch.setattr(front_mod, "idle_cores", lambda a, b: 0.0)  # a busy machine
    monkeypatch.setattr(front_mod, "COMPILER_HOLD", 60.0)
    pool = _Held()
    f = _front(pool)
    time.sleep(0.5)
    assert not pool.released.is_set()  # held while the engine is not loading
    f.start()
    assert pool.released.wait(120)
    assert pool.engine_in == [True]


def test_the_front_releases_a_held_compiler_at_once_on_an_idle_machine(monkeypatch):
    monkeypatch.setattr(front_mod, "idle_cores", lambda a, b: 1.0)
    pool = _Held()
    _front(pool)
    assert pool.released.wait(5)
    assert pool.engine_in == [False]  # before the engine (nobody started its load)


def test_the_compile_process_runs_one_blas_thread(monkeypatch):
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    p = cw.CompileProcess(warmup=None)
    try:
        assert p.submit(os.getenv, "OPENBLAS_NUM_THREADS").result(30) == "1"
        assert p.submit(os.getenv, "MUJOCO_GL").result(30) == "disable"
    finally:
        p.shutdown()
    env = {"OPENBLAS_NUM_THREADS": "4"}
    cw.single_threaded_blas(env)
    assert env == {"OPENBLAS_NUM_THREADS": "4"}  # the user's choice stands


def test_laban_serve_imports_no_numpy_before_it_sets_blas_threads():
    """`laban serve` sets OPENBLAS_NUM_THREADS before numpy's first import (the engine's),
    or the setting would do nothing: nothing up to the command's start imports numpy."""
    import subprocess
    import sys

    code = ("import sys\nfrom laban.cli import build_parser\nargs = build_parser(['serve']).parse_args(['serve'])\n"
            "from laban.backends.runtime import commands\nprint('numpy' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "False", out.stderr
