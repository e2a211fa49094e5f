"""Bounded memos of the compiler's exact, deterministic sub-results, kept across compiles.

A library compiles many gestures that share key poses and moves (the rest pose, `forward
middle` arms, the same start pose): what one gesture computed about a configuration, a
move or a key pose is the same for the next one, because each memo is keyed on the
*complete* inputs of a deterministic function (configuration bytes, targets, seeds,
robot). A hit therefore returns what the computation would return: the output does not
depend on what was compiled before (``benchmarks/snapshot_library.py --compare``).

:class:`Memo` is a small LRU (``maxsize`` entries); :func:`clear_all` empties every memo
created through :func:`memo` (benchmarks measuring a cold compile, tests of a memo).
"""

from __future__ import annotations

import threading
import weakref
from collections import OrderedDict
from typing import Any, Hashable

__all__ = ["Memo", "MemoPerOwner", "clear_all", "stats"]

_ALL: "weakref.WeakSet[Memo]" = weakref.WeakSet()
_LOCK = threading.Lock()


class Memo:
    """An LRU map ``key -> value`` of at most ``maxsize`` entries, counting hits and misses."""

    __slots__ = ("name", "maxsize", "_d", "hits", "misses", "__weakref__")

    def __init__(self, name: str, maxsize: int):
        self.name, self.maxsize = name, maxsize
        self._d: OrderedDict[Hashable, Any] = OrderedDict()
        self.hits = self.misses = 0
        with _LOCK:
            _ALL.add(self)

    def get(self, key: Hashable) -> Any:
        """The value remembered for ``key``, else None (values are never None)."""
        v = self._d.get(key)
        if v is None:
            self.misses += 1
            return None
        self.hits += 1
        self._d.move_to_end(key)
        return v

    def put(self, key: Hashable, value: Any) -> None:
        self._d[key] = value
        if len(self._d) > self.maxsize:
            self._d.popitem(last=False)

    def clear(self) -> None:
        self._d.clear()

    def __len__(self) -> int:
        return len(self._d)


class MemoPerOwner:
    """One :class:`Memo` per owner object (a kinematic model: what it remembers is only
    true of that model), found by identity; a new object at a recycled ``id`` gets a new
    memo."""

    def __init__(self, name: str, maxsize: int):
        self.name, self.maxsize = name, maxsize
        self._by_id: dict[int, tuple[Any, Memo]] = {}

    def __call__(self, owner: Any) -> Memo:
        hit = self._by_id.get(id(owner))
        if hit is None or hit[0] is not owner:
            hit = (owner, Memo(self.name, self.maxsize))
            self._by_id[id(owner)] = hit
        return hit[1]


def clear_all() -> None:
    """Empty every memo (the next compile computes everything again)."""
    with _LOCK:
        memos = list(_ALL)
    for m in memos:
        m.clear()


def stats() -> dict[str, tuple[int, int]]:
    """{memo name: (hits, misses)} summed over the memos of that name."""
    out: dict[str, tuple[int, int]] = {}
    with _LOCK:
        memos = list(_ALL)
    for m in memos:
        h, mi = out.get(m.name, (0, 0))
        out[m.name] = (h + m.hits, mi + m.misses)
    return out
