"""A cheap conservative pre-test of the exact self-collision query (issue 17).

:class:`Bounds` is built once per :class:`~laban.backends.contact.ContactModel` (that is,
per robot, joint order and thread) from the MuJoCo model itself:

- one *bounding capsule* per collision geom, in its body's frame, that encloses the geom
  exactly (a sphere is its own capsule, a capsule too; a cylinder is enclosed by the
  capsule of its axis and radius; a box by the capsule of its longest axis, radius the
  half-diagonal of the other two; an ellipsoid by the sphere of its largest semi-axis; a
  mesh, which MuJoCo collides as the convex hull of its vertices, by a capsule around its
  principal axis enclosing every vertex, checked vertex by vertex when it is built);
- the geom pairs MuJoCo can report a contact for: those its collision filter lets
  through (``contype``/``conaffinity``, not the same welded body, not a welded parent and
  child unless ``filterparent`` is disabled, not an excluded body pair); explicit
  ``<pair>`` elements, a joint other than a hinge at its body's origin, or two joints in
  one body switch the pre-test off (none of the bundled robots has any);
- a forward kinematics of the bodies that a move's varying joints move, vectorised over
  its rows (numpy, all configurations at once; the others keep MuJoCo's frames of the
  first row), the same arithmetic as ``mj_kinematics`` to rounding.

:meth:`Bounds.clear` tells, per configuration, whether every pair that could count (a
body of it moved by the group) has its two capsules apart (segment distance above the
sum of the radii): then the two geoms are apart, the exact query could only report a
contact of rounding size for them (MuJoCo's colliders are exact to ~1e-9 m), and a
contact counts for :meth:`~laban.backends.paths.PathChecker.excess` only when it is
deeper than DEPTH_TOL (4 mm) beyond a baseline that is not negative. That is the proof
that skipping the exact query on such a row leaves ``excess`` unchanged (tests/
test_backends_bounds.py checks it on random configurations of the bundled robots).

``mujoco`` is not imported here: the model is the caller's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["Bounds", "bounds_for_model", "capsule_of_geom", "MIN_ROWS"]

SAFETY = 1e-5  # [m] capsules closer than this count as touching (rounding of the distance, ~1e-9 m)
MIN_ROWS = 4  # fewer configurations: the batched pre-test costs more than the exact queries it saves
_SPHERE, _CAPSULE, _ELLIPSOID, _CYLINDER, _BOX, _MESH = 2, 3, 4, 5, 6, 7  # mjtGeom
_HINGE = 3  # mjtJoint
_DSBL_FILTERPARENT = 1 << 10  # mjtDisableBit


def _quat_mat(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of the unit quaternion (w, x, y, z) ``q`` (normalised first)."""
    w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _mesh_capsule(v: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """A capsule (two segment ends, radius) enclosing the points ``v`` (n x 3): around
    their principal axis, the segment shortened as far as every point stays inside."""
    c = v.mean(axis=0)
    axis = np.linalg.svd(v - c, full_matrices=False)[2][0] if len(v) > 1 else np.array([0.0, 0.0, 1.0])
    t = (v - c) @ axis
    perp2 = np.maximum(np.sum((v - c) ** 2, axis=1) - t * t, 0.0)
    r = float(np.sqrt(perp2.max()))
    slack = np.sqrt(np.maximum(r * r - perp2, 0.0))
    t0, t1 = float(np.min(t + slack)), float(np.max(t - slack))
    if t0 > t1:  # short and wide: one sphere about the middle
        t0 = t1 = 0.5 * (float(t.min()) + float(t.max()))
    a, b = c + t0 * axis, c + t1 * axis
    r = max(r, float(np.max(_point_segment(v, a, b))))  # every vertex inside, whatever the rounding above
    return a, b, r


def _point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances of the points ``p`` (n x 3) to the segment ``a``-``b``."""
    d = b - a
    dd = float(d @ d)
    s = np.clip((p - a) @ d / dd, 0.0, 1.0) if dd > 0 else np.zeros(len(p))
    return np.linalg.norm(p - a - s[:, None] * d, axis=1)


def capsule_of_geom(m: Any, g: int) -> tuple[np.ndarray, np.ndarray, float] | None:
    """(segment end, segment end, radius) of a capsule enclosing geom ``g`` of MuJoCo model
    ``m``, in the geom's own frame; None for a shape without one (a plane, a height field)."""
    t, s = int(m.geom_type[g]), np.asarray(m.geom_size[g], float)
    z = np.zeros(3)
    if t == _SPHERE:
        return z, z.copy(), float(s[0])
    if t in (_CAPSULE, _CYLINDER):
        return np.array([0.0, 0.0, -s[1]]), np.array([0.0, 0.0, s[1]]), float(s[0])
    if t == _ELLIPSOID:
        return z, z.copy(), float(s.max())
    if t == _BOX:
        k = int(np.argmax(s))
        a = np.zeros(3)
        a[k] = s[k]
        return -a, a, float(np.hypot(*np.delete(s, k)))
    if t == _MESH:
        mid = int(m.geom_dataid[g])
        adr, n = int(m.mesh_vertadr[mid]), int(m.mesh_vertnum[mid])
        return _mesh_capsule(np.asarray(m.mesh_vert[adr:adr + n], float))
    return None


def _candidate_pairs(m: Any) -> list[tuple[int, int]]:
    """The geom pairs MuJoCo's collision filter lets through (see the module docstring)."""
    weld, parent = np.asarray(m.body_weldid), np.asarray(m.body_parentid)
    excluded = {int(s) for s in np.asarray(m.exclude_signature)}
    filterparent = not (int(m.opt.disableflags) & _DSBL_FILTERPARENT)
    out = []
    for g1 in range(m.ngeom):
        for g2 in range(g1 + 1, m.ngeom):
            if not (m.geom_contype[g1] & m.geom_conaffinity[g2] or m.geom_contype[g2] & m.geom_conaffinity[g1]):
                continue
            b1, b2 = sorted((int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])))
            w1, w2 = int(weld[b1]), int(weld[b2])
            if w1 == w2 or ((b1 << 16) + b2) in excluded:
                continue
            if filterparent and w1 and w2 and (w1 == weld[parent[w2]] or w2 == weld[parent[w1]]):
                continue
            out.append((g1, g2))
    return out


class Bounds:
    """The pre-test of one MuJoCo model, configurations given in a caller's joint order
    (column ``cols[j]`` of a row is the angle of MuJoCo hinge ``j``; None: not driven).

    ``geom_body``: the body name of each geom; ``body_groups``: per body name, the groups
    whose joints move it (:attr:`ContactModel.body_groups`); ``caps``: the bounding
    capsule of each geom in its own frame (:func:`capsule_of_geom`).

    Bodies without a driven hinge are merged into their *carrier* (the nearest ancestor
    with one, or the world): the geoms' capsule points are kept in their carrier's frame,
    and each hinge body's frame before its rotation, ``[B, B K, B K^2, p]`` (3 x 10: its
    rotation and position in its parent carrier's frame, K the cross-product matrix of
    the hinge's unit axis), so that a move's kinematics is one matrix product and
    Rodrigues' formula per hinge its varying joints turn."""

    def __init__(self, m: Any, cols: list[int | None], geom_body: list[str], body_groups: dict[str, set[str]],
                 caps: list[tuple[np.ndarray, np.ndarray, float]]):
        parent = [int(p) for p in m.body_parentid]
        hinge_of = {int(m.jnt_bodyid[j]): j for j in range(m.njnt) if cols[j] is not None}
        carrier = [0] * m.nbody
        rel = [(np.eye(3), np.zeros(3))] * m.nbody  # each body's frame in its carrier's
        self.local: dict[int, np.ndarray] = {}
        self.hinge: dict[int, tuple[int, float]] = {}
        for b in range(1, m.nbody):  # MuJoCo numbers parents first
            rp, pp = rel[parent[b]]
            rb, pb = rp @ _quat_mat(m.body_quat[b]), rp @ np.asarray(m.body_pos[b], float) + pp
            if b not in hinge_of:
                carrier[b], rel[b] = carrier[parent[b]], (rb, pb)
                continue
            j = hinge_of[b]
            a = np.asarray(m.jnt_axis[j], float) / np.linalg.norm(m.jnt_axis[j])
            k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
            self.local[b] = np.ascontiguousarray(np.hstack([rb, rb @ k, rb @ k @ k, pb[:, None]]))
            self.hinge[b] = (int(cols[j]), float(m.qpos0[m.jnt_qposadr[j]]))
            carrier[b] = b
        self.carrier = carrier
        self.parent_carrier = {b: carrier[parent[b]] for b in self.hinge}
        gbody = np.asarray(m.geom_bodyid, int)
        order = sorted(range(m.ngeom), key=lambda g: carrier[gbody[g]])  # each carrier's points together
        self.column = np.empty(m.ngeom, int)  # geom -> its first point column (ends 0, 1; middle 2)
        pts, self.point_carrier, self.slices = [], [], {}
        for i, g in enumerate(order):
            c = carrier[gbody[g]]
            rc, pc = rel[gbody[g]]
            rg = rc @ _quat_mat(m.geom_quat[g])
            a, b, _ = caps[g]
            pts += [rg @ x + rc @ np.asarray(m.geom_pos[g], float) + pc for x in (a, b, 0.5 * (a + b))]
            self.point_carrier += [c] * 3
            self.column[g] = 3 * i
            lo, _hi = self.slices.get(c, (3 * i, 0))
            self.slices[c] = (lo, 3 * i + 3)
        self.points = np.array(pts).T  # 3 x points, in the carriers' frames
        self.point_carrier = np.array(self.point_carrier, int)
        self.radius = np.array([c[2] for c in caps])
        self.half = 0.5 * np.array([np.linalg.norm(b - a) for a, b, _ in caps])
        below: dict[int, set[int]] = {}  # the hinge bodies each column moves: its own and every one below
        for b in range(m.nbody - 1, 0, -1):
            if b in self.hinge:
                below.setdefault(b, set()).add(b)
            below.setdefault(parent[b], set()).update(below.get(b, ()))
        self.moved_by = {h[0]: below[b] for b, h in self.hinge.items()}
        self.pairs = np.array(_candidate_pairs(m), int).reshape(-1, 2)
        self._geom_body = geom_body
        self._body_groups = body_groups
        self._by_group: dict[str | None, tuple] = {}
        self._plans: dict[tuple[int, ...], tuple] = {}

    def pairs_for(self, group: str | None) -> np.ndarray:
        """Rows of :attr:`pairs` (geom index pairs) that count for ``group``: a body of the
        pair is moved by the group's joints (every pair for None), as in
        :meth:`ContactModel.moves_with`."""
        return self._group(group)[0]

    def _group(self, group: str | None) -> tuple:
        """(pairs, their middles' columns, reach: radii + SAFETY, the squared reach of their
        bounding spheres, whether both are spheres) for ``group``."""
        hit = self._by_group.get(group)
        if hit is None:
            gb, bg = self._geom_body, self._body_groups
            keep = [k for k, (g1, g2) in enumerate(self.pairs)
                    if group is None or group in bg.get(gb[g1], ()) or group in bg.get(gb[g2], ())]
            p = self.pairs[keep]
            g1, g2 = p[:, 0], p[:, 1]
            reach = self.radius[g1] + self.radius[g2] + SAFETY
            hit = self._by_group[group] = (p, self.column[g1] + 2, self.column[g2] + 2, reach,
                                           (reach + self.half[g1] + self.half[g2]) ** 2,
                                           (self.half[g1] == 0) & (self.half[g2] == 0))
        return hit

    def _plan(self, varying: tuple[int, ...]) -> tuple:
        """(the hinge bodies the varying columns move, parents first; their columns; their
        qpos0), cached per set of varying columns."""
        hit = self._plans.get(varying)
        if hit is None:
            bodies = sorted(set().union(*(self.moved_by.get(c, ()) for c in varying)))
            hit = self._plans[varying] = (bodies, np.array([self.hinge[b][0] for b in bodies], int),
                                          np.array([self.hinge[b][1] for b in bodies]))
        return hit

    def points_world(self, Q: np.ndarray, xpos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
        """The capsule points (:attr:`points`) in the world for each row of ``Q``: (3 rows)
        x points, row 3 k + i the coordinate i of row k. ``xpos``, ``xmat``: the bodies'
        frames at ``Q[0]`` (MuJoCo's ``d.xpos``, ``d.xmat``): a carrier no varying column
        moves keeps them; the others follow ``mj_kinematics`` (each hinge at its body's
        origin: see :func:`bounds_for_model`), vectorised over the rows."""
        n = len(Q)
        rot0 = np.asarray(xmat).reshape(-1, 3, 3)
        pc = self.point_carrier
        out = np.empty((3 * n, self.points.shape[1]))
        out.reshape(n, 3, -1)[:] = np.einsum("pij,jp->ip", rot0[pc], self.points) + np.asarray(xpos)[pc].T
        varying = tuple(np.nonzero((Q != Q[0]).any(axis=0))[0].tolist())
        if not varying:
            return out
        bodies, cols, q0 = self._plan(varying)
        ang = Q[:, cols] - q0
        s, c = np.sin(ang), 1.0 - np.cos(ang)
        s3, c3 = np.repeat(s, 3, axis=0), np.repeat(c, 3, axis=0)
        frames: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # carrier -> (3n x 3 rotations, 3n x 1 positions)
        for k, b in enumerate(bodies):
            p, w = self.parent_carrier[b], self.local[b]
            if p in frames:  # R = R_p B (I + sin K + (1 - cos) K^2), x = x_p + R_p p
                rp, xp = frames[p]
                g = rp @ w
                x = xp + g[:, 9:]
                r = g[:, :3] + s3[:, k:k + 1] * g[:, 3:6] + c3[:, k:k + 1] * g[:, 6:9]
            else:  # the parent carrier keeps its frame at Q[0]
                a = rot0[p] @ w
                x = np.tile(xpos[p] + a[:, 9], n)[:, None]
                r = (a[:, :3] + s[:, k, None, None] * a[:, 3:6] + c[:, k, None, None] * a[:, 6:9]).reshape(3 * n, 3)
            frames[b] = (r, x)
            sl = self.slices.get(b)
            if sl is not None:
                out[:, sl[0]:sl[1]] = r @ self.points[:, sl[0]:sl[1]] + x
        return out

    def clear(self, Q: np.ndarray, group: str | None, xpos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
        """Per configuration of ``Q``: True when the capsules of every pair that counts for
        ``group`` are apart by more than SAFETY (so are the geoms: no contact beyond
        rounding for them). ``xpos``, ``xmat``: MuJoCo's body frames at ``Q[0]``."""
        pairs, m1, m2, reach, near2, spheres = self._group(group)
        out = np.ones(len(Q), bool)
        if not len(pairs):
            return out
        w = self.points_world(Q, xpos, xmat)
        d = w[:, m1] - w[:, m2]  # the capsules' middles: their bounding spheres first
        d *= d
        rows, cols = np.nonzero(d[0::3] + d[1::3] + d[2::3] <= near2)
        if not len(rows):
            return out
        exact = spheres[cols]  # two spheres: their bounding spheres are they
        out[rows[exact]] = False
        rows, cols = rows[~exact], cols[~exact]
        if len(rows):
            c1, c2, r3 = m1[cols], m2[cols], 3 * rows
            dist = _segment_distance(*(np.stack([w[r3 + i, cc] for i in range(3)]) for cc in (c1 - 2, c1 - 1, c2 - 2, c2 - 1)))
            out[rows[dist <= reach[cols]]] = False
        return out


def _segment_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Distances between the segments p1-q1 and p2-q2 (3 x m arrays of points): the
    closest points of two segments (Ericson, Real-Time Collision Detection 5.1.9),
    vectorised; a zero-length segment is a point."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f, c, b = (d1 * d1).sum(0), (d2 * d2).sum(0), (d2 * r).sum(0), (d1 * r).sum(0), (d1 * d2).sum(0)
    tiny = 1e-18
    a_ok, e_ok = a > tiny, e > tiny
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        # nearly parallel (sin^2 of the angle under 1e-12): as parallel, any start s is
        # right to within |segment| x 1e-6 (SAFETY covers it)
        s = np.where(a_ok & e_ok & (denom > 1e-12 * a * e), np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = np.where(e_ok, (b * s + f) / e, 0.0)
        s = np.where(t < 0.0, np.where(a_ok, np.clip(-c / a, 0.0, 1.0), 0.0), s)
        s = np.where(t > 1.0, np.where(a_ok, np.clip((b - c) / a, 0.0, 1.0), 0.0), s)
        t = np.clip(t, 0.0, 1.0)
        # a segment against a point: the point's projection (the branches above assume both have length)
        s = np.where(~e_ok & a_ok, np.clip(-c / a, 0.0, 1.0), s)
    g = p1 + d1 * s - p2 - d2 * t
    return np.sqrt((g * g).sum(0))


def bounds_for_model(m: Any, qpos_adr: np.ndarray, q_idx: np.ndarray, geom_body: list[str],
                     body_groups: dict[str, set[str]]) -> "Bounds | None":
    """The :class:`Bounds` of MuJoCo model ``m`` whose qpos entries ``qpos_adr`` take the
    configuration columns ``q_idx`` (:class:`ContactModel`'s); None when the pre-test
    cannot be proven for it (explicit contact pairs, a joint other than a hinge at its
    body's origin, two joints in one body, a geom without a bounding capsule)."""
    if m.npair or any(int(t) != _HINGE for t in m.jnt_type) or np.any(m.jnt_pos != 0) or \
            np.any(np.bincount(m.jnt_bodyid, minlength=m.nbody) > 1):
        return None
    caps = [capsule_of_geom(m, g) for g in range(m.ngeom)]
    if any(c is None for c in caps):
        return None
    col_of = {int(a): int(k) for a, k in zip(qpos_adr, q_idx)}
    cols = [col_of.get(int(m.jnt_qposadr[j])) for j in range(m.njnt)]
    return Bounds(m, cols, geom_body, body_groups, caps)
