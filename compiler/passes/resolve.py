"""Resolve references: ``play PHRASE`` inlines a phrase of the same score, ``use SCORE``
inlines another score's body (converted to this score's timing unit). Unknown names and
cycles are errors that point at the reference."""

from __future__ import annotations

import difflib
from fractions import Fraction

from laban.compiler import tree as t
from laban.compiler.ir import Timing
from laban.compiler.passes.context import PassContext
from laban.lang.errors import Diagnostic, Severity

__all__ = ["resolve", "convert_units"]


def resolve(tree: t.ScoreTree, ctx: PassContext) -> t.ScoreTree:
    if not t.kinds(tree.body) & _REFERENCES:
        return tree
    return t.with_body(tree, _resolve_seq(tree.body, tree, ctx, (("score", tree.name),)))


_REFERENCES = frozenset({t.PlayNode, t.UseNode})


def _resolve_seq(seq: t.Seq, owner: t.ScoreTree, ctx: PassContext, stack: tuple) -> t.Seq:
    return t.Seq(tuple(_resolve(n, owner, ctx, stack) for n in seq.items), seq.span)


def _resolve(n: t.Node, owner: t.ScoreTree, ctx: PassContext, stack: tuple) -> t.Node:
    if isinstance(n, t.PlayNode):
        key = ("phrase", owner.name, n.name)
        if n.name not in owner.phrases:
            close = difflib.get_close_matches(n.name, list(owner.phrases), n=1)
            hint = f"did you mean '{close[0]}'?" if close else (
                "phrases here: " + ", ".join(owner.phrases) if owner.phrases else "define it with 'phrase NAME { ... }'")
            if not owner.phrases and ctx.lookup(n.name) is not None:
                hint = f"'{n.name}' is a score: write 'use {n.name}'"
            ctx.diagnostics.append(Diagnostic("LAB-E110", Severity.ERROR, f"unknown phrase '{n.name}'", n.span, hint))
            return t.Seq((), n.span)
        if key in stack:
            ctx.diagnostics.append(Diagnostic("LAB-E111", Severity.ERROR, f"phrase '{n.name}' plays itself ({_cycle(stack, key)})", n.span))
            return t.Seq((), n.span)
        return _resolve_seq(owner.phrases[n.name], owner, ctx, stack + (key,))
    if isinstance(n, t.UseNode):
        key = ("score", n.name)
        if key in stack:
            ctx.diagnostics.append(Diagnostic("LAB-E111", Severity.ERROR, f"score '{n.name}' uses itself ({_cycle(stack, key)})", n.span))
            return t.Seq((), n.span)
        other = ctx.lookup(n.name)
        if other is None:
            close = difflib.get_close_matches(n.name, ctx.known_names(), n=3)
            hint = "did you mean " + " or ".join(f"'{c}'" for c in close) + "?" if close else "a score of this file or of the gesture library"
            ctx.diagnostics.append(Diagnostic("LAB-E110", Severity.ERROR, f"unknown score '{n.name}'", n.span, hint))
            return t.Seq((), n.span)
        body = _resolve_seq(other.body, other, ctx, stack + (key,))
        try:
            return convert_units(body, other.timing, owner.timing)
        except ValueError as e:
            ctx.diagnostics.append(Diagnostic("LAB-E113", Severity.ERROR, f"cannot use '{n.name}': {e}", n.span))
            return t.Seq((), n.span)
    return t.map_bodies(n, lambda s: _resolve_seq(s, owner, ctx, stack))


def _cycle(stack: tuple, key: tuple) -> str:
    names = [k[-1] for k in stack[stack.index(key):]] + [key[-1]]
    return " -> ".join(names)


def convert_units(seq: t.Seq, src: Timing, dst: Timing) -> t.Seq:
    """Re-express every duration of ``seq`` from ``src`` timing in ``dst`` timing."""
    if src == dst:
        return seq
    if src.unit == dst.unit == "beats":
        factor = Fraction(dst.tempo_bpm) / Fraction(src.tempo_bpm)  # type: ignore[arg-type]
        conv = lambda d: d * factor  # noqa: E731
    elif src.unit == "beats" and dst.unit == "ms":
        conv = lambda d: max(1, round(Fraction(d) * 60000 / src.tempo_bpm))  # noqa: E731
    elif src.unit == "ms" and dst.unit == "beats":
        conv = lambda d: Fraction(d) * dst.tempo_bpm / 60000  # noqa: E731
    else:
        raise ValueError(f"timing {src.unit} cannot be converted to {dst.unit}")
    return map_durations(seq, conv)


def map_durations(seq: t.Seq, fn) -> t.Seq:
    def m(n):
        if isinstance(n, t.PoseNode):
            return t.PoseNode(fn(n.duration), n.slots, n.span)
        if isinstance(n, t.RestNode):
            return t.RestNode(fn(n.duration), n.span)
        if isinstance(n, t.StaffNode):
            cols = tuple((c, tuple(t.StaffEntryNode(e.value, fn(e.duration), None if e.at is None else (fn(e.at) if e.at else e.at), e.span) for e in es)) for c, es in n.columns)
            return t.StaffNode(cols, n.span)
        return t.map_bodies(n, lambda s: map_durations(s, fn))
    return t.Seq(tuple(m(n) for n in seq.items), seq.span)
