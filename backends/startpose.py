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
motion itself, as the verifier will: the start is tolerated, and when the gesture
compiled that way leaves a contact unfreed (ROB-W005, ROB-W007) while its start pose
touches beyond the rest pose (:func:`may_retry`), the compile is *simulated* by the
verifier's playback on the verifier's model (:mod:`~laban.backends.playback`) and its
contacts counted as ``laban verify`` counts them (VER-E105: deeper than CONTACT_TOL beyond
the rest pose's contact raised to the reference's first sample, every COLLISION_DT:
:func:`~laban.backends.contact.beyond_baseline`, the verifier's own code). Only when the
verifier would fail it for contact is it compiled again with the start checked, and the
checked compile is judged the same way (:func:`outcome`).

The compile whose simulation the verifier fails for fewer body pairs is kept; then the one
with fewer moves whose *commanded* motion sweeps past that baseline by more than SWEEP_TOL
(:func:`commanded_sweeps`), then fewer unfreed contacts of any depth, then the shallower;
a tie keeps the tolerated one. The commanded motion alone misjudged both ways: a sweep 9.6
mm past the start that the tracking took to 10.5 (TIAGo Pro `drink4`) passed a threshold
at CONTACT_TOL, and at 1 mm past DEPTH_TOL a commanded 5-10 mm sweep that the simulation
keeps under CONTACT_TOL retried PR2's `quit` and kept a checked compile the verifier then
failed (a return to its freed `place low` 11 mm through `base_link`) over a tolerated one
it passes. The decision is the compiler's; the verifier judges the trajectory that comes
out by the same simulation and the same contact measure, so the two agree on what
collides.

``[collision] start = "tolerated"`` / ``"checked"`` fix one reading for every gesture.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Sequence

import numpy as np

from laban.backends.contact import (COLLISION_DT, CONTACT_TOL, DEPTH_TOL, beyond_baseline, contact_model_for,
                                    excess)
from laban.backends.robots import Robot
from laban.lang.errors import Diagnostic

__all__ = ["UNFREED_CODES", "SWEEP_TOL", "Outcome", "start_touches", "unfreed", "simulated_contacts",
           "commanded_sweeps", "outcome", "may_retry", "prefer_checked"]

SWEEP_TOL = DEPTH_TOL + 0.001
"""[m] beyond the verifier's baseline on the commanded motion: a sweep the start pose rule
counts when the simulations of the two compiles tie. The compiler's tolerance plus a
graze (1 mm): G1's 0.2-0.5 mm grazes stay below it."""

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


class Outcome(NamedTuple):
    """How one compile fares, compared in this order (fewer is better): the body pairs the
    verifier fails on its simulation (:func:`simulated_contacts`), the moves whose commanded
    motion sweeps past the baseline (:func:`commanded_sweeps`), the unfreed contacts and
    their total depth [m] (:func:`unfreed`)."""

    contacts: int
    sweeps: int
    unfreed: int
    depth: float


def simulated_contacts(robot: Robot, times: Any, positions: Any, velocities: Any) -> int:
    """The body pairs ``laban verify`` fails for self-collision (VER-E105) on a sampled
    trajectory (the robot's output joints, one row per sample of ``times``): played by
    the verifier's controller on the verifier's model, its contacts deeper than
    CONTACT_TOL beyond the rest pose's contact raised to the reference's first sample's,
    every COLLISION_DT (the verifier's check_collisions, by the same code)."""
    from laban.backends.playback import simulate
    from laban.backends.simmodel import sim_model_for
    from laban.backends.trajectory import Trajectory

    T = np.asarray(times, float)
    if len(T) < 2:
        return 0
    sm = sim_model_for(robot)
    traj = Trajectory(robot=robot.name, gesture="", joints=list(robot.joints), times=T.tolist(),
                      positions=np.asarray(positions, float).tolist(), velocities=np.asarray(velocities, float).tolist())
    sim = simulate(sm, traj)
    cm = contact_model_for(robot, sm.joints)
    if not cm.active:
        return 0
    step = max(1, int(round(COLLISION_DT / sm.timestep)))
    return len(beyond_baseline(cm.contacts, sim.q[::step], cm.base(sim.q_ref[0]), CONTACT_TOL))


def outcome(robot: Robot, times: Any, positions: Any, velocities: Any, keyframe_times: Sequence[float],
            diags: Sequence[Diagnostic]) -> Outcome:
    """The :class:`Outcome` of one compile (its sampled trajectory and its diagnostics)."""
    n, depth = unfreed(diags)
    return Outcome(simulated_contacts(robot, times, positions, velocities),
                   commanded_sweeps(robot, times, positions, keyframe_times) if n else 0, n, depth)


def may_retry(robot: Robot, kin: Any, q_start: Any, diags: Sequence[Diagnostic]) -> bool:
    """Under ``auto``: the tolerated compile left a contact unfreed (``diags``) and its
    start pose ``q_start`` touches beyond the rest pose: checking the start may help, so
    the compile is judged (:func:`outcome`; compiled again checked when its simulation
    fails for contact). Otherwise every move is within DEPTH_TOL of its key poses, which
    are free of what the start does not already have."""
    return unfreed(diags)[0] > 0 and start_touches(robot, kin, q_start)


def prefer_checked(tolerated: Outcome | tuple, checked: Outcome | tuple) -> bool:
    """The checked compile fares better (:class:`Outcome`'s order); a tie keeps the
    tolerated compile."""
    return tuple(checked) < tuple(tolerated)
