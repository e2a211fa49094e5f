"""The start pose rule: whether a gesture's start pose keeps its contact or is freed of it.

A gesture starts where its first symbols put the body (mostly `place low`: the arms
hanging), and the IK does not know the body around the arm. Two readings of a start pose
that touches the body beyond the rest pose:

- *tolerated*: the contact is the shapes' (a hanging hand inside a thigh's convex hull,
  13-52 mm on the bundled mesh robots): it becomes the gesture's baseline, only deeper
  contact counts later, in the compiler and in ``laban verify`` alike;
- *checked*: the contact is the pose's (TIAGo Pro's `place low` put an elbow 101 mm into
  its base): the start pose is freed like every key pose, judged against the rest pose
  (which ``robots init`` chose free, with clearance), and the later poses against it.

Neither is right for every robot, nor for every gesture of one robot: tolerating a deep
start makes the moves out of it sweep the next link (TIAGo Pro, 48 of 92 gestures), and
freeing every start tilts starts that were only the hulls' and makes the later returns to
them tilt and sweep too (TIAGo, 84 -> 38 of 92). The rule ``auto`` (the default) asks the
motion itself: the start is tolerated, and when the gesture compiled that way leaves a
contact unfreed (ROB-W005, ROB-W007) and its commanded motion sweeps through the body
past the verifier's own baseline by more than the compiler's tolerance and a graze
(:func:`commanded_sweeps`, SWEEP_TOL) while its start pose touches beyond the rest pose,
it is compiled again with the start checked.

The sweeps are measured on the sampled trajectory against the verifier's baseline (the
rest pose's contact raised to the first sample's), not read off ROB-W007's depth: the
path check judges a move against its own two key poses as well, so a move *back to* a
start deep in the body (TIAGo Pro `interesting`: `place high` -> `place low`, the end
pose 1.5 mm deeper in a wheel than the start) is measured from the end pose's depth,
and a sweep 11 mm past the start's depth (the verifier's `path`) read as 5 mm.

The compile that leaves fewer such sweeps is kept (then fewer unfreed contacts of any
depth, ROB-W005 key poses included, then the shallower); a tie keeps the tolerated one. A
graze (SWEEP_TOL: 1 mm past DEPTH_TOL) is no reason to tilt a start off its symbols (G1's
0.2-0.5 mm would have tilted four). The decision is the compiler's; the verifier judges
the trajectory that comes out against the same baseline (the rest pose's contact raised to the trajectory's
first sample's: backends/contact.py), so the two still agree on what collides.

``[collision] start = "tolerated"`` / ``"checked"`` fix one reading for every gesture.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from laban.backends.contact import DEPTH_TOL, contact_model_for, excess
from laban.backends.robots import Robot
from laban.lang.errors import Diagnostic

__all__ = ["UNFREED_CODES", "SWEEP_TOL", "start_touches", "unfreed", "commanded_sweeps", "outcome",
           "retry_checked", "prefer_checked"]

SWEEP_TOL = DEPTH_TOL + 0.001
"""[m] beyond the verifier's baseline on the commanded motion: a sweep the start pose rule
counts. The compiler's tolerance plus a graze (1 mm): the tracking may add up to
TRACKING_MARGIN (6 mm) to a commanded sweep, and on TIAGo Pro it added 1 mm to one 9.6 mm
past the start (`drink4`: 10.5 mm simulated, the verifier's `path`), so counting only what
is beyond CONTACT_TOL as commanded let it through; G1's 0.2-0.5 mm grazes stay below it."""

UNFREED_CODES = ("ROB-W005", "ROB-W007")
"""The diagnostics of a contact the compiler could not free: a key pose that touches, a
move that sweeps through the body (or passes a pose it cannot hold) even staged."""


def start_touches(robot: Robot, kin: Any, q_start: Any) -> bool:
    """The start pose ``q_start`` (compiler order) penetrates a pair deeper than the rest
    pose does, by more than DEPTH_TOL: only then can checking it change it."""
    cm = contact_model_for(robot, kin.joint_names)
    return cm.active and bool(cm.beyond(q_start, dict(cm.rest_depth), DEPTH_TOL))


def unfreed(diags: Sequence[Diagnostic]) -> tuple[int, float]:
    """(number of unfreed contacts, their total depth [m] where reported) of a compile."""
    found = [d for d in diags if d.code in UNFREED_CODES]
    return len(found), sum(float((d.extra or {}).get("depth_m", 0.0)) for d in found)


def commanded_sweeps(robot: Robot, times: Any, positions: Any, keyframe_times: Sequence[float]) -> int:
    """The moves (spans between consecutive key frames) of a sampled trajectory
    (``positions``: the robot's output joints, one row per sample of ``times``) whose
    commanded motion puts a pair deeper than the verifier's baseline (the rest pose's
    contact raised to the first sample's) plus SWEEP_TOL, where neither key frame at the
    span's ends has that pair so deep (that is the pose's contact, ROB-W005, not the
    path's): what ``laban verify`` fails as `path` once the tracking adds its millimetres."""
    cm = contact_model_for(robot, robot.joints)
    Q = np.asarray(positions, float)
    T = np.asarray(times, float)
    if not cm.active or not len(Q):
        return 0
    base = cm.base(Q[0])
    edges = sorted({0.0, *map(float, keyframe_times), float(T[-1])})

    def deep(q: np.ndarray) -> set:
        return {p for p, dc in cm.contacts(q, SWEEP_TOL) if excess(dc, p, base, SWEEP_TOL) > 0}

    def at(t: float) -> np.ndarray:
        return Q[int(np.argmin(np.abs(T - t)))]

    n = 0
    for t0, t1 in zip(edges, edges[1:]):
        rows = np.nonzero((T > t0 + 1e-9) & (T < t1 - 1e-9))[0]
        if not len(rows):
            continue
        ends = deep(at(t0)) | deep(at(t1))
        if any(deep(Q[k]) - ends for k in rows):
            n += 1
    return n


def outcome(robot: Robot, times: Any, positions: Any, keyframe_times: Sequence[float],
            diags: Sequence[Diagnostic]) -> tuple[int, int, float]:
    """(sweeps the verifier fails on the commanded motion, unfreed contacts, their depth)
    of one compile; the sweeps are measured only when the compiler left a contact unfreed
    (otherwise every move is within DEPTH_TOL of its key poses, which are free)."""
    n, depth = unfreed(diags)
    return (commanded_sweeps(robot, times, positions, keyframe_times) if n else 0), n, depth


def retry_checked(robot: Robot, kin: Any, q_start: Any, tolerated: tuple[int, int, float]) -> bool:
    """Under ``auto``: the tolerated compile (its :func:`outcome`) left a sweep the
    verifier fails and its start pose touches beyond the rest pose: compile it again,
    checked."""
    return tolerated[0] > 0 and start_touches(robot, kin, q_start)


def prefer_checked(tolerated: tuple[int, int, float], checked: tuple[int, int, float]) -> bool:
    """The checked compile (its :func:`outcome`) leaves fewer sweeps the verifier fails,
    then fewer unfreed contacts, then shallower ones; a tie keeps the tolerated compile."""
    return tuple(checked) < tuple(tolerated)
