"""A stable, readable text dump of the flat IR (for `laban check --ir` and golden tests)."""

from __future__ import annotations

from laban.compiler import ir

__all__ = ["dump_score"]


def dump_score(score: ir.Score) -> str:
    tm = score.timing
    unit = "ms" if tm.unit == "ms" else f"beats @ {tm.tempo_bpm} bpm"
    lines = [f"score {score.name} ({unit}, duration {score.duration})"]
    m = score.meta
    for key in ("concept", "source", "license", "author", "description"):
        if getattr(m, key) is not None:
            lines.append(f"  {key}: {getattr(m, key)}")
    if m.words:
        lines.append(f"  words: {', '.join(m.words)}")
    for col, v in score.initial.items():
        lines.append(f"  start {col}: {v}")
    for col, syms in score.columns.items():
        for s in syms:
            loc = f"  @{s.span.line}:{s.span.col}" if s.span else ""
            lines.append(f"  {col:13s} {str(s.start):>7s} +{str(s.duration):<6s} {s.value}{loc}")
    return "\n".join(lines) + "\n"
