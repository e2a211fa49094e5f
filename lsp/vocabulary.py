"""The words of .lab and what each means, for hover and completion. Derived from the
language's own tables (directions, columns, metadata keys) where they exist."""

from __future__ import annotations

import math

from laban.compiler.ir import COLUMNS
from laban.compiler.lower import KNOWN_META_KEYS
from laban.lang.directions import ALL_DIRECTIONS, Direction, Horizontal, Level

__all__ = ["HORIZONTALS", "LEVELS", "COLUMNS", "KEYWORDS", "META_KEYS", "DIRECTIONS", "COLUMN_DOCS",
           "describe_direction", "KEYWORD_DOCS"]

HORIZONTALS: tuple[str, ...] = tuple(h.value for h in Horizontal)
LEVELS: tuple[str, ...] = tuple(lv.value for lv in Level)
DIRECTIONS: tuple[Direction, ...] = ALL_DIRECTIONS
META_KEYS: tuple[str, ...] = KNOWN_META_KEYS

COLUMN_DOCS: dict[str, str] = {
    "head": "the head: where the face points",
    "right_arm": "the right upper arm: the direction from the shoulder to the elbow",
    "right_forearm": "the right forearm: the direction from the elbow to the wrist",
    "left_arm": "the left upper arm: the direction from the shoulder to the elbow",
    "left_forearm": "the left forearm: the direction from the elbow to the wrist",
    "torso": "the torso's rotation about the vertical: `turn left 30`, `turn right 45`, `turn 0`",
}

KEYWORD_DOCS: dict[str, str] = {
    "score": "`score NAME { ... }`: one gesture; a file holds one or more",
    "pose": "`pose DURATION { column: direction level, ... }`: one key pose; listed columns move, the others hold",
    "start": "`start { column: direction level, ... }`: where each segment starts (unlisted ones start at rest)",
    "staff": "`staff { column: symbol DURATION, [@START] symbol DURATION, ... }`: the score column by column",
    "phrase": "`phrase NAME { ... }`: a named block, performed by `play NAME`",
    "play": "`play NAME`: perform a phrase of this score",
    "use": "`use NAME`: perform another score (of this file or of the gesture library)",
    "repeat": "`repeat N { ... }`: perform the block N times",
    "mirror": "`mirror { ... }`: the block with left and right swapped",
    "variation": "`variation jitter N% amplitude A { ... }`: seeded timing jitter and amplitude toward neighbouring directions",
    "jitter": "`jitter N%`: random timing change of each symbol, up to N% (0-50%) of its duration",
    "amplitude": "`amplitude A`: move up to A steps toward neighbouring directions",
    "choose": "`choose { ... } or { ... }`: one of the blocks, picked by the seed",
    "or": "separates the alternatives of `choose`",
    "hold": "`hold` (a symbol): keep the previous direction; `hold DURATION` (a statement): every column holds",
    "timing": "`timing ms` (durations in milliseconds, the default) or `timing beats TEMPO` (beats at TEMPO per minute)",
    "ms": "durations are whole milliseconds",
    "beats": "`timing beats TEMPO`: durations are beats (fractions allowed, e.g. 1/2) at TEMPO beats per minute",
    "turn": "`turn [left|right] DEGREES`: a torso rotation (torso column only)",
    "concept": "`concept NAME`: the concept the gesture engine picks this score for",
    "words": '`words "hello", "good morning"`: words and phrases that trigger the concept',
    "source": '`source "..."`: where the score comes from',
    "license": '`license "MIT"`: under which license it may be used',
    "author": '`author "..."`: who wrote it',
    "description": '`description "..."`: what the gesture is',
}

KEYWORDS: tuple[str, ...] = ("score", "pose", "start", "staff", "phrase", "play", "use", "repeat", "mirror",
                             "variation", "choose", "or", "hold", "timing", *META_KEYS)

_WORDS_H = {
    "place": "", "forward": "forward", "backward": "backward", "left": "to the left", "right": "to the right",
    "left_forward": "forward and to the left", "right_forward": "forward and to the right",
    "left_backward": "backward and to the left", "right_backward": "backward and to the right",
}


def describe_direction(d: Direction) -> str:
    """What a direction symbol means, with its unit vector in the Laban frame."""
    h, lv = d.horizontal, d.level
    if not d.is_defined:
        return (f"**{d}**: no direction. Robots read it as \"hold where you are\" (ROB-W003); "
                "`place low` is the arm down, `place high` straight up (LAB-L008).")
    if h is Horizontal.PLACE:
        what = "straight up" if lv is Level.HIGH else "straight down"
        angles = f"elevation {lv.elevation_deg:+.0f} deg"
    else:
        where = _WORDS_H[h.value]
        what = {Level.HIGH: f"{where}, raised 45 deg above the horizontal", Level.MIDDLE: f"{where}, horizontal",
                Level.LOW: f"{where}, lowered 45 deg below the horizontal"}[lv]
        angles = f"azimuth {h.azimuth_deg:+.0f} deg (counter-clockwise from forward), elevation {lv.elevation_deg:+.0f} deg"
    v = d.vector()
    assert v is not None
    vec = ", ".join(f"{0.0 if abs(c) < 1e-12 else c:.3f}" for c in v)
    return (f"**{d}**: the segment points {what}; {angles}.\n\n"
            f"Unit vector ({vec}) in the performer's frame (x forward, y left, z up).")


def _check() -> None:  # the tables above cover the grammar's words
    assert set(_WORDS_H) == set(HORIZONTALS) and set(COLUMN_DOCS) == set(COLUMNS)
    assert math.isclose(len(DIRECTIONS), 27)


_check()
