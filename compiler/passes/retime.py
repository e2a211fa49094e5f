"""Retime: scale a score to a target duration (to fit an utterance).

Beat scores change tempo (exact); millisecond scores scale every symbol boundary and
round to whole milliseconds, so symbols that touched still touch. Retiming here never
looks at a robot: velocity limits are the trajectory stage's job, which slows down
rather than exceeding them.
"""

from __future__ import annotations

from dataclasses import replace
from fractions import Fraction

from laban.compiler import ir

__all__ = ["retime"]


def retime(score: ir.Score, target_seconds: float) -> ir.Score:
    """Return ``score`` stretched or compressed to last ``target_seconds``."""
    if target_seconds <= 0:
        raise ValueError("target duration must be positive")
    current = score.timing.to_seconds(score.duration)
    if current == 0:
        return score
    if score.timing.unit == "beats":
        tempo = Fraction(score.timing.tempo_bpm) * Fraction(current).limit_denominator(10**6) / Fraction(target_seconds).limit_denominator(10**6)
        return replace(score, timing=ir.Timing("beats", tempo))
    f = Fraction(target_seconds).limit_denominator(10**6) / Fraction(current).limit_denominator(10**6)
    cols = {}
    for c, syms in score.columns.items():
        out = []
        for s in syms:
            a, b = round(s.start * f), round(s.end * f)
            out.append(ir.Symbol(a, max(1, b - a), s.value, s.span))
        cols[c] = tuple(out)
    return replace(score, columns=cols)
