"""Source positions carried by every AST and IR node."""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["Span"]


class Span(NamedTuple):
    """A region of a source file; lines and columns are 1-based, end is inclusive of the
    last character's line and exclusive of its column (lark's convention).

    A named tuple, not a dataclass: the parser makes one per node (thousands per library
    pass), and a tuple is made in one step (``tuple.__new__(Span, fields)``) and freed
    without an instance dict, about three times cheaper than a frozen dataclass. It is
    immutable, hashable and compares by value like the frozen dataclass it replaces (its
    ``repr`` is the same); unlike it, it also equals the plain tuple of its fields."""

    file: str
    line: int
    col: int
    end_line: int
    end_col: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"
