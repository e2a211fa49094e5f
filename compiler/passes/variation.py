"""The variation pass: seeded, deterministic, bounded changes.

``variation jitter J% amplitude A { body }`` scales each pose's duration by a factor in
[1 - J, 1 + J] and moves each direction up to A steps toward neighbouring directions
(adjacent compass point or adjacent level). ``choose { a } or { b }`` picks one
alternative. The random stream depends only on (seed, score name, position of the
node in the tree), so the same seed always gives the same performance and a repeated
phrase varies from one repetition to the next. Seed None: the score as written (no
jitter, no amplitude, first alternative).
"""

from __future__ import annotations

import random
from fractions import Fraction

from laban.compiler import tree as t
from laban.compiler.passes.context import PassContext
from laban.lang.directions import Direction

__all__ = ["apply_variation"]

_BEAT_GRID = 96  # jittered beat durations are rounded to 1/96 beat


def _scale(d, f: float, ms: bool):
    """A duration ``d`` times ``f``: whole milliseconds (at least 1), or beats on the
    1/_BEAT_GRID grid (at least one step)."""
    if ms:
        return max(1, round(d * f))
    return max(Fraction(1, _BEAT_GRID), Fraction(d * Fraction(f)).limit_denominator(_BEAT_GRID))


def _move(v, r: random.Random, amp: int):
    """``v`` moved up to ``amp`` random steps to neighbouring directions (not a direction: as is)."""
    if not isinstance(v, Direction) or amp == 0:
        return v
    for _ in range(r.randint(0, amp)):
        nbrs = v.neighbours()
        if not nbrs:
            break
        v = r.choice(nbrs)
    return v


_VARIED = frozenset({t.VaryNode, t.ChooseNode})


def apply_variation(tree: t.ScoreTree, ctx: PassContext) -> t.ScoreTree:
    if not t.kinds(tree.body) & _VARIED:
        return tree  # nothing varies: the score as written, whatever the seed
    counter = [0]
    ms = tree.timing.unit == "ms"

    def scale(d, f: float):
        return _scale(d, f, ms)

    def rng() -> random.Random:
        counter[0] += 1
        return random.Random(f"{ctx.seed}:{tree.name}:{counter[0]}")

    def vary_seq(s: t.Seq, r: random.Random, jitter: Fraction, amp: int) -> t.Seq:
        return t.Seq(tuple(vary(n, r, jitter, amp) for n in s.items), s.span)

    def vary(n, r: random.Random, jitter: Fraction, amp: int):
        if isinstance(n, t.PoseNode):
            f = 1.0 + float(jitter) * r.uniform(-1.0, 1.0)
            slots = tuple(t.Slot(s.column, _move(s.value, r, amp), s.span) for s in n.slots)
            return t.PoseNode(scale(n.duration, f), slots, n.span)
        if isinstance(n, t.RestNode):
            return t.RestNode(scale(n.duration, 1.0 + float(jitter) * r.uniform(-1.0, 1.0)), n.span)
        if isinstance(n, t.StaffNode):
            f = 1.0 + float(jitter) * r.uniform(-1.0, 1.0)  # one factor keeps columns aligned
            cols = tuple((c, tuple(t.StaffEntryNode(_move(e.value, r, amp), scale(e.duration, f),
                                                     None if e.at is None else (scale(e.at, f) if e.at else e.at), e.span)
                                   for e in es)) for c, es in n.columns)
            return t.StaffNode(cols, n.span)
        if isinstance(n, t.Seq):
            return vary_seq(n, r, jitter, amp)
        if isinstance(n, t.VaryNode):  # nested: the inner bounds add up, capped
            return vary_seq(n.body, r, min(jitter + n.jitter, Fraction(1, 2)), min(amp + n.amplitude, 2))
        if isinstance(n, t.ChooseNode):
            return vary_seq(pick(n), r, jitter, amp)
        return n

    def pick(n: t.ChooseNode) -> t.Seq:
        if ctx.seed is None:
            counter[0] += 1
            return n.alternatives[0]
        return rng().choice(n.alternatives)

    def top(n):
        if isinstance(n, t.VaryNode):
            if ctx.seed is None:
                return top_seq(n.body)
            return top_seq(vary_seq(n.body, rng(), n.jitter, n.amplitude))
        if isinstance(n, t.ChooseNode):
            return top_seq(pick(n))
        if isinstance(n, t.Seq):
            return top_seq(n)
        return n

    def top_seq(s: t.Seq) -> t.Seq:
        return t.Seq(tuple(top(n) for n in s.items), s.span)

    return t.with_body(tree, top_seq(tree.body))
