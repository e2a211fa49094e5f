"""Flatten the structural tree into per-column symbols with exact start times.

Runs after resolve/repeat/mirror/variation, so only poses, rests, staffs and sequences
remain. A pose lasts its duration for every listed column; unlisted columns hold. A
staff block lasts as long as its longest column; a column's entries follow one another
unless an ``@start`` (relative to the block) places them.
"""

from __future__ import annotations

from laban.compiler import ir
from laban.compiler import tree as t
from laban.compiler.passes.context import PassContext
from laban.lang.errors import Diagnostic, Severity
from laban.lang.fastinit import makers

__all__ = ["flatten"]

(_Symbol,) = makers(ir.Symbol)  # ir.Symbol(...) without the class call (the same symbol)


def flatten(tree: t.ScoreTree, ctx: PassContext) -> ir.Score:
    columns: dict[str, list[ir.Symbol]] = {}

    def add(col: str, sym: ir.Symbol) -> None:
        columns.setdefault(col, []).append(sym)

    def walk(n, now):
        if isinstance(n, t.Seq):
            for it in n.items:
                now = walk(it, now)
            return now
        if isinstance(n, t.PoseNode):
            for s in n.slots:
                if not isinstance(s.value, t.Hold):
                    add(s.column, _Symbol(now, n.duration, s.value, s.span or n.span))
            return now + n.duration
        if isinstance(n, t.RestNode):
            return now + n.duration
        if isinstance(n, t.StaffNode):
            end = now
            for col, entries in n.columns:
                c = now
                for e in entries:
                    start = now + e.at if e.at is not None else c
                    if start > c:
                        ctx.diagnostics.append(Diagnostic(
                            "LAB-W121", Severity.WARNING, f"gap in column '{col}' before this symbol: the segment holds",
                            e.span, "start it where the previous symbol ends, or write 'hold' for a deliberate pause"))
                    if not isinstance(e.value, t.Hold):
                        add(col, _Symbol(start, e.duration, e.value, e.span))
                    c = start + e.duration
                    end = max(end, c)
            return end
        raise TypeError(f"flatten: unexpected node {type(n).__name__} (run the structural passes first)")

    walk(tree.body, 0)
    cols = {c: tuple(syms if _in_order(syms) else sorted(syms, key=_order)) for c, syms in columns.items()}
    ordered = {c: cols[c] for c in sorted(cols, key=lambda c: (ir.COLUMNS.index(c) if c in ir.COLUMNS else 99, c))}
    return ir.Score(tree.name, tree.meta, tree.timing, dict(tree.initial), ordered, tree.span)


def _order(s: ir.Symbol) -> tuple:
    return (s.start, s.start + s.duration)  # (start, end)


def _in_order(syms: list[ir.Symbol]) -> bool:
    """Already sorted by (start, end), as poses and most staffs add them: sorted() would
    return the same order (it is stable)."""
    prev = None
    for s in syms:
        key = (s.start, s.start + s.duration)
        if prev is not None and key < prev:
            return False
        prev = key
    return True
