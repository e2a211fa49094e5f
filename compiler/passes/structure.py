"""The structural rewrites: ``repeat N`` and ``mirror``. Pure functions tree -> tree."""

from __future__ import annotations

from laban.compiler import tree as t
from laban.compiler.ir import MIRROR_COLUMN, Turn
from laban.compiler.passes.context import PassContext
from laban.lang.directions import Direction

__all__ = ["expand_repeats", "apply_mirror", "mirror_value", "mirror_seq"]


def expand_repeats(tree: t.ScoreTree, ctx: PassContext) -> t.ScoreTree:
    """``repeat N { body }`` -> body, N times."""
    if t.RepeatNode not in t.kinds(tree.body):
        return tree

    def seq(s: t.Seq) -> t.Seq:
        out: list[t.Node] = []
        for n in s.items:
            if isinstance(n, t.RepeatNode):
                inner = seq(n.body)
                out.extend(inner for _ in range(n.count))
            else:
                out.append(t.map_bodies(n, seq))
        return t.Seq(tuple(out), s.span)

    return t.with_body(tree, seq(tree.body))


def mirror_value(v):
    if isinstance(v, (Direction, Turn)):
        return v.mirrored()
    return v


def mirror_seq(s: t.Seq) -> t.Seq:
    """Swap left and right columns and reflect every direction and turn."""

    def node(n):
        if isinstance(n, t.PoseNode):
            return t.PoseNode(n.duration, tuple(t.Slot(MIRROR_COLUMN.get(sl.column, sl.column), mirror_value(sl.value), sl.span) for sl in n.slots), n.span)
        if isinstance(n, t.StaffNode):
            cols = tuple((MIRROR_COLUMN.get(c, c), tuple(t.StaffEntryNode(mirror_value(e.value), e.duration, e.at, e.span) for e in es)) for c, es in n.columns)
            return t.StaffNode(cols, n.span)
        if isinstance(n, t.MirrorNode):
            return n.body  # mirror of a mirror is the original
        return t.map_bodies(n, mirror_seq)

    return t.Seq(tuple(node(n) for n in s.items), s.span)


def apply_mirror(tree: t.ScoreTree, ctx: PassContext) -> t.ScoreTree:
    """Replace every ``mirror { body }`` by the reflected body."""
    if t.MirrorNode not in t.kinds(tree.body):
        return tree

    def seq(s: t.Seq) -> t.Seq:
        return t.Seq(tuple(seq(mirror_seq(n.body)) if isinstance(n, t.MirrorNode) else t.map_bodies(n, seq)
                           for n in s.items), s.span)

    return t.with_body(tree, seq(tree.body))
