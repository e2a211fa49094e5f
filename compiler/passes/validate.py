"""Validation of the flat IR: findings that need exact time (overlaps) or the whole
score (emptiness). Returns diagnostics; never raises."""

from __future__ import annotations

from laban.compiler import ir
from laban.lang.errors import Diagnostic, Severity

__all__ = ["validate"]


def validate(score: ir.Score) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    for col, syms in score.columns.items():
        for a, b in zip(syms, syms[1:]):
            if b.start < a.end:
                out.append(Diagnostic(
                    "LAB-E120", Severity.ERROR,
                    f"symbols overlap in column '{col}': this one starts before the previous one ends",
                    b.span, "a column performs one movement at a time; shift this symbol with '@' or shorten the previous one"))
        for s in syms:
            if s.duration <= 0:
                out.append(Diagnostic("LAB-E104", Severity.ERROR, "a duration must be positive", s.span))
    if not any(score.columns.values()):
        out.append(Diagnostic("LAB-W122", Severity.WARNING, f"score '{score.name}' has no movement", score.span,
                              "add a pose, e.g. 'pose 500 { right_arm: forward middle }'"))
    return out
