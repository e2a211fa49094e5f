"""The service on this machine, for tests and benchmarks: in a thread of this process
(:func:`serve_in_thread`: an ASGI app under uvicorn) or as a ``laban serve`` child process
(:func:`serve_process`). Each waits until the service answers, and stops it on exit.

    with serve_in_thread(create_app(ServiceConfig(workspace="ws"))) as url:
        ...  # url = "http://127.0.0.1:PORT"
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Iterator, Mapping, Sequence

__all__ = ["serve_in_thread", "serve_process", "ServeProcess", "free_port"]


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port nothing listens on now (another process may take it before you do)."""
    with socket.socket() as s:
        s.bind((host, 0))
        return s.getsockname()[1]


@contextmanager
def serve_in_thread(app: Any, *, host: str = "127.0.0.1", log_level: str = "warning",
                    timeout: float = 60.0) -> Iterator[str]:
    """Serve ``app`` with uvicorn on a daemon thread, on a port of its own (the socket is
    bound here and handed to uvicorn: no race for the port); yields the base URL once the
    server has started (RuntimeError after ``timeout`` [s] or if it stops first)."""
    import uvicorn

    sock = socket.socket()
    sock.bind((host, 0))
    port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(app, host=host, port=port, log_level=log_level))
    th = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True, name="laban-uvicorn")
    th.start()
    try:
        deadline = time.monotonic() + timeout
        while not server.started:
            if not th.is_alive() or time.monotonic() > deadline:
                raise RuntimeError(f"uvicorn did not start on {host}:{port} within {timeout:g} s")
            time.sleep(0.05)
        yield f"http://{host}:{port}"
    finally:
        server.should_exit = True
        th.join(10)
        sock.close()


@dataclass
class ServeProcess:
    """A running ``laban serve``: its base ``url``, the process, and (after the ``with``
    block) everything it wrote to stderr in ``log``."""

    url: str
    proc: subprocess.Popen
    log: str = ""


@contextmanager
def serve_process(args: Sequence[str] = (), *, host: str = "127.0.0.1", env: Mapping[str, str] | None = None,
                  timeout: float = 90.0) -> Iterator[ServeProcess]:
    """``laban serve --host HOST --port PORT ARGS...`` in a child process; yields once
    ``/healthz`` answers with the gesture engine loaded (``"engine": "ready"``; the
    service answers compiles before that), RuntimeError with its stderr if it exits or
    ``timeout`` [s] passes first; terminated (killed after 10 s) on exit."""
    port = free_port(host)
    # stderr to a file, not a pipe: nobody reads a pipe while the server runs, and a full
    # one (64 KiB of log lines) would block the server mid-request
    with tempfile.TemporaryFile() as err:
        proc = subprocess.Popen([sys.executable, "-m", "laban.cli", "serve", "--host", host, "--port", str(port),
                                 *args], env=dict(env) if env is not None else None,
                                stdout=subprocess.DEVNULL, stderr=err)
        sp = ServeProcess(f"http://{host}:{port}", proc)

        def stderr_text() -> str:
            err.seek(0)
            return err.read().decode(errors="replace")

        try:
            deadline = time.monotonic() + timeout
            while True:
                try:
                    if json.loads(urllib.request.urlopen(sp.url + "/healthz", timeout=1).read())["engine"] == "ready":
                        break
                    time.sleep(0.1)
                except OSError:
                    if proc.poll() is not None or time.monotonic() > deadline:
                        proc.kill()
                        proc.wait()
                        raise RuntimeError("laban serve did not start:\n" + stderr_text())
                    time.sleep(0.2)
            yield sp
        finally:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            sp.log = stderr_text()
