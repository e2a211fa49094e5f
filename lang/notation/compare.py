"""Compare a notation with the reference tool's output (the older v1 JSON format).

The reference LabanotationSuite writes one JSON per key-frame algorithm
(``*.total.json``, ``*.parallel.json``, ``*.naive.json``) beside each capture:
``{name: {"Position0": {"start time": [ms], "duration": [ms], "head": [dir, lvl],
"right elbow": [...], "right wrist": [...], "left elbow": [...], "left wrist": [...],
"rotation": ["ToLeft", deg]}, ...}}``. "elbow" is the upper arm, "wrist" the forearm.

Agreement measures (all fractions of segment directions that are equal):

- ``ref_to_ours``: for each reference key pose, our key pose nearest in time;
- ``ours_to_ref``: for each of our key poses, the reference key pose nearest in time;
- ``agreement``: the mean of the two (a pose found by one side only costs both ways);
- ``frame``: our quantized direction at the reference key times themselves, which
  isolates the body frame and quantization from key-frame selection.

:func:`sequence_agreement` is the measure of issue 16: per body part, the sequence of
distinct directions (consecutive repeats collapsed) of each side's key poses, and
1 - (edit distance / the longer length); averaged over the five parts.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

from laban.lang.directions import Direction, Horizontal, Level
from laban.lang.errors import Diagnostic, LabanError, Severity

__all__ = ["RefPose", "read_v1_json", "v1_direction", "agreement", "edit_distance", "sequence_agreement"]

_V1_PARTS = {
    "head": "head",
    "right elbow": "right_arm",
    "right wrist": "right_forearm",
    "left elbow": "left_arm",
    "left wrist": "left_forearm",
}
_V1_LEVEL = {"high": Level.HIGH, "normal": Level.MIDDLE, "middle": Level.MIDDLE, "low": Level.LOW}


@dataclass(frozen=True)
class RefPose:
    time: float  # [s]
    targets: Mapping[str, Direction]


def v1_direction(pair: Sequence[str]) -> Direction:
    """``["Left Forward", "High"]`` -> Direction."""
    h = "_".join(pair[0].strip().lower().split())
    return Direction(Horizontal(h), _V1_LEVEL[pair[1].strip().lower()])


def read_v1_json(path: str | Path) -> list[RefPose]:
    """Key poses of a v1 JSON file, in time order."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
        (body,) = data.values()
        poses = []
        for _key, pos in body.items():
            t = float(pos["start time"][0]) / 1000.0
            targets = {col: v1_direction(pos[part]) for part, col in _V1_PARTS.items() if part in pos}
            poses.append(RefPose(t, targets))
    except (OSError, ValueError, KeyError, TypeError, IndexError, AttributeError) as e:
        raise LabanError(Diagnostic("LAB-I220", Severity.ERROR, f"{path}: not a v1 Labanotation JSON ({e})")) from None
    poses.sort(key=lambda p: p.time)
    return poses


def _match(a: Mapping[str, Direction], b: Mapping[str, Direction]) -> tuple[int, int]:
    cols = [c for c in a if c in b]
    return sum(a[c] == b[c] for c in cols), len(cols)


def _nearest(times: Sequence[float], t: float) -> int:
    return min(range(len(times)), key=lambda i: abs(times[i] - t))


def agreement(notation, ref: Sequence[RefPose]) -> dict:
    """Agreement of a :class:`~laban.lang.notation.notate.Notation` with reference poses."""
    from .notate import SEGMENT_COLUMNS, quantize

    ours_t = notation.key_times
    ours = notation.key_poses
    ref_t = [p.time for p in ref]
    hit = tot = 0
    for p in ref:
        h, n = _match(p.targets, ours[_nearest(ours_t, p.time)])
        hit, tot = hit + h, tot + n
    r2o = hit / tot if tot else 0.0
    hit = tot = 0
    for t, pose in zip(ours_t, ours):
        h, n = _match(pose, ref[_nearest(ref_t, t)].targets)
        hit, tot = hit + h, tot + n
    o2r = hit / tot if tot else 0.0
    hit = tot = 0
    per_col = {c: [0, 0] for c in SEGMENT_COLUMNS}
    times = notation.times
    for p in ref:
        i = int(min(len(times) - 1, max(0, round((p.time - times[0]) / (times[1] - times[0])))))
        if notation.frame_poses is not None:
            dirs = notation.frame_poses[i]
        else:
            dirs = dict(zip(SEGMENT_COLUMNS, quantize(notation.vectors[i])))
        for c in SEGMENT_COLUMNS:
            if c in p.targets:
                per_col[c][0] += dirs[c] == p.targets[c]
                per_col[c][1] += 1
        h, n = _match(p.targets, dirs)
        hit, tot = hit + h, tot + n
    return {
        "ref_key_frames": len(ref),
        "key_frames": len(ours),
        "ref_to_ours": r2o,
        "ours_to_ref": o2r,
        "agreement": (r2o + o2r) / 2,
        "frame": hit / tot if tot else 0.0,
        "frame_per_column": {c: (h / n if n else 0.0) for c, (h, n) in per_col.items()},
    }


def edit_distance(a: Sequence, b: Sequence) -> int:
    """Levenshtein distance (insert, delete, substitute: cost 1 each)."""
    prev = list(range(len(b) + 1))
    for i, x in enumerate(a, start=1):
        cur = [i]
        for j, y in enumerate(b, start=1):
            cur.append(min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (x != y)))
        prev = cur
    return prev[-1]


def _distinct(seq: Sequence) -> list:
    out: list = []
    for x in seq:
        if not out or out[-1] != x:
            out.append(x)
    return out


def sequence_agreement(poses: Sequence[Mapping[str, Direction]], ref: Sequence[RefPose]) -> dict:
    """Per part and mean of 1 - edit distance / longer length between the sequences of
    distinct directions of ``poses`` (e.g. :attr:`Notation.key_poses`) and of the
    reference key poses. A part neither side holds counts as 1."""
    from .notate import SEGMENT_COLUMNS

    parts = {}
    for c in SEGMENT_COLUMNS:
        a = _distinct([p[c] for p in poses if c in p])
        b = _distinct([p.targets[c] for p in ref if c in p.targets])
        n = max(len(a), len(b))
        parts[c] = 1.0 - edit_distance(a, b) / n if n else 1.0
    return {"parts": parts, "mean": sum(parts.values()) / len(parts)}
