"""The flat intermediate representation: a score as timed symbols per column.

Lowering turns the AST into a small tree (``compiler.tree``); the structural passes
(resolve, repeat, mirror, variation) rewrite that tree, and ``flatten`` produces this
IR: per column, a tuple of non-overlapping symbols with exact times (integer
milliseconds or ``Fraction`` beats). Only the ``timing`` pass turns time into seconds,
producing a :class:`TimedScore`, from which :func:`key_poses` derives what a robot
backend needs: the target of every segment at every key time.

Semantics (Labanotation): a direction symbol of duration d starting at t means the
segment *moves* during [t, t + d] and *arrives* at the direction at t + d. Between
symbols a segment holds where it is. The ``initial`` pose is where the gesture starts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Mapping, Union

# The columns and their joint groups live in one module, the language's (the formatter
# orders columns by it, validation rejects names not listed, the backends map them to groups).
from laban.lang.columns import COLUMNS, GROUP_COLUMNS, GROUPS, LIMB_COLUMNS, group_of_column
from laban.lang.directions import Direction
from laban.lang.fastinit import fast_init
from laban.lang.spans import Span

__all__ = [
    "Time",
    "COLUMNS",
    "LIMB_COLUMNS",
    "MIRROR_COLUMN",
    "GROUPS",
    "GROUP_COLUMNS",
    "group_of_column",
    "Turn",
    "Value",
    "Symbol",
    "Meta",
    "Timing",
    "Score",
    "TimedSymbol",
    "TimedScore",
    "SegmentTarget",
    "KeyPose",
    "key_poses",
    "slerp",
]

Time = Union[int, Fraction]
"""Exact time: integer milliseconds, or a Fraction of beats."""

MIRROR_COLUMN: Mapping[str, str] = {
    "head": "head",
    "torso": "torso",
    "right_arm": "left_arm",
    "left_arm": "right_arm",
    "right_forearm": "left_forearm",
    "left_forearm": "right_forearm",
}


@fast_init
@dataclass(frozen=True, order=True)
class Turn:
    """A torso rotation about the up axis [deg]; positive turns to the left
    (counter-clockwise seen from above), negative to the right."""

    degrees: float

    def mirrored(self) -> "Turn":
        return Turn(-self.degrees if self.degrees else 0.0)

    def __str__(self) -> str:
        return _turn_text(self.degrees)


def _turn_text(deg: float) -> str:
    if deg == 0:
        return "turn 0"
    side = "left" if deg > 0 else "right"
    mag = abs(deg)
    txt = str(int(mag)) if float(mag).is_integer() else repr(float(mag))
    return f"turn {side} {txt}"


Value = Union[Direction, Turn]


@fast_init
@dataclass(frozen=True)
class Symbol:
    """One symbol in one column: the segment moves to ``value`` during
    [start, start + duration] (exact time units of the score)."""

    start: Time
    duration: Time
    value: Value
    span: Span | None = field(default=None, compare=False)

    @property
    def end(self) -> Time:
        return self.start + self.duration


@fast_init
@dataclass(frozen=True)
class Meta:
    """Score metadata. ``words`` are words and multi-word phrases for the gesture engine."""

    concept: str | None = None
    words: tuple[str, ...] = ()
    source: str | None = None
    license: str | None = None
    author: str | None = None
    description: str | None = None
    extra: tuple[tuple[str, str], ...] = ()


@fast_init
@dataclass(frozen=True)
class Timing:
    """``unit`` is ``"ms"`` (integer durations) or ``"beats"`` with ``tempo_bpm``."""

    unit: str = "ms"
    tempo_bpm: Fraction | None = None

    def to_seconds(self, t: Time) -> float:
        if self.unit == "ms":
            return float(t) / 1000.0
        assert self.tempo_bpm is not None
        return float(Fraction(t) * 60 / self.tempo_bpm)


@fast_init
@dataclass(frozen=True)
class Score:
    """A flattened score: exact time, one sorted symbol tuple per column."""

    name: str
    meta: Meta = Meta()
    timing: Timing = Timing()
    initial: Mapping[str, Value] = field(default_factory=dict)
    columns: Mapping[str, tuple[Symbol, ...]] = field(default_factory=dict)
    span: Span | None = field(default=None, compare=False)

    @property
    def duration(self) -> Time:
        ends = [s.end for syms in self.columns.values() for s in syms]
        return max(ends) if ends else 0

    def symbols(self) -> list[tuple[str, Symbol]]:
        """All (column, symbol) pairs in time order, columns in canonical order on ties."""
        order = {c: i for i, c in enumerate(COLUMNS)}
        out = [(c, s) for c, syms in self.columns.items() for s in syms]
        out.sort(key=lambda cs: (cs[1].start, order.get(cs[0], len(order)), cs[0]))
        return out


@fast_init
@dataclass(frozen=True)
class TimedSymbol:
    """A symbol with time in seconds."""

    start: float
    duration: float
    value: Value
    span: Span | None = field(default=None, compare=False)

    @property
    def end(self) -> float:
        return self.start + self.duration


@fast_init
@dataclass(frozen=True)
class TimedScore:
    """The output of the ``timing`` pass: like :class:`Score`, time in seconds."""

    name: str
    meta: Meta
    initial: Mapping[str, Value]
    columns: Mapping[str, tuple[TimedSymbol, ...]]
    span: Span | None = field(default=None, compare=False)

    @property
    def duration(self) -> float:
        ends = [s.end for syms in self.columns.values() for s in syms]
        return max(ends) if ends else 0.0


@fast_init
@dataclass(frozen=True)
class SegmentTarget:
    """Where one column should be at one key time.

    ``vector`` is the unit direction in the Laban frame (x forward, y left, z up) for
    direction columns, None for ``place middle`` or for a Turn. When a symbol is still
    in progress at this key time (another column's symbol ends here), ``vector`` is the
    spherical interpolation between where the segment came from and where it goes, and
    ``arriving`` is False. ``symbol`` is the symbol moving the segment (None while the
    segment is still in its initial pose or at rest)."""

    value: Value
    vector: tuple[float, float, float] | None
    arriving: bool
    symbol: TimedSymbol | None


@fast_init
@dataclass(frozen=True)
class KeyPose:
    """Targets of every column that has one at ``time`` [s]. Columns with no symbol
    and no initial value yet are absent: the robot keeps its rest posture there."""

    time: float
    targets: Mapping[str, SegmentTarget]


def slerp(a: tuple[float, float, float], b: tuple[float, float, float], u: float) -> tuple[float, float, float]:
    """The unit vector a fraction ``u`` of the way from ``a`` to ``b`` on the great circle
    (antiparallel: through the vertical, or forward for vertical vectors): how the IR
    interpolates a symbol in progress, and what the importers and the distance use.

    >>> [round(x, 6) for x in slerp((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), 0.5)]
    [0.707107, 0.707107, 0.0]
    """
    dot = max(-1.0, min(1.0, a[0] * b[0] + a[1] * b[1] + a[2] * b[2]))
    om = math.acos(dot)
    if om < 1e-9:
        return b
    if abs(om - math.pi) < 1e-6:
        # Antiparallel: no unique great circle; go through the nearest vertical/forward.
        mid = (0.0, 0.0, 1.0) if abs(a[2]) < 0.9 else (1.0, 0.0, 0.0)
        if u < 0.5:
            return slerp(a, mid, 2 * u)
        return slerp(mid, b, 2 * u - 1)
    s = math.sin(om)
    wa, wb = math.sin((1 - u) * om) / s, math.sin(u * om) / s
    return (wa * a[0] + wb * b[0], wa * a[1] + wb * b[1], wa * a[2] + wb * b[2])


def _vector(v: Value) -> tuple[float, float, float] | None:
    return v.vector() if isinstance(v, Direction) else None


def key_poses(score: TimedScore, eps: float = 1e-9) -> list[KeyPose]:
    """Key times are 0 (when an initial pose exists) and every symbol end.

    At each key time, each column's target is the value of the last symbol that ended
    at or before it; if a symbol is in progress, its target is interpolated on the
    sphere (direction columns) or linearly (Turn degrees) by elapsed fraction."""
    times = sorted({round(s.end, 9) for syms in score.columns.values() for s in syms})
    if score.initial and (not times or times[0] > eps):
        times.insert(0, 0.0)
    cols = sorted(set(score.columns) | set(score.initial), key=_col_order)
    # Per column, the index of the first symbol not ended by the current key time: times
    # increase, so it only moves forward (one pass per column instead of one per key time).
    nxt = dict.fromkeys(cols, 0)
    poses: list[KeyPose] = []
    for t in times:
        targets: dict[str, SegmentTarget] = {}
        for col in cols:
            syms = score.columns.get(col, ())
            i = nxt[col]
            while i < len(syms) and syms[i].end <= t + eps:
                i += 1
            nxt[col] = i
            prev_sym: TimedSymbol | None = syms[i - 1] if i > 0 else None
            prev_val: Value | None = prev_sym.value if prev_sym is not None else score.initial.get(col)
            current: SegmentTarget | None = None
            if i < len(syms) and syms[i].start < t - eps and prev_val is not None:
                s = syms[i]
                current = _interpolated(prev_val, s, (t - s.start) / s.duration)
            if current is None and prev_val is not None:
                arriving = prev_sym is not None and abs(prev_sym.end - t) <= eps
                current = SegmentTarget(prev_val, _vector(prev_val), arriving, prev_sym)
            if current is not None:
                targets[col] = current
        poses.append(KeyPose(t, targets))
    return poses


def _interpolated(prev: Value, s: TimedSymbol, u: float) -> SegmentTarget:
    if isinstance(s.value, Turn):
        p = prev.degrees if isinstance(prev, Turn) else 0.0
        return SegmentTarget(Turn(p + u * (s.value.degrees - p)), None, False, s)
    a, b = _vector(prev), _vector(s.value)
    if a is None or b is None:
        return SegmentTarget(prev, a, False, s)
    return SegmentTarget(s.value, slerp(a, b, u), False, s)


def _col_order(c: str) -> tuple[int, str]:
    return (COLUMNS.index(c) if c in COLUMNS else len(COLUMNS), c)
