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
move sweeping through the body deeper than the verifier allows even on the commanded
motion (ROB-W007 more than TRACKING_MARGIN beyond DEPTH_TOL: beyond CONTACT_TOL, a
verify failure however well the arm tracks) while its start pose touches beyond the rest
pose, it is compiled again with the start checked. The compile that leaves fewer such
sweeps is kept (then fewer unfreed contacts of any depth, ROB-W005 key poses included,
then the shallower); a tie keeps the tolerated one. A sweep within the tracking margin is
no reason to tilt a start off its symbols (G1's 0.2-0.5 mm would have tilted four). The decision is the compiler's; the verifier judges the trajectory that
comes out against the same baseline (the rest pose's contact raised to the trajectory's
first sample's: backends/contact.py), so the two still agree on what collides.

``[collision] start = "tolerated"`` / ``"checked"`` fix one reading for every gesture.
"""

from __future__ import annotations

from typing import Any, Sequence

from laban.backends.contact import DEPTH_TOL, TRACKING_MARGIN, contact_model_for
from laban.backends.robots import Robot
from laban.lang.errors import Diagnostic

__all__ = ["UNFREED_CODES", "start_touches", "unfreed", "verify_visible", "retry_checked", "prefer_checked"]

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


def verify_visible(diags: Sequence[Diagnostic]) -> int:
    """The moves left sweeping deeper than CONTACT_TOL beyond the baseline on the commanded
    motion (ROB-W007's ``depth_m`` is beyond DEPTH_TOL): the verifier fails them whatever
    the tracking adds."""
    return sum(1 for d in diags if d.code == "ROB-W007" and float((d.extra or {}).get("depth_m", 0.0)) > TRACKING_MARGIN)


def retry_checked(robot: Robot, kin: Any, q_start: Any, diags: Sequence[Diagnostic]) -> bool:
    """Under ``auto``: the tolerated compile (its diagnostics ``diags``) left a sweep the
    verifier fails and its start pose touches beyond the rest pose: compile it again,
    checked."""
    return verify_visible(diags) > 0 and start_touches(robot, kin, q_start)


def prefer_checked(tolerated: Sequence[Diagnostic], checked: Sequence[Diagnostic]) -> bool:
    """The checked compile leaves fewer sweeps the verifier fails, then fewer unfreed
    contacts, then shallower ones; a tie keeps the tolerated compile."""
    return (verify_visible(checked), *unfreed(checked)) < (verify_visible(tolerated), *unfreed(tolerated))
