"""Source positions carried by every AST and IR node."""

from __future__ import annotations

from dataclasses import dataclass

from laban.lang.fastinit import fast_init

__all__ = ["Span"]


@fast_init
@dataclass(frozen=True)
class Span:
    """A region of a source file; lines and columns are 1-based, end is inclusive of the
    last character's line and exclusive of its column (lark's convention)."""

    file: str
    line: int
    col: int
    end_line: int
    end_col: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"
