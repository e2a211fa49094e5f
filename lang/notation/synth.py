"""Synthetic skeleton captures from a score: the inverse of :func:`notate`, for tests,
demos and checking a capture pipeline end to end.

The performer stands ``distance`` m in front of the camera (Kinect camera space: x to
the subject's right, y up, the subject faces -z), turned ``yaw`` degrees about the
vertical; each segment follows
the score, easing in and out of every symbol (smoothstep), so it stops at key poses as
a person does. A torso turn carries the chest, shoulders, arms and head about the spine
(the hips stay).
"""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np

from laban.compiler import ir

from .capture import KINECT_JOINTS, TRACKED, Capture
from .distance import DISTANCE_COLUMNS, REST, poses_at

__all__ = ["capture_from_score", "write_kinect_csv", "random_held_score"]

# Body in the Laban frame (x forward, y left, z up) [m], origin at spine_base.
_BODY = {
    "spine_base": (0.0, 0.0, 0.0), "spine_mid": (0.0, 0.0, 0.30), "spine_shoulder": (0.0, 0.0, 0.50),
    "neck": (0.0, 0.0, 0.56), "shoulder_left": (0.0, 0.18, 0.50), "shoulder_right": (0.0, -0.18, 0.50),
    "hip_left": (0.0, 0.08, 0.0), "hip_right": (0.0, -0.08, 0.0),
    "knee_left": (0.0, 0.09, -0.42), "knee_right": (0.0, -0.09, -0.42),
    "ankle_left": (0.0, 0.09, -0.82), "ankle_right": (0.0, -0.09, -0.82),
    "foot_left": (0.08, 0.09, -0.87), "foot_right": (0.08, -0.09, -0.87),
}
_UPPER, _FORE, _HAND, _HEAD = 0.28, 0.25, 0.08, 0.16


def _smoothstep(u: float) -> float:
    return u * u * (3.0 - 2.0 * u)


def _torso_turn(score: ir.Score, ts: np.ndarray) -> np.ndarray:
    tm = score.timing
    init = score.initial.get("torso")
    prev = init.degrees if isinstance(init, ir.Turn) else 0.0
    out = np.full(len(ts), prev)
    for s in score.columns.get("torso", ()):
        if not isinstance(s.value, ir.Turn):
            continue
        a, b = tm.to_seconds(s.start), tm.to_seconds(s.end)
        u = np.clip((ts - a) / (b - a), 0.0, 1.0)
        step = np.where(ts >= a, prev + (s.value.degrees - prev) * np.vectorize(_smoothstep)(u), out)
        out = np.where(ts >= a, step, out)
        prev = s.value.degrees
    return out


def capture_from_score(score: ir.Score, *, fps: float = 30.0, yaw: float = 0.0, distance: float = 2.5,
                       tail: float = 0.5, noise: float = 0.0, seed: int = 0) -> Capture:
    """A Kinect-like capture of a performer following ``score``. ``yaw`` [deg] turns the
    performer to their left; ``tail`` [s] of stillness after the end; ``noise`` [m]
    standard deviation of Gaussian jitter added to every joint."""
    dur = score.timing.to_seconds(score.duration) + tail
    n = max(3, int(round(dur * fps)) + 1)
    ts = np.arange(n) / fps
    V = poses_at(score, list(ts), ease=_smoothstep)  # (T, 5, 3) Laban frame
    for c, col in enumerate(DISTANCE_COLUMNS):  # place middle has no vector: rest there
        z = ~V[:, c].any(-1)
        V[z, c] = REST[col].vector()
    cols = {col: V[:, c] for c, col in enumerate(DISTANCE_COLUMNS)}
    J = {k: np.tile(np.array(v), (n, 1)) for k, v in _BODY.items()}
    turn = _torso_turn(score, ts)  # [deg] chest against hips, + = left
    f = cols["head"]  # face direction -> neck->head line (inverse of notate's tip)
    J["head"] = J["neck"] + _HEAD * np.stack([-f[:, 2], f[:, 1], f[:, 0]], axis=1)
    for side in ("left", "right"):
        J[f"elbow_{side}"] = J[f"shoulder_{side}"] + _UPPER * cols[f"{side}_arm"]
        J[f"wrist_{side}"] = J[f"elbow_{side}"] + _FORE * cols[f"{side}_forearm"]
        J[f"hand_{side}"] = J[f"wrist_{side}"] + _HAND * cols[f"{side}_forearm"]
        J[f"hand_tip_{side}"] = J[f"wrist_{side}"] + 1.6 * _HAND * cols[f"{side}_forearm"]
        J[f"thumb_{side}"] = J[f"hand_{side}"]
    # The torso turn carries the chest, shoulders, arms and head about the spine.
    c, sn = np.cos(np.radians(turn)), np.sin(np.radians(turn))
    for name in ("spine_shoulder", "neck", "head", "shoulder_left", "shoulder_right", "elbow_left", "elbow_right",
                 "wrist_left", "wrist_right", "hand_left", "hand_right", "hand_tip_left", "hand_tip_right",
                 "thumb_left", "thumb_right"):
        x, y = J[name][:, 0].copy(), J[name][:, 1].copy()
        J[name][:, 0] = c * x - sn * y
        J[name][:, 1] = sn * x + c * y
    # Laban (forward, left, up) -> camera: forward = -z, left = -x, up = +y; then yaw.
    M = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])  # rows: camera x, y, z
    a = math.radians(yaw)
    Ry = np.array([[math.cos(a), 0.0, -math.sin(a)], [0.0, 1.0, 0.0], [math.sin(a), 0.0, math.cos(a)]])
    R = Ry @ M
    rng = np.random.default_rng(seed)
    pos = np.zeros((n, len(KINECT_JOINTS), 3))
    for i, name in enumerate(KINECT_JOINTS):
        p = J[name] @ R.T + np.array([0.0, 0.2, distance])
        if noise:
            p = p + rng.normal(0.0, noise, p.shape)
        pos[:, i] = p
    state = np.full((n, len(KINECT_JOINTS)), TRACKED, dtype=np.int8)
    return Capture(ts, pos, KINECT_JOINTS, f"<synthetic {score.name}>", state)


def write_kinect_csv(cap: Capture, path: str | Path) -> Path:
    """Write a capture with the 25 Kinect joints in the Kinect v2 CSV layout
    (timestamps in 100 ns ticks, trailing comma like the sensor tool)."""
    p = Path(path)
    idx = [cap.joints.index(j) for j in KINECT_JOINTS]
    state = cap.state if cap.state is not None else np.full(cap.positions.shape[:2], TRACKED)
    lines = []
    for t in range(cap.n_frames):
        fields = [str(int(round(89810000000 + cap.times[t] * 1e7)))]
        for i in idx:
            x, y, z = cap.positions[t, i]
            fields += [f"{x:.6g}", f"{y:.6g}", f"{z:.6g}", str(int(state[t, i]))]
        lines.append(",".join(fields) + ",")
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return p


def random_held_score(rng: random.Random) -> tuple[ir.Score, list[dict]]:
    """A random score of held key poses (tests and benchmarks of `laban notate`): 2-5
    key poses, each moving 1-3 arm segments to any other direction (500-900 ms), then a
    300-400 ms hold. Returns the score and its key poses after each move (column ->
    Direction; the start pose not included)."""
    from laban.lang.directions import WELL_DEFINED_DIRECTIONS, Direction

    init = {c: Direction.parse("place low") for c in ir.LIMB_COLUMNS}
    init["head"] = Direction.parse("forward middle")
    cols: dict[str, list[ir.Symbol]] = {c: [] for c in ir.LIMB_COLUMNS}
    cur, t, poses = dict(init), 0, []
    for _ in range(rng.randint(2, 5)):
        dur = rng.choice([500, 700, 900])
        for c in rng.sample(ir.LIMB_COLUMNS[1:], rng.randint(1, 3)):
            d = rng.choice([d for d in WELL_DEFINED_DIRECTIONS if d != cur[c]])
            cols[c].append(ir.Symbol(t, dur, d))
            cur[c] = d
        t += dur + rng.choice([300, 400])
        poses.append(dict(cur))
    return ir.Score("r", initial=init, columns={c: tuple(v) for c, v in cols.items() if v}), poses
