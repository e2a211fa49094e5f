"""The .lab abstract syntax tree: a small tree of dataclasses, each with its span.

Equality ignores spans and layout (``blank_before``) but not comments, so "reparse the
formatter's output and get the same AST" is a plain ``==``. Comments are attached by
the parser: ``comments`` are the full-line comments just above a node, ``trailing`` is
the comment at the end of the node's last line; blocks keep comments that stand before
their closing brace in ``footer`` and a comment right after their opening brace in
``opener``.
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
    direction: Direction
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass
class TurnSym:
    """Signed degrees, positive = to the left."""

    degrees: Fraction
    span: Span | None = field(default=None, compare=False, repr=False)


@dataclass
class HoldSym:
    span: Span | None = field(default=None, compare=False, repr=False)


SymbolSyntax = Union[DirectionSym, TurnSym, HoldSym]


@dataclass
class Assign(Node):
    column: str
    symbol: SymbolSyntax


@dataclass
class Meta(Node):
    key: str
    values: list[str | Number]


@dataclass
class TimingDecl(Node):
    unit: str  # "ms" | "beats"
    tempo: Number | None = None


@dataclass
class StartPose(Node):
    assigns: list[Assign]


@dataclass
class Pose(Node):
    duration: Number
    assigns: list[Assign]


@dataclass
class Rest(Node):
    """``hold 500`` at body level: every column holds."""

    duration: Number


@dataclass
class StaffEntry(Node):
    symbol: SymbolSyntax
    duration: Number
    at: Number | None = None


@dataclass
class StaffColumn(Node):
    column: str
    entries: list[StaffEntry]


@dataclass
class Staff(Node):
    columns: list[StaffColumn]
    footer: list[str] = field(default_factory=list)
    opener: str | None = None  # a comment after the opening brace


@dataclass
class Block(Node):
    items: list["BodyItem"]
    footer: list[str] = field(default_factory=list)
    opener: str | None = None  # a comment after the opening brace


@dataclass
class Play(Node):
    name: str


@dataclass
class Use(Node):
    name: str


@dataclass
class Repeat(Node):
    count: Number
    body: Block


@dataclass
class Mirror(Node):
    body: Block


@dataclass
class Variation(Node):
    jitter: Number | None  # percent
    amplitude: Number | None
    body: Block


@dataclass
class Choose(Node):
    alternatives: list[Block]


BodyItem = Union[Pose, Rest, Staff, Play, Use, Repeat, Mirror, Variation, Choose]


@dataclass
class Phrase(Node):
    name: str
    body: Block


ScoreItem = Union[Meta, TimingDecl, StartPose, Phrase, BodyItem]


@dataclass
class Score(Node):
    name: str
    items: list[ScoreItem]
    footer: list[str] = field(default_factory=list)
    opener: str | None = None  # a comment after the opening brace
    name_span: Span | None = field(default=None, compare=False, repr=False)


@dataclass
class Document(Node):
    scores: list[Score]
    footer: list[str] = field(default_factory=list)
    filename: str = field(default="<string>", compare=False)
    source: str = field(default="", compare=False, repr=False)
