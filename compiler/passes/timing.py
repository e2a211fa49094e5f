"""The timing pass: the only place where exact score time becomes seconds."""

from __future__ import annotations

from laban.compiler import ir

__all__ = ["to_seconds"]


def to_seconds(score: ir.Score) -> ir.TimedScore:
    tm = score.timing
    cols = {
        c: tuple(ir.TimedSymbol(tm.to_seconds(s.start), tm.to_seconds(s.duration), s.value, s.span) for s in syms)
        for c, syms in score.columns.items()
    }
    return ir.TimedScore(score.name, score.meta, dict(score.initial), cols, score.span)
