"""What the simulated robot did, to files: the joint log (.npz or .json) and a video."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .body import SimBody

__all__ = ["write_log", "write_video"]


def write_log(body: SimBody, path: str | Path) -> Path:
    """``.npz`` (arrays) or ``.json``: joints, times [s], q and q_ref [rad], events."""
    lg = body.log()
    path = Path(path)
    events = [[e.t, e.kind, repr(e.detail)] for e in lg["events"]]
    if path.suffix == ".json":
        path.write_text(json.dumps({"joints": lg["joints"], "times": lg["times"].round(6).tolist(),
                                    "q": lg["q"].round(6).tolist(), "q_ref": lg["q_ref"].round(6).tolist(),
                                    "events": events}), encoding="utf-8")
    else:
        np.savez_compressed(path, joints=np.asarray(lg["joints"]), times=lg["times"], q=lg["q"], q_ref=lg["q_ref"],
                            events=np.asarray(json.dumps(events)))
    return path


def write_video(body: SimBody, path: str | Path, *, fps: int = 25, size: tuple[int, int] = (360, 480)) -> Path:
    """The recorded motion through the verifier's renderer (offscreen), at ``fps``."""
    from laban.backends.trajectory import Trajectory
    from laban.backends.playback import SimResult
    from laban.backends.verify.render import render_frames, write_video as _write

    lg = body.log()
    T, Q, R = lg["times"], lg["q"], lg["q_ref"]
    if len(T) < 2:
        T, Q, R = np.array([0.0, 1.0 / fps]), np.repeat(Q[:1], 2, 0), np.repeat(R[:1], 2, 0)
    tr = Trajectory(robot=body.robot.name, gesture="naoqi-sim", joints=list(lg["joints"]), times=T.tolist(),
                    positions=R.tolist(), velocities=np.zeros_like(R).tolist(), rate=1.0 / (T[1] - T[0]))
    zeros = np.zeros_like(Q)
    sim = SimResult(T, R, zeros, Q, zeros, zeros, 0.0)
    h, w = size
    frames = render_frames(body.sm, tr, sim, list(np.arange(0.0, float(T[-1]), 1.0 / fps)), width=w, height=h)
    return _write(frames, path, fps)
