"""Bound the size of a score before expanding it.

``repeat 100000000 { ... }`` or phrases that play each other twice, thirty deep, are a
few bytes of text and billions of symbols. This pass computes the expanded size
symbolically (no expansion) and refuses a score beyond ``MAX_SYMBOLS`` with an error at
the construct that multiplies it, so no later pass ever allocates it.
"""

from __future__ import annotations

from laban.compiler import tree as t
from laban.compiler.passes.context import PassContext
from laban.lang.errors import Diagnostic, Severity

__all__ = ["MAX_SYMBOLS", "check_size", "expanded_size"]

MAX_SYMBOLS = 100_000


def expanded_size(tree: t.ScoreTree, ctx: PassContext, *, unknown_score: int = 0) -> tuple[int, t.Node | None]:
    """(number of symbols after expansion, the repeat/play/use that contributes most).

    ``unknown_score``: what a ``use`` of a score ``ctx.lookup`` does not find counts (0
    for the compiler, which reports it; the runtime's bound gives library gestures a size
    without loading the library). Unknown and cyclic phrases count 0 (resolve reports them).

    >>> from laban.compiler.lower import lower_score
    >>> from laban.lang.parser import parse
    >>> doc = parse("score x { phrase w { pose 1 { head: forward middle } } repeat 10 { play w } use wave }")
    >>> expanded_size(lower_score(doc.scores[0])[0], PassContext(), unknown_score=500)[0]
    510
    """
    memo: dict[tuple, int] = {}
    active: set[tuple] = set()
    worst: list = [0, None]

    def seq(s: t.Seq, owner: t.ScoreTree) -> int:
        return sum(node(n, owner) for n in s.items)

    def ref(key: tuple, body: t.Seq | None, owner: t.ScoreTree) -> int:
        if body is None or key in active:
            return 0  # unknown or cyclic: resolve reports it
        if key not in memo:
            active.add(key)
            memo[key] = seq(body, owner)
            active.discard(key)
        return memo[key]

    def node(n, owner: t.ScoreTree) -> int:
        if isinstance(n, t.PoseNode):
            size = len(n.slots)
        elif isinstance(n, t.StaffNode):
            size = sum(len(es) for _, es in n.columns)
        elif isinstance(n, t.RestNode):
            size = 1
        elif isinstance(n, t.Seq):
            size = seq(n, owner)
        elif isinstance(n, t.PlayNode):
            size = ref(("phrase", owner.name, n.name), owner.phrases.get(n.name), owner)
        elif isinstance(n, t.UseNode):
            other = ctx.lookup(n.name)
            size = ref(("score", n.name), other.body, other) if other else unknown_score
        elif isinstance(n, t.RepeatNode):
            size = n.count * seq(n.body, owner)
        elif isinstance(n, (t.MirrorNode, t.VaryNode)):
            size = seq(n.body, owner)
        elif isinstance(n, t.ChooseNode):
            size = max((seq(a, owner) for a in n.alternatives), default=0)
        else:
            size = 0
        if isinstance(n, (t.RepeatNode, t.PlayNode, t.UseNode)) and size > worst[0]:
            worst[0], worst[1] = size, n
        return size

    return seq(tree.body, tree), worst[1]


def check_size(tree: t.ScoreTree, ctx: PassContext) -> t.ScoreTree:
    total, culprit = expanded_size(tree, ctx)
    if total <= MAX_SYMBOLS:
        return tree
    ctx.diagnostics.append(Diagnostic(
        "LAB-E130", Severity.ERROR,
        f"score '{tree.name}' expands to {total:,} symbols (the limit is {MAX_SYMBOLS:,})",
        getattr(culprit, "span", None) or tree.span,
        "a gesture has tens of symbols; check the repeat counts and phrases that play each other"))
    return t.with_body(tree, t.Seq((), tree.body.span))
