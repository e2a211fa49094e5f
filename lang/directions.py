"""The 27 Labanotation directions and the geometry behind them.

A direction symbol names where a body segment points: one of nine horizontal
directions (``place`` plus the eight compass directions) at one of three levels.
``place middle`` has no direction on the sphere (it means "the segment is where it
started"); it stays representable because 10 published key poses use it, and the lint
rule LAB-W101 flags it.

Laban frame: x forward, y left, z up, in the performer's torso. High and low are +/-45
degrees of elevation. Pure Python on purpose: parse/fmt/lint must start fast.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

__all__ = [
    "Horizontal",
    "Level",
    "Direction",
    "ALL_DIRECTIONS",
    "WELL_DEFINED_DIRECTIONS",
    "geodesic_angle",
    "nearest_direction",
]


class Horizontal(str, Enum):
    """Horizontal part of a direction symbol; values are the .lab spellings."""

    PLACE = "place"
    FORWARD = "forward"
    LEFT_FORWARD = "left_forward"
    LEFT = "left"
    LEFT_BACKWARD = "left_backward"
    BACKWARD = "backward"
    RIGHT_BACKWARD = "right_backward"
    RIGHT = "right"
    RIGHT_FORWARD = "right_forward"

    @property
    def azimuth_deg(self) -> float | None:
        """Angle about the up axis, counter-clockwise from forward (left is +90)."""
        return _AZIMUTH.get(self)

    def mirrored(self) -> "Horizontal":
        return _MIRROR_H[self]


class Level(str, Enum):
    HIGH = "high"
    MIDDLE = "middle"
    LOW = "low"

    @property
    def elevation_deg(self) -> float:
        return {Level.HIGH: 45.0, Level.MIDDLE: 0.0, Level.LOW: -45.0}[self]


_AZIMUTH = {
    Horizontal.FORWARD: 0.0,
    Horizontal.LEFT_FORWARD: 45.0,
    Horizontal.LEFT: 90.0,
    Horizontal.LEFT_BACKWARD: 135.0,
    Horizontal.BACKWARD: 180.0,
    Horizontal.RIGHT_BACKWARD: -135.0,
    Horizontal.RIGHT: -90.0,
    Horizontal.RIGHT_FORWARD: -45.0,
}
_MIRROR_H = {
    Horizontal.PLACE: Horizontal.PLACE,
    Horizontal.FORWARD: Horizontal.FORWARD,
    Horizontal.BACKWARD: Horizontal.BACKWARD,
    Horizontal.LEFT: Horizontal.RIGHT,
    Horizontal.RIGHT: Horizontal.LEFT,
    Horizontal.LEFT_FORWARD: Horizontal.RIGHT_FORWARD,
    Horizontal.RIGHT_FORWARD: Horizontal.LEFT_FORWARD,
    Horizontal.LEFT_BACKWARD: Horizontal.RIGHT_BACKWARD,
    Horizontal.RIGHT_BACKWARD: Horizontal.LEFT_BACKWARD,
}
# Compass order, used for "one step toward a neighbouring direction".
COMPASS: tuple[Horizontal, ...] = (
    Horizontal.FORWARD,
    Horizontal.LEFT_FORWARD,
    Horizontal.LEFT,
    Horizontal.LEFT_BACKWARD,
    Horizontal.BACKWARD,
    Horizontal.RIGHT_BACKWARD,
    Horizontal.RIGHT,
    Horizontal.RIGHT_FORWARD,
)
LEVELS: tuple[Level, ...] = (Level.HIGH, Level.MIDDLE, Level.LOW)


@dataclass(frozen=True, order=True)
class Direction:
    """One direction symbol: ``Direction(Horizontal.LEFT, Level.HIGH)``."""

    horizontal: Horizontal
    level: Level

    @classmethod
    def parse(cls, text: str) -> "Direction":
        """``"left_forward high"`` -> Direction. Raises ValueError on bad words."""
        h, lvl = text.split()
        return cls(Horizontal(h), Level(lvl))

    # The answers below are remembered in the instance's __dict__ (beside the fields, which
    # equality, hashing, ordering and repr alone read): the parser makes each of the 27
    # symbols once, and the compiler asks them some hundred times a gesture (each lookup
    # by the symbol, as before, hashed two enum members in Python). They are the same in
    # every process (no hash is kept): a pickled symbol carries them safely.

    @property
    def is_defined(self) -> bool:
        """False only for ``place middle``, which has no vector."""
        try:
            return self.__dict__["_defined"]
        except KeyError:
            v = self.__dict__["_defined"] = not (self.horizontal is Horizontal.PLACE and self.level is Level.MIDDLE)
            return v

    def vector(self) -> tuple[float, float, float] | None:
        """Unit vector in the Laban frame (x forward, y left, z up); None for place middle."""
        try:
            return self.__dict__["_vector"]
        except KeyError:
            pass
        try:
            v = _VECTORS[self]  # 27 symbols: computed once each (key poses ask thousands of times)
        except KeyError:
            v = _VECTORS[self] = self._vector()
        self.__dict__["_vector"] = v
        return v

    def _vector(self) -> tuple[float, float, float] | None:
        if self.horizontal is Horizontal.PLACE:
            if self.level is Level.HIGH:
                return (0.0, 0.0, 1.0)
            if self.level is Level.LOW:
                return (0.0, 0.0, -1.0)
            return None
        az = math.radians(self.horizontal.azimuth_deg)  # type: ignore[arg-type]
        el = math.radians(self.level.elevation_deg)
        c = math.cos(el)
        return (c * math.cos(az), c * math.sin(az), math.sin(el))

    def mirrored(self) -> "Direction":
        """Reflect left/right (the sagittal plane)."""
        return Direction(self.horizontal.mirrored(), self.level)

    def neighbours(self) -> tuple["Direction", ...]:
        """Directions one step away: adjacent compass point at the same level, or one
        level up/down with the same horizontal (place has the eight middle... see code)."""
        out: list[Direction] = []
        if self.horizontal is Horizontal.PLACE:
            lvl = Level.HIGH if self.level is Level.HIGH else Level.LOW
            if self.level is Level.MIDDLE:
                return ()
            return tuple(Direction(h, lvl) for h in COMPASS)
        i = COMPASS.index(self.horizontal)
        for j in (i - 1, i + 1):
            out.append(Direction(COMPASS[j % 8], self.level))
        li = LEVELS.index(self.level)
        for lj in (li - 1, li + 1):
            if 0 <= lj < 3:
                out.append(Direction(self.horizontal, LEVELS[lj]))
        return tuple(out)

    def __str__(self) -> str:
        try:
            return self.__dict__["_str"]
        except KeyError:
            v = self.__dict__["_str"] = f"{self.horizontal.value} {self.level.value}"
            return v


_VECTORS: dict[Direction, tuple[float, float, float] | None] = {}

ALL_DIRECTIONS: tuple[Direction, ...] = tuple(
    [Direction(h, lvl) for h in COMPASS for lvl in LEVELS]
    + [Direction(Horizontal.PLACE, Level.HIGH), Direction(Horizontal.PLACE, Level.LOW),
       Direction(Horizontal.PLACE, Level.MIDDLE)]
)
"""All 27 symbols (24 compass x level, place high/low, and the ambiguous place middle)."""

WELL_DEFINED_DIRECTIONS: tuple[Direction, ...] = tuple(d for d in ALL_DIRECTIONS if d.is_defined)
"""The 26 directions that have a vector."""


def geodesic_angle(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    """Angle [rad] between two unit vectors on the sphere (numerically safe)."""
    dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    cross = (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )
    return math.atan2(math.sqrt(cross[0] ** 2 + cross[1] ** 2 + cross[2] ** 2), dot)


def nearest_direction(v: tuple[float, float, float]) -> Direction:
    """Quantize a vector (any length > 0) to the closest of the 26 defined directions."""
    n = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
    if n == 0.0:
        raise ValueError("cannot quantize a zero vector")
    u = (v[0] / n, v[1] / n, v[2] / n)
    return min(WELL_DEFINED_DIRECTIONS, key=lambda d: geodesic_angle(u, d.vector()))  # type: ignore[arg-type]
