"""The .lab abstract syntax tree: a small tree of dataclasses, each with its span.

Equality ignores spans and layout (``blank_before``) but not comments, so "reparse the
formatter's output and get the same AST" is a plain ``==``. Comments are attached by
the parser: ``comments`` are the full-line comments just above a node, ``trailing`` is
the comment at the end of the node's last line; blocks keep comments that stand before
their closing brace in ``footer`` and a comment right after their opening brace in
``opener``.

Every class has a docstring: ``dataclass()`` computes one from ``inspect.signature`` for
a class without, at import time, which a fresh ``laban fmt`` paid for 21 times.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from typing import Union

from laban.lang.directions import Direction
from laban.lang.spans import Span

__all__ = [
    "Node", "Number", "DirectionSym", "TurnSym", "HoldSym", "SymbolSyntax", "Assign",
    "Meta", "TimingDecl", "StartPose", "Pose", "Rest", "StaffEntry", "StaffColumn", "Staff",
    "Play", "Use", "Repeat", "Mirror", "Variation", "Choose", "Phrase", "BodyItem",
    "ScoreItem", "Score", "Document", "Block",
]


@dataclass
class Node:
    """What every statement node has: comments above it, a trailing comment, layout, its span."""

    comments: list[str] = field(default_factory=list, kw_only=True)
    trailing: str | None = field(default=None, kw_only=True)
    blank_before: bool = field(default=False, compare=False, repr=False, kw_only=True)
    span: Span | None = field(default=None, compare=False, repr=False, kw_only=True)


@dataclass
class Number:
    """A numeric literal: exact value; ``text`` keeps the written form for messages."""

    value: Fraction
    text: str = field(default="", compare=False)
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass
class DirectionSym:
    """A direction symbol: ``forward high``."""

    direction: Direction
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass
class TurnSym:
    """Signed degrees, positive = to the left."""

    degrees: Fraction
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass
class HoldSym:
    """``hold`` in a column: the segment keeps its direction."""

    span: Span | None = field(default=None, compare=False, repr=False)


SymbolSyntax = Union[DirectionSym, TurnSym, HoldSym]


@dataclass
class Assign(Node):
    """``column: symbol`` inside a pose or the start pose."""

    column: str
    symbol: SymbolSyntax


@dataclass
class Meta(Node):
    """A metadata line: ``concept wave``, ``words "hello", "hi"``."""

    key: str
    values: list[str | Number]


@dataclass
class TimingDecl(Node):
    """``timing ms`` or ``timing beats TEMPO``."""

    unit: str  # "ms" | "beats"
    tempo: Number | None = None


@dataclass
class StartPose(Node):
    """``start { ... }``: where the gesture begins."""

    assigns: list[Assign]


@dataclass
class Pose(Node):
    """``pose DURATION { assignments }``."""

    duration: Number
    assigns: list[Assign]


@dataclass
class Rest(Node):
    """``hold 500`` at body level: every column holds."""

    duration: Number


@dataclass
class StaffEntry(Node):
    """One symbol of a staff column: ``[@AT] symbol DURATION``."""

    symbol: SymbolSyntax
    duration: Number
    at: Number | None = None


@dataclass
class StaffColumn(Node):
    """One column's line of a staff: ``column: entries``."""

    column: str
    entries: list[StaffEntry]


@dataclass
class Staff(Node):
    """``staff { columns }``: columns timed independently."""

    columns: list[StaffColumn]
    footer: list[str] = field(default_factory=list)
    opener: str | None = None  # a comment after the opening brace


@dataclass
class Block(Node):
    """``{ items }``: the body of a phrase, repeat, mirror, variation or alternative."""

    items: list["BodyItem"]
    footer: list[str] = field(default_factory=list)
    opener: str | None = None  # a comment after the opening brace


@dataclass
class Play(Node):
    """``play PHRASE``."""

    name: str


@dataclass
class Use(Node):
    """``use SCORE``."""

    name: str


@dataclass
class Repeat(Node):
    """``repeat COUNT { body }``."""

    count: Number
    body: Block


@dataclass
class Mirror(Node):
    """``mirror { body }``: left and right swapped."""

    body: Block


@dataclass
class Variation(Node):
    """``variation [jitter J%] [amplitude A] { body }``."""

    jitter: Number | None  # percent
    amplitude: Number | None
    body: Block


@dataclass
class Choose(Node):
    """``choose { a } or { b } ...``."""

    alternatives: list[Block]


BodyItem = Union[Pose, Rest, Staff, Play, Use, Repeat, Mirror, Variation, Choose]


@dataclass
class Phrase(Node):
    """``phrase NAME { body }``: a named body that ``play`` inlines."""

    name: str
    body: Block


ScoreItem = Union[Meta, TimingDecl, StartPose, Phrase, BodyItem]


@dataclass
class Score(Node):
    """``score NAME { items }``."""

    name: str
    items: list[ScoreItem]
    footer: list[str] = field(default_factory=list)
    opener: str | None = None  # a comment after the opening brace
    name_span: Span | None = field(default=None, compare=False, repr=False)


@dataclass
class Document(Node):
    """A parsed file: its scores, in order."""

    scores: list[Score]
    footer: list[str] = field(default_factory=list)
    filename: str = field(default="<string>", compare=False)
    source: str = field(default="", compare=False, repr=False)
