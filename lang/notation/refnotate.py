"""``laban notate --method naive|parallel|total``: the reference tool's pipeline.

The algorithms are in :mod:`laban.lang.notation.reference` (the project's own code
following Microsoft's LabanotationSuite, MIT License); this module runs them on a
:class:`~laban.lang.notation.capture.Capture` and builds the project's
:class:`~laban.lang.notation.notate.Notation` and score from their key frames.

Before the reference steps, the project's own cleaning runs (it leaves a clean capture
untouched): samples the sensor did not track, NaN coordinates and jumps are interpolated
over the capture's own frame times; the sensor's *inferred* samples are kept, as the
reference keeps them. Then dropped frames are filled on the frame grid, as the
reference's reader does.

What is written, as the reference writes it: at each key frame the direction and level
of the four arm segments of that (raw, unsmoothed) frame, binned by the reference's
quantization. The reference does not notate the head (it writes ``Forward Normal`` in
every pose) nor the torso turn (``ToLeft 0``); neither do these methods: the score's
start pose has the head forward middle and no turn. Unlike the reference's JSON (which
loses it), the score keeps the first frame as its start pose.
"""

from __future__ import annotations

import os

import numpy as np

from laban.compiler.ir import Meta
from laban.lang.directions import Direction, Horizontal, Level
from laban.lang.errors import Diagnostic, Severity

from . import reference as ref
from .capture import Capture
from .notate import SEGMENT_COLUMNS, Notation, build_score, score_name, clean, segment_vectors

__all__ = ["REFERENCE_METHODS", "notate_reference"]

REFERENCE_METHODS: tuple[str, ...] = ("total", "parallel", "naive")

_LIMBS = SEGMENT_COLUMNS[1:]  # right_arm, right_forearm, left_arm, left_forearm
_HEAD = Direction(Horizontal.FORWARD, Level.MIDDLE)


def _frames(cap: Capture, diags: list) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    t, joints, d = clean(cap, keep_inferred=True, resample=False)
    diags += d
    times, joints, _filled = ref.fill_gaps(t, joints)
    return times, joints


def notate_reference(cap: Capture, method: str = "total", *, name: str | None = None, grid_ms: int = 10,
                     meta: Meta | None = None, params: ref.RefParams | None = None) -> Notation:
    """Notate a capture by one of the reference tool's key-frame algorithms."""
    diags = list(cap.diagnostics)
    times, j = _frames(cap, diags)
    n = len(times)
    dt = float(times[1] - times[0])
    p = (params or ref.RefParams()).scaled(1.0 / dt)
    axes = ref.reference_axes(j["shoulder_left"], j["shoulder_right"], j["spine_mid"], cap.left_handed)
    vec = segment_vectors(j, axes)  # (T, 5, 3): head, then the four limb segments
    theta, phi = ref.spherical(vec[:, 1:, :])  # (T, 4)
    labels = [ref.bins(theta[:, s], phi[:, s]) for s in range(len(_LIMBS))]
    if method == "naive":
        keys = list(range(n))
    elif method == "total":
        keys = ref.total_key_frames(j["wrist_left"], j["wrist_right"], dt, p)
    else:
        speeds = [ref.angular_speed(theta[:, s], phi[:, s], p.quirks) for s in range(len(_LIMBS))]
        keys = ref.parallel_key_frames(speeds, labels, p)
    frames = sorted({0, n - 1, *keys})
    frame_poses = [dict(zip(SEGMENT_COLUMNS, row)) for row in zip([_HEAD] * n, *labels)]
    poses = [frame_poses[i] for i in frames]
    nm = name or score_name(os.path.basename(cap.source))
    meta = meta or Meta(source=f"{os.path.basename(cap.source)} (skeleton capture)",
                        description=f"notated by laban notate --method {method} (the reference tool's algorithm)")
    score = build_score(nm, times, frames, poses, [0.0] * len(frames), meta, grid_ms)
    if not score.columns:
        diags.append(Diagnostic("LAB-I213", Severity.NOTE,
                                f"{cap.source}: no movement between key frames: the score is only a start pose"))
    speed = np.linalg.norm(np.gradient(vec, dt, axis=0), axis=2)
    return Notation(score, times, vec, speed, frames, poses, [0.0] * len(frames), diags, frame_poses)
