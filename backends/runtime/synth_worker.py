"""espeak-ng for the service, in a child process.

espeak-ng's C library has known buffer overflows on crafted text (found here by
schemathesis: a Hindi voice and a few emoji abort the process with "buffer overflow
detected"), and a crash in a ctypes call takes the whole process with it. The service
therefore synthesizes in one persistent child process (spawned, importing only the
binding): a crash there costs that one request (a 422 RUN-E043 naming the text), and the
next request gets a fresh child. The edge, which speaks its own sentences, calls the
library directly.
"""

from __future__ import annotations

import threading
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from laban.lang.errors import Diagnostic, LabanError, Severity

__all__ = ["synthesize", "watch_parent"]

_LOCK = threading.Lock()
_POOL: ProcessPoolExecutor | None = None
TIMEOUT = 60.0  # [s] a sentence of at most 5000 characters takes a few


def watch_parent(parent: int) -> None:
    """In the child: exit as soon as the service is gone (even SIGKILLed), so no orphan
    keeps its pipes (and a test's stderr) open."""
    import os
    import threading
    import time

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(0)

    threading.Thread(target=watch, daemon=True).start()


def _child(text: str, voice: str, rate: int, pitch: int, stress: bool = True) -> tuple[str, Any]:
    from laban.backends.runtime import espeak

    try:
        return "ok", espeak.synthesize(text, voice=voice, rate=rate, pitch=pitch, stress=stress)
    except LabanError as e:  # its diagnostics, not the exception: it does not pickle as itself
        d = e.diagnostics[0] if e.diagnostics else None
        return "error", (d.code if d else "RUN-E043", d.message if d else str(e), d.hint if d else None)


def _pool() -> ProcessPoolExecutor:
    global _POOL
    if _POOL is None:
        import multiprocessing

        import os

        _POOL = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                                    initializer=watch_parent, initargs=(os.getpid(),))
    return _POOL


def synthesize(text: str, voice: str = "en", rate: int = 175, pitch: int = 50, stress: bool = True) -> Any:
    """``espeak.synthesize`` in the child process (same result, same LabanErrors); a crash
    of the child is LabanError RUN-E043."""
    global _POOL
    with _LOCK:  # one synthesis at a time (the library is one per process anyway)
        try:
            kind, value = _pool().submit(_child, text, voice, rate, pitch, stress).result(timeout=TIMEOUT)
        except BrokenProcessPool:
            _POOL = None
            raise LabanError(Diagnostic("RUN-E043", Severity.ERROR,
                                        "espeak-ng crashed on this text (the service went on with a new synthesizer)",
                                        None, "report the text; try another voice")) from None
    if kind == "error":
        code, message, hint = value
        raise LabanError(Diagnostic(code, Severity.ERROR, message, None, hint))
    return value
