"""The structural IR: a score as a small tree with exact time, before flattening.

Lowering produces it from the AST; the structural passes (resolve, repeat, mirror,
variation) rewrite it; ``flatten`` turns it into the flat :class:`laban.compiler.ir.Score`.
Nodes are frozen; passes build new trees.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from typing import Mapping, Union

from laban.compiler.ir import Meta, Time, Timing, Value
from laban.lang.fastinit import fast_init
from laban.lang.spans import Span

__all__ = [
    "HOLD", "Hold", "Slot", "PoseNode", "RestNode", "StaffEntryNode", "StaffNode", "PlayNode",
    "UseNode", "RepeatNode", "MirrorNode", "VaryNode", "ChooseNode", "Seq", "Node", "ScoreTree", "map_bodies",
    "with_body", "kinds",
]


@dataclass(frozen=True)
class Hold:
    """The column keeps its current direction."""


HOLD = Hold()


@fast_init
@dataclass(frozen=True)
class Slot:
    """One column's symbol inside a pose."""

    column: str
    value: Value | Hold
    span: Span | None = field(default=None, compare=False)


@fast_init
@dataclass(frozen=True)
class PoseNode:
    duration: Time
    slots: tuple[Slot, ...]
    span: Span | None = field(default=None, compare=False)


@fast_init
@dataclass(frozen=True)
class RestNode:
    duration: Time
    span: Span | None = field(default=None, compare=False)


@fast_init
@dataclass(frozen=True)
class StaffEntryNode:
    value: Value | Hold
    duration: Time
    at: Time | None = None
    span: Span | None = field(default=None, compare=False)


@fast_init
@dataclass(frozen=True)
class StaffNode:
    columns: tuple[tuple[str, tuple[StaffEntryNode, ...]], ...]
    span: Span | None = field(default=None, compare=False)


@fast_init
@dataclass(frozen=True)
class PlayNode:
    name: str
    span: Span | None = field(default=None, compare=False)


@fast_init
@dataclass(frozen=True)
class UseNode:
    name: str
    span: Span | None = field(default=None, compare=False)


@fast_init
@dataclass(frozen=True)
class RepeatNode:
    count: int
    body: "Seq"
    span: Span | None = field(default=None, compare=False)


@fast_init
@dataclass(frozen=True)
class MirrorNode:
    body: "Seq"
    span: Span | None = field(default=None, compare=False)


@fast_init
@dataclass(frozen=True)
class VaryNode:
    """Seeded, bounded changes: durations scaled by up to +/- ``jitter`` (a fraction),
    directions moved up to ``amplitude`` neighbour steps."""

    jitter: Fraction
    amplitude: int
    body: "Seq"
    span: Span | None = field(default=None, compare=False)


@fast_init
@dataclass(frozen=True)
class ChooseNode:
    alternatives: tuple["Seq", ...]
    span: Span | None = field(default=None, compare=False)


Node = Union[PoseNode, RestNode, StaffNode, PlayNode, UseNode, RepeatNode, MirrorNode, VaryNode, ChooseNode, "Seq"]


@fast_init
@dataclass(frozen=True)
class Seq:
    """Items played one after another."""

    items: tuple[Node, ...] = ()
    span: Span | None = field(default=None, compare=False)


@fast_init
@dataclass(frozen=True)
class ScoreTree:
    name: str
    meta: Meta
    timing: Timing
    initial: Mapping[str, Value]
    phrases: Mapping[str, Seq]
    body: Seq
    span: Span | None = field(default=None, compare=False)
    initial_spans: Mapping[str, Span] = field(default_factory=dict, compare=False)


def map_bodies(n: Node, fn) -> Node:
    """``n`` with ``fn`` applied to each body it contains (a Seq's items are not bodies:
    a Seq maps to itself with ``fn`` applied to it). Leaves are returned unchanged. The
    one place that knows which nodes hold bodies, for passes that rewrite one kind of
    node and pass the rest through."""
    if isinstance(n, Seq):
        return fn(n)
    if isinstance(n, RepeatNode):
        return RepeatNode(n.count, fn(n.body), n.span)
    if isinstance(n, MirrorNode):
        return MirrorNode(fn(n.body), n.span)
    if isinstance(n, VaryNode):
        return VaryNode(n.jitter, n.amplitude, fn(n.body), n.span)
    if isinstance(n, ChooseNode):
        return ChooseNode(tuple(fn(a) for a in n.alternatives), n.span)
    return n


def with_body(tree: "ScoreTree", body: Seq) -> "ScoreTree":
    return ScoreTree(tree.name, tree.meta, tree.timing, tree.initial, tree.phrases, body, tree.span, tree.initial_spans)


def kinds(s: Seq) -> frozenset[type]:
    """The node types inside ``s`` (at any depth, bodies included; phrases and other
    scores a reference names are not). A pass with nothing of its kind to rewrite
    returns the tree as it is. Remembered on the Seq itself (it is immutable; the cache is
    no field: equality, hashing and repr do not see it)."""
    got = s.__dict__.get("_kinds")
    if got is None:
        found: set[type] = set()
        for n in s.items:
            found.add(type(n))
            if type(n) is Seq:
                found |= kinds(n)
            elif isinstance(n, (RepeatNode, MirrorNode, VaryNode)):
                found |= kinds(n.body)
            elif type(n) is ChooseNode:
                for a in n.alternatives:
                    found |= kinds(a)
        got = frozenset(found)
        s.__dict__["_kinds"] = got
    return got
