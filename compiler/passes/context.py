"""What the structural passes share: the seed, a way to find other scores, findings."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from laban.compiler.tree import ScoreTree
from laban.lang.errors import Diagnostic

__all__ = ["PassContext"]


@dataclass
class PassContext:
    """``lookup(name)`` returns another score's lowered tree (same file first, then the
    library) or None. ``seed`` None disables variation (the score as written)."""

    seed: int | None = 0
    lookup: Callable[[str], ScoreTree | None] = lambda name: None
    known_names: Callable[[], list[str]] = lambda: []
    diagnostics: list[Diagnostic] = field(default_factory=list)
