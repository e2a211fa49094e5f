"""Bulk construction without the cyclic garbage collector's passes.

Parsing a file or building a score allocates thousands of objects that all stay alive
(tokens, nodes, spans, tuples of children) and makes no reference cycle. CPython starts a
young-generation collection every 700 net allocations and an older one every tenth of
those: during a build every such pass scans objects that are all still reachable, and
the older passes scan everything the process holds as well. :func:`gc_paused` runs a
function with collection off and turns it back on afterwards (``try``/``finally``, so an
exception restores it too); the objects made in between are then scanned once, by the
next collection, instead of once per pass.

Collection is process-wide state: it is turned off only when it was on, and turned
back on only by the call that turned it off, so nested and concurrent calls leave it as
they found it, and a caller that turned collection off itself keeps it off. Another
thread that allocates during the call gets no collection until the call ends (it is
short: milliseconds per file or score).
"""

from __future__ import annotations

import functools
import gc
from typing import Callable, TypeVar

__all__ = ["gc_paused"]

F = TypeVar("F", bound=Callable)

_isenabled, _disable, _enable = gc.isenabled, gc.disable, gc.enable


def gc_paused(fn: F) -> F:
    """``fn`` with the cyclic garbage collector off while it runs."""

    @functools.wraps(fn)
    def paused(*args, **kwargs):
        if not _isenabled():
            return fn(*args, **kwargs)
        _disable()
        try:
            return fn(*args, **kwargs)
        finally:
            _enable()

    return paused  # type: ignore[return-value]
