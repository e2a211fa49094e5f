"""The one contact model: self-collision queries on a robot's MuJoCo model.

The compiler's key-pose check (keyposes.py, ROB-W005 in compile.py), its path check
(paths.py) and the verifier (verify/checks.py, verify/reasons.py) all ask the same
question of the same shapes: which body pairs penetrate in a configuration, and by how
much beyond what they already have at rest or at the gesture's start (the *baseline*:
the shapes are approximations, and a contact the robot starts in is the robot's, not the
gesture's). This module answers it once:

- :class:`ContactModel`: the collision model of a robot (the :mod:`~laban.backends.simmodel`
  MuJoCo model, contacts enabled on a private copy), queried in any joint order;
- :func:`contact_model_for`: cached per robot, joint order and thread;
- :func:`excess`: the contact-beyond-baseline rule, ``depth - tol - baseline(pair)``;
- :func:`body_joints`: the joints that move a body (its ancestors' joints).

``mujoco`` is imported lazily: importing this module is cheap.
"""

from __future__ import annotations

import copy
import threading
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from laban.backends.robots import Robot

__all__ = ["ContactModel", "contact_model_for", "penetrations", "excess", "raise_baseline", "beyond_baseline",
           "body_joints", "DEPTH_TOL", "CONTACT_TOL", "TRACKING_MARGIN", "COLLISION_DT", "Pair", "Contact"]

# The tolerances, owned here and nowhere else. A contact is a penetration deeper than its
# pair's baseline plus CONTACT_TOL on the motion the verifier simulates (VER-E105; the
# shapes approximate the links to about a centimetre). The compiler judges its commanded
# motion (the seed table's solutions, each key pose, the sampled moves between them) by
# the same shapes and the same baseline with DEPTH_TOL: CONTACT_TOL less TRACKING_MARGIN,
# what the simulated arm may stray from the commanded one (measured: under 1 deg RMS on
# every bundled robot, a few mm at the hand), so a motion the compiler passes is not a
# contact for the verifier.
CONTACT_TOL = 0.01  # [m] penetration beyond the baseline that the verifier reports (VER-E105)
DEPTH_TOL = 0.004  # [m] penetration the compiler tolerates
TRACKING_MARGIN = CONTACT_TOL - DEPTH_TOL  # [m] simulated vs commanded links (6 mm)
COLLISION_DT = 0.01  # [s] between the verifier's contact queries on the simulated motion

Pair = tuple[str, str]  # two body names, sorted
Contact = tuple[Pair, float]  # (body pair, penetration depth [m])


def excess(depth: float, pair: Pair, base: dict, tol: float) -> float:
    """Penetration [m] of a contact beyond ``tol`` and the pair's baseline (< 0: none)."""
    return depth - tol - base.get(pair, 0.0)


def raise_baseline(base: dict, contacts: Iterable[Contact]) -> dict:
    """``base`` raised, per pair, to the depths of ``contacts`` (in place; returned)."""
    for pair, dc in contacts:
        base[pair] = max(base.get(pair, 0.0), dc)
    return base


def beyond_baseline(query: Callable[[np.ndarray, float], list[Contact]], Q: Iterable[np.ndarray], base: dict,
                    tol: float) -> dict[Pair, tuple[int, float, float]]:
    """Per body pair that penetrates deeper than ``tol`` beyond its ``base`` depth in some
    configuration of ``Q``: (index of the first such configuration, its depth there, the
    worst depth [m] of those). ``query(q, min_depth)``: the contacts of ``q`` deeper than
    ``min_depth``. The verifier's self-collision check (VER-E105) on the simulated motion,
    and the start pose rule's judgement of a compile by that same simulation."""
    out: dict[Pair, tuple[int, float, float]] = {}
    for k, q in enumerate(Q):
        for pair, dc in query(q, tol):
            if excess(dc, pair, base, tol) <= 0:
                continue  # touching at rest / at the start already: only deeper contact counts
            hit = out.get(pair)
            out[pair] = (k, dc, dc) if hit is None else (hit[0], hit[1], max(hit[2], dc))
    return out


def body_joints(m: Any, body: int) -> list[str]:
    """Names of the joints of MuJoCo body ``body`` and of its ancestors, nearest first."""
    out = []
    b = body
    while b > 0:
        for k in range(m.body_jntnum[b]):
            out.append(m.joint(m.body_jntadr[b] + k).name)
        b = m.body_parentid[b]
    return out


def penetrations(m: Any, d: Any, qpos_adr: np.ndarray, geom_body: Sequence[str], qpos: np.ndarray,
                 min_depth: float = 0.0, mj: Any = None) -> list[Contact]:
    """The contacts deeper than ``min_depth`` [m] of MuJoCo model ``m`` (contacts
    enabled; ``d`` its scratch data) with the driven joints at ``qpos`` (at ``qpos_adr``);
    ``geom_body``: the body name of each geom. The verifier queries its own model here."""
    if mj is None:
        import mujoco as mj
    d.qpos[qpos_adr] = qpos
    mj.mj_kinematics(m, d)
    mj.mj_collision(m, d)
    n = d.ncon
    if not n:
        return []
    con = d.contact  # one view (building it costs about as much as the collision query itself)
    depth = -con.dist[:n]  # struct-of-arrays views: no Python object per contact
    geoms = con.geom[:n]
    out = []
    for c in np.nonzero(depth > min_depth)[0]:
        b1, b2 = geom_body[geoms[c, 0]], geom_body[geoms[c, 1]]
        out.append(((b1, b2) if b1 <= b2 else (b2, b1), float(depth[c])))
    return out


class ContactModel:
    """Contacts of a robot's collision shapes, with configurations given in the joint order
    ``joint_names`` (the compiler's kinematic order, or the trajectory's).

    ``sm``: the :class:`~laban.backends.simmodel.SimModel` to query (default: the cached
    one of ``robot``). ``rest_depth``: the pairs touching at the rest pose;
    ``body_groups``: per body, the robot groups whose joints move it; ``active``: the
    model has more than one shape."""

    def __init__(self, robot: Robot, joint_names: Sequence[str], sm: Any = None):
        from laban.backends.simmodel import select_gl, sim_model_for

        select_gl()  # MUJOCO_GL is fixed when mujoco is imported: keep offscreen rendering possible later
        import mujoco

        self._mj = mujoco
        sm = sm if sm is not None else sim_model_for(robot)
        m = copy.copy(sm.model)  # our own copy: contacts enabled, the verifier's left as is
        m.opt.disableflags = int(m.opt.disableflags) & ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        self.m, self.d = m, mujoco.MjData(m)
        index = {j: k for k, j in enumerate(joint_names)}
        self.qpos_adr = np.asarray(sm.qpos_adr)
        self.q_idx = np.array([index[j] for j in sm.joints])
        self.geom_body = list(sm.geom_body)
        self.rest_depth = dict(sm.rest_depth)
        self.active = m.ngeom > 1
        # contacts() sets every driven qpos entry at once: when the driven joints are all of
        # qpos (the usual case), one gather in qpos order into the data's own array (a
        # view kept: MjData's arrays do not move) instead of a gather and a scatter
        adr = [int(a) for a in self.qpos_adr]
        self._qpos = self.d.qpos
        self._gather: "np.ndarray | slice | None" = None
        if sorted(adr) == list(range(m.nq)):
            perm = np.empty(m.nq, int)
            perm[adr] = self.q_idx
            # qpos in a run of the configuration's columns (Pepper: all of them, in order):
            # a slice, a view, instead of a gather (the same floats)
            run = bool(np.array_equal(perm, np.arange(perm[0], perm[0] + m.nq))) if m.nq else False
            self._gather = slice(int(perm[0]), int(perm[0]) + m.nq) if run else perm
        gj = {g: set(js) for g, js in robot.groups.items()}
        self.body_groups: dict[str, set[str]] = {}
        for b in range(m.nbody):
            anc = set(body_joints(m, b))
            self.body_groups[m.body(b).name] = {g for g, js in gj.items() if js & anc}

    def contacts(self, q: np.ndarray, min_depth: float = 0.0) -> list[Contact]:
        """Every contact penetrating deeper than ``min_depth`` [m] in configuration ``q``
        (one entry per contact: a pair may appear more than once)."""
        if self._gather is None:
            return penetrations(self.m, self.d, self.qpos_adr, self.geom_body, q[self.q_idx], min_depth, self._mj)
        # = penetrations(...), with the configuration set in one step (the compiler's inner loop)
        m, d, mj = self.m, self.d, self._mj
        self._qpos[:] = q[self._gather]
        mj.mj_kinematics(m, d)
        mj.mj_collision(m, d)
        n = d.ncon
        if not n:
            return []
        con = d.contact
        gb = self.geom_body
        out = []
        # Python floats and ints of the n contacts at once (numpy's per-element indexing
        # was most of this loop); -dist is the same float as numpy's negation
        for dist, (g1, g2) in zip(con.dist[:n].tolist(), con.geom[:n].tolist()):
            depth = -dist
            if depth > min_depth:
                b1, b2 = gb[g1], gb[g2]
                out.append(((b1, b2) if b1 <= b2 else (b2, b1), depth))
        return out

    def pair_depths(self, q: np.ndarray) -> dict[Pair, float]:
        """The deepest penetration [m] of every touching body pair in ``q``."""
        return raise_baseline({}, self.contacts(q))

    def base(self, q_start: np.ndarray) -> dict[Pair, float]:
        """The baseline of a gesture starting at ``q_start``: the rest pose's contacts
        raised to the start pose's (only deeper contact counts)."""
        return raise_baseline(dict(self.rest_depth), self.contacts(q_start))

    def moves_with(self, pair: Pair, group: str | None) -> bool:
        """A body of ``pair`` is moved by ``group``'s joints (any pair when None)."""
        return group is None or group in self.body_groups.get(pair[0], ()) or group in self.body_groups.get(pair[1], ())

    def beyond(self, q: np.ndarray, base: dict, tol: float = DEPTH_TOL, group: str | None = None) -> list[tuple[Pair, float]]:
        """(pair, excess) of the contacts of ``q`` deeper than ``tol`` beyond ``base``,
        restricted to pairs ``group`` moves."""
        out = []
        for pair, dc in self.contacts(q):
            e = excess(dc, pair, base, tol)
            if e > 0 and self.moves_with(pair, group):
                out.append((pair, e))
        return out


_CACHE: dict[tuple[int, tuple[str, ...], int], tuple[Robot, "ContactModel"]] = {}
_LOCK = threading.Lock()


def contact_model_for(robot: Robot, joint_names: Sequence[str]) -> "ContactModel":
    """Cached per robot, joint order and thread (MjData is scratch space). Raises
    ROB-E013 (a located error) when MuJoCo rejects the robot's model."""
    key = (id(robot), tuple(joint_names), threading.get_ident())
    hit = _CACHE.get(key)
    if hit is None or hit[0] is not robot:
        with _LOCK:  # building the shared MuJoCo model is not re-entrant
            hit = (robot, ContactModel(robot, joint_names))
        _CACHE[key] = hit
    return hit[1]
