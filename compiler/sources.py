"""Where ``use NAME`` and a bare gesture name find scores outside the current file.

The compiler knows the *protocol* of a score source, not the gesture library: the library
sits above the compiler (it is built with it), so the package root (``laban/__init__.py``)
registers it here, lazily, as the default. Any other source (a test's, a user's folder)
can be passed to the pipeline's functions as ``library=``.
"""

from __future__ import annotations

from typing import Callable, Protocol

__all__ = ["ScoreSource", "register_default_library", "default_library"]


class ScoreSource(Protocol):
    """A named collection of scores."""

    def find(self, name: str) -> tuple[str, str] | None: ...  # (text, filename)

    def names(self) -> list[str]: ...


_FACTORY: list[Callable[[], "ScoreSource | None"]] = []


def register_default_library(factory: Callable[[], "ScoreSource | None"]) -> None:
    """Make ``factory()`` the default score source (called on first use, every time:
    the factory caches if it wants to)."""
    _FACTORY[:] = [factory]


def default_library() -> ScoreSource | None:
    """The registered default source, or None when there is none."""
    return _FACTORY[0]() if _FACTORY else None
