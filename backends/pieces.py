"""Convex pieces of a link's concave collision meshes (a convex decomposition).

MuJoCo collides a mesh geom as the convex hull of its vertices, so one hull per link
(``simmodel.py``, ``hull`` geometry) fills every concavity of the link's meshes: Baxter's
``torso`` held an elbow 18-87 mm inside its hull while 74-103 mm from the meshes, and
TIAGo dual's ``torso_lift_link`` an arm 129-231 mm inside. A big link whose hull reaches
deep into space its meshes leave free is cut here into convex pieces, each its own MuJoCo
mesh geom, so the one contact model (the compiler's key-pose and path checks and the
verifier, which share the MuJoCo model) sees the link's shape, not its hull. A link whose
hull is faithful keeps its one hull. Deterministic, numpy + scipy:

1. the link's solid on a lattice (``CELLS`` points along its longest side): a lattice point
   is solid when rays along x, y and z (two of three agreeing) find it inside a mesh (an
   odd number of crossings, or a winding number other than 0), or when the meshes'
   surface encloses it (not reachable from beyond the meshes without crossing the
   surface, sampled every third of a lattice step); a mesh without triangles counts as
   its hull;
2. a box of the lattice (at first the link's bounding box) is faithful when no lattice
   point outside the solid and inside the hull of the box's part of the solid lies
   farther than ``GAP`` from the solid's surface (the *gap depth*: how far a body could
   reach into the hull while missing the meshes);
3. a box that is not is cut in two by the axis-aligned plane whose halves' hulls have the
   least volume; the deepest gap first, at most ``MAX_PIECES`` pieces;
4. each piece is the hull of its box's part of the surface (the mesh's vertices and points
   sampled on its triangles) and of the solid's boundary lattice points.

Every piece is inside the link's hull and the pieces cover the meshes: contacts are a
subset of the one hull's. Measured (under a load average of ~10): Baxter's ``torso``, the
lattice volume inside the hull but outside the solid from 50.7 L to 4.3 L in 16 pieces
(deepest 166 -> 43 mm), ``pedestal`` 282 -> 1.2 L (255 -> 38 mm), TIAGo dual's
``torso_lift_link`` 69 -> 5.5 L in 14 pieces (155 -> 71 mm); 7-13 s each under that load.
Results are cached on disk (``$LABAN_CACHE_DIR``, ``$XDG_CACHE_HOME/laban`` or
``~/.cache/laban``, folder ``pieces``), keyed by the placed meshes and by this
algorithm's version and parameters: a robot's first model pays the decomposition.
"""

from __future__ import annotations

import hashlib
import heapq
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from laban.backends.capsules import LinkMesh
from laban.cachedir import cache_root

__all__ = ["decompose", "link_pieces", "pieces_cache_dir", "CELLS", "GAP", "MAX_PIECES", "MIN_HULL_VOLUME", "VERSION"]

VERSION = 2  # of the algorithm and of the cache's format: bump when either changes
_ON = 1e-9  # [m] a lattice point this close to a hull's face plane is on it (inside)
_FLAT = 1e-12  # [m^3] a hull of less volume is flat: no solid
_VOLUME_QUANTUM = 1e-9  # [m^3] hull volumes are compared in whole cubic millimetres
CELLS = 32  # lattice points along a link's longest side
GAP = 0.015  # [m] the gap depth a piece may keep (about CONTACT_TOL: a body this far into a
#              piece's hull but clear of the meshes is near what the verifier tolerates)
MAX_PIECES = 16  # per link (each piece is one more geom for every collision query)
MIN_HULL_VOLUME = 0.002  # [m^3] smaller links keep their hull (a hand's hull is close to it)
_STEPS = 4  # candidate cut planes per axis and box (besides the ends)


@dataclass
class _Lattice:
    origin: np.ndarray  # (3,) the position of lattice point (0, 0, 0) [m]
    h: float  # [m] lattice step
    shape: tuple[int, int, int]

    def axis(self, k: int) -> np.ndarray:
        return self.origin[k] + self.h * np.arange(self.shape[k])

    def points(self, idx: np.ndarray) -> np.ndarray:
        return self.origin + self.h * idx

    def index(self, p: np.ndarray) -> np.ndarray:
        """The nearest lattice index of each point (n, 3), clipped to the lattice."""
        i = np.rint((p - self.origin) / self.h).astype(int)
        return np.clip(i, 0, np.array(self.shape) - 1)


def _lattice(V: np.ndarray, cells: int) -> _Lattice:
    lo, hi = V.min(axis=0), V.max(axis=0)
    h = float(max((hi - lo).max(), 1e-6)) / cells
    # an irrational offset: no lattice ray runs exactly through a mesh's edge or vertex
    origin = lo - h * (0.5 - 0.0137 * np.array([1.0, 2 ** 0.5, 3 ** 0.5]))
    shape = tuple(int(n) for n in np.ceil((hi - origin) / h).astype(int) + 1)
    return _Lattice(origin, h, shape)  # type: ignore[arg-type]


def _ray_inside(V: np.ndarray, F: np.ndarray, L: _Lattice) -> np.ndarray:
    """Inside (bool, L.shape) by rays along +z: an odd number of the mesh's triangles
    above the point, or a winding number (crossings counted with the sign of their
    normal) other than 0 (overlapping closed shells are inside where they overlap)."""
    nx, ny, nz = L.shape
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    lo = np.minimum(np.minimum(a, b), c)
    hi = np.maximum(np.maximum(a, b), c)
    i0 = np.clip(np.ceil((lo[:, 0] - L.origin[0]) / L.h), 0, nx).astype(int)
    i1 = np.clip(np.floor((hi[:, 0] - L.origin[0]) / L.h), -1, nx - 1).astype(int)
    j0 = np.clip(np.ceil((lo[:, 1] - L.origin[1]) / L.h), 0, ny).astype(int)
    j1 = np.clip(np.floor((hi[:, 1] - L.origin[1]) / L.h), -1, ny - 1).astype(int)
    ni, nj = np.maximum(i1 - i0 + 1, 0), np.maximum(j1 - j0 + 1, 0)
    n = ni * nj
    keep = n > 0
    if not keep.any():
        return np.zeros(L.shape, bool)
    t = np.repeat(np.nonzero(keep)[0], n[keep])  # one entry per (triangle, lattice column) candidate
    k = np.arange(len(t)) - np.repeat(np.cumsum(n[keep]) - n[keep], n[keep])
    ci = i0[t] + k // nj[t]
    cj = j0[t] + k % nj[t]
    px, py = L.origin[0] + L.h * ci, L.origin[1] + L.h * cj
    ax, ay, bx, by, cx, cy = a[t, 0], a[t, 1], b[t, 0], b[t, 1], c[t, 0], c[t, 1]
    area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    w0 = (bx - px) * (cy - py) - (by - py) * (cx - px)
    w1 = (cx - px) * (ay - py) - (cy - py) * (ax - px)
    w2 = area - w0 - w1
    s = np.sign(area)
    hit = (s != 0) & (w0 * s >= 0) & (w1 * s >= 0) & (w2 * s >= 0)
    t, ci, cj = t[hit], ci[hit], cj[hit]
    w0, w1, area = w0[hit], w1[hit], area[hit]
    z = (w0 * a[t, 2] + w1 * b[t, 2] + (area - w0 - w1) * c[t, 2]) / area
    kz = np.searchsorted(L.axis(2), z)  # lattice points below the crossing see it above them

    def above(w: np.ndarray) -> np.ndarray:  # per lattice point: the sum of w over the crossings above it
        count = np.zeros((nx, ny, nz + 1), np.int32)
        np.add.at(count, (ci, cj, np.zeros_like(kz)), w)
        np.add.at(count, (ci, cj, kz), -w)
        return np.cumsum(count, axis=2)[:, :, :nz]

    return (above(np.ones(len(t), np.int32)) % 2 == 1) | (above(np.sign(area).astype(np.int32)) != 0)


def _rays_inside(V: np.ndarray, F: np.ndarray, L: _Lattice) -> np.ndarray:
    """Inside (bool, L.shape) by rays along x, y and z, two of three agreeing: a mesh open
    on one side (a shell without its bottom) is still inside, a lone sheet is not."""
    votes = np.zeros(L.shape, np.int8)
    for axis in range(3):
        perm = [(axis + 1) % 3, (axis + 2) % 3, axis]  # the ray's axis last
        Lp = _Lattice(L.origin[perm], L.h, tuple(L.shape[k] for k in perm))  # type: ignore[arg-type]
        inside = _ray_inside(V[:, perm], F, Lp)
        votes += np.transpose(inside, np.argsort(perm)).astype(np.int8)
    return votes >= 2


def _hull_fill(P: np.ndarray, L: _Lattice) -> np.ndarray:
    """Inside (bool, L.shape) the convex hull of the points ``P``."""
    from scipy.spatial import ConvexHull, QhullError

    out = np.zeros(L.shape, bool)
    try:
        hull = ConvexHull(P)
    except (QhullError, ValueError):
        return out
    lo, hi = L.index(P.min(axis=0)), L.index(P.max(axis=0))
    g = np.stack(np.meshgrid(*[np.arange(lo[k], hi[k] + 1) for k in range(3)], indexing="ij"), -1).reshape(-1, 3)
    x = L.points(g)
    inside = (x @ hull.equations[:, :3].T + hull.equations[:, 3] <= 1e-9).all(axis=1)
    out[tuple(g[inside].T)] = True
    return out


def _surface_samples(V: np.ndarray, F: np.ndarray, spacing: float) -> np.ndarray:
    """The vertices and points on every triangle no farther apart than about ``spacing``."""
    if not len(F):
        return V
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    longest = np.maximum(np.maximum(np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1)),
                         np.linalg.norm(a - c, axis=1))
    m = np.clip(np.ceil(longest / spacing).astype(int), 1, 64)
    out = [V]
    for k in np.unique(m[m > 1]):
        sel = m == k
        u, v = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
        ok = u + v <= k
        u, v = u[ok] / k, v[ok] / k  # barycentric grid of the triangle
        A, B, C = a[sel], b[sel], c[sel]
        pts = A[:, None] + u[None, :, None] * (B - A)[:, None] + v[None, :, None] * (C - A)[:, None]
        out.append(pts.reshape(-1, 3))
    return np.concatenate(out)


@dataclass
class _Solid:
    L: _Lattice
    outside: np.ndarray  # bool, L.shape: lattice points reachable from beyond the meshes
    boundary: np.ndarray  # (n, 3) lattice indices of interior points next to a non-interior one
    interior: np.ndarray  # (k, 3) lattice indices of the points inside the surface (not on it)
    surface: np.ndarray  # (m, 3) [m] points on the meshes' surfaces (about h/4 apart)
    surface_idx: np.ndarray  # (m, 3) their nearest lattice indices
    coarse: np.ndarray  # (k, 3) [m] the surface about h apart (the cuts' scoring)
    coarse_idx: np.ndarray


def _thin(S: np.ndarray, L: _Lattice, step: float) -> np.ndarray:
    """One point of ``S`` per ``step``-sized cell."""
    c = np.floor((S - L.origin) / step).astype(np.int64)
    c -= c.min(axis=0)
    n = c.max(axis=0) + 1
    _, first = np.unique((c[:, 0] * n[1] + c[:, 1]) * n[2] + c[:, 2], return_index=True)
    return S[np.sort(first)]


def _solid(meshes: Sequence[LinkMesh], cells: int) -> _Solid:
    """The link's solid: the lattice points the surface encloses (not reachable from beyond
    the meshes without crossing it), so that overlapping shells, stray inner faces and
    inconsistent windings do not matter; a mesh without triangles counts as its hull."""
    from scipy import ndimage

    V = np.concatenate([m.vertices for m in meshes])
    L = _lattice(V, cells)
    filled = np.zeros(L.shape, bool)
    surface = []
    for m in meshes:
        if len(m.faces):
            surface.append(_surface_samples(m.vertices, m.faces, L.h / 3))
        else:  # no triangles: its hull, as the one-hull geometry had it
            filled |= _hull_fill(m.vertices, L)
            surface.append(m.vertices)
    S = np.concatenate(surface)
    # walls: the lattice point nearest to every surface sample (samples h/3 apart: a
    # surface no 6-connected path of lattice points crosses)
    walls = np.zeros(L.shape, bool)
    walls[tuple(L.index(S).T)] = True
    for m in meshes:  # what rays call inside is not outside, even where the surface leaks
        if len(m.faces):
            filled |= _rays_inside(m.vertices, m.faces, L)
    labels, _ = ndimage.label(np.pad(~(walls | filled), 1, constant_values=True))  # 6-connected
    outside = (labels == labels[0, 0, 0])[1:-1, 1:-1, 1:-1]
    interior = ~outside & ~walls | filled
    pad = np.pad(interior, 1)
    next_to = np.zeros_like(interior)
    for k in range(3):
        for sh in (-1, 1):
            next_to |= ~np.roll(pad, sh, axis=k)[1:-1, 1:-1, 1:-1]
    boundary = np.argwhere(interior & next_to)
    fine, coarse = _thin(S, L, 0.25 * L.h), _thin(S, L, L.h)
    return _Solid(L, outside, boundary, np.argwhere(interior), fine, L.index(fine), coarse, L.index(coarse))


# -- the cuts ------------------------------------------------------------------------------


def _hull(P: np.ndarray):
    from scipy.spatial import ConvexHull, QhullError

    if len(P) < 4:
        return None
    try:
        h = ConvexHull(P)
    except (QhullError, ValueError):
        return None
    # flat (coplanar points): qhull fails or not by the last bits of the points; both are no solid
    return h if h.volume > _FLAT else None


def _gap_depth(P: np.ndarray, deep: np.ndarray, deep_d: np.ndarray) -> float:
    """How deep [m] the hull of a piece's points ``P`` reaches into the space the solid
    leaves free: the largest distance ``deep_d`` from the solid's surface of the lattice
    points ``deep`` (outside the solid, farther than the tolerated gap from its surface)
    inside the hull (0: none, the hull is faithful)."""
    if not len(deep) or len(P) < 4:
        return 0.0
    lo, hi = P.min(axis=0), P.max(axis=0)
    sel = ((deep >= lo) & (deep <= hi)).all(axis=1)
    if not sel.any():
        return 0.0
    hull = _hull(P)
    if hull is None:
        return 0.0
    x, d = deep[sel], deep_d[sel]
    eq = hull.equations
    # Lattice points often lie on a face's plane exactly (the hull is made of lattice
    # points too): within _ON they count as inside, so rounding cannot decide.
    inside = (x @ eq[:, :3].T + eq[:, 3] <= _ON).all(axis=1)
    return float(d[inside].max()) if inside.any() else 0.0


def _in_box(idx: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return ((idx >= lo) & (idx < hi)).all(axis=1)


def decompose(meshes: Sequence[LinkMesh], cells: int = CELLS, gap: float = GAP,
              max_pieces: int = MAX_PIECES) -> list[np.ndarray] | None:
    """Convex pieces (each an (n, 3) array of its hull's vertices [m], link frame) of the
    union of ``meshes``; None when the one hull of all their vertices is faithful (its gap
    depth at most ``gap``, or the lattice's resolution) or the meshes cannot be cut (no
    triangles to tell inside from outside)."""
    from scipy.spatial import cKDTree

    if not any(len(m.faces) for m in meshes):
        return None
    sol = _solid(meshes, cells)
    if sol.outside.all():
        return None
    L = sol.L
    half = sol.boundary[(sol.boundary.sum(axis=1) % 2) == 0]  # every other boundary point: as good for the cuts
    work, work_idx = np.concatenate([sol.coarse, L.points(half)]), np.concatenate([sol.coarse_idx, half])
    fine = np.concatenate([sol.surface, L.points(sol.boundary)])  # what the pieces are made of
    fine_idx = np.concatenate([sol.surface_idx, sol.boundary])
    gap = max(gap, 0.6 * L.h)  # the lattice sees no finer concavity
    outside = L.points(np.argwhere(sol.outside))
    d_out = cKDTree(fine).query(outside)[0]
    deep, deep_d = outside[d_out > gap], d_out[d_out > gap]  # only these can make a gap too deep
    solid = ~sol.outside

    def points(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        return work[_in_box(work_idx, lo, hi)]

    def volume(lo: np.ndarray, hi: np.ndarray) -> float:
        h = _hull(points(lo, hi))
        return 0.0 if h is None else float(h.volume)

    def best_cut(lo: np.ndarray, hi: np.ndarray) -> tuple[int, int] | None:
        best = None
        for k in range(3):
            others = tuple(a for a in range(3) if a != k)
            occ = np.nonzero(solid[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]].any(axis=others))[0] + lo[k]
            if len(occ) < 4:
                continue
            a, b = int(occ[0]) + 2, int(occ[-1]) - 1  # two solid layers at least on each side
            cands = set(range(a, b + 1, max(1, (b - a) // _STEPS)))
            # and where the solid's cross-section changes abruptly (a notch's edge)
            area = solid[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]].sum(axis=others)
            jumps = np.nonzero(np.abs(np.diff(area)) > 0.2 * area.max())[0] + 1 + lo[k]
            cands |= {int(c) for c in jumps if a <= c <= b}
            for c in sorted(cands):
                hi1, lo2 = hi.copy(), lo.copy()
                hi1[k], lo2[k] = c, c
                # whole cubic millimetres: a near tie goes to the first candidate on every
                # CPU, not to the last bits of qhull's sums
                v = round((volume(lo, hi1) + volume(lo2, hi)) / _VOLUME_QUANTUM)
                if best is None or v < best[0]:
                    best = (v, k, c)
        return None if best is None else (best[1], best[2])

    lo0, hi0 = np.zeros(3, int), np.array(L.shape)
    d0 = _gap_depth(points(lo0, hi0), deep, deep_d)
    if d0 <= gap:
        return None
    heap = [(-d0, 0, lo0, hi0)]  # the deepest gap first
    done: list[tuple[np.ndarray, np.ndarray]] = []
    serial = 1
    while heap and len(heap) + len(done) < max_pieces:
        nd, _, lo, hi = heapq.heappop(heap)
        cut = best_cut(lo, hi) if -nd > gap else None
        if cut is None:
            done.append((lo, hi))
            continue
        k, c = cut
        hi1, lo2 = hi.copy(), lo.copy()
        hi1[k], lo2[k] = c, c
        for a, b in ((lo, hi1), (lo2, hi)):
            P = points(a, b)
            if len(P) >= 4:
                heapq.heappush(heap, (-_gap_depth(P, deep, deep_d), serial, a, b))
                serial += 1
    done += [(lo, hi) for _, _, lo, hi in heap]
    pieces = []
    for lo, hi in sorted(done, key=lambda box: tuple(box[0]) + tuple(box[1])):
        h = _hull(fine[_in_box(fine_idx, lo, hi)])
        if h is not None:
            pieces.append(np.ascontiguousarray(h.points[h.vertices]))
    return pieces if len(pieces) > 1 else None


# -- per link, cached ------------------------------------------------------------------------


def pieces_cache_dir() -> Path:
    """``pieces/`` in laban's cache folder (:func:`laban.cachedir.cache_root`)."""
    return cache_root() / "pieces"


def _cache_key(meshes: Sequence[LinkMesh]) -> str:
    text = json.dumps([VERSION, CELLS, GAP, MAX_PIECES, _STEPS, [m.key for m in meshes]])
    return hashlib.sha1(text.encode()).hexdigest()


def _cached(meshes: Sequence[LinkMesh]) -> list[np.ndarray] | None:
    path = pieces_cache_dir() / f"{_cache_key(meshes)}.npz"
    try:
        with np.load(path) as z:
            return [z[f"p{k}"] for k in range(int(z["n"]))] or None
    except (OSError, KeyError, ValueError):
        pass
    pieces = decompose(meshes)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.npz")
        np.savez(tmp, n=len(pieces or []), **{f"p{k}": p for k, p in enumerate(pieces or [])})
        os.replace(tmp, path)
    except OSError:  # a read-only home: decompose again next time
        pass
    return pieces


def link_pieces(meshes: dict[str, list[LinkMesh]], links: Sequence[str]) -> dict[str, list[np.ndarray]]:
    """The convex pieces of each of ``links`` whose one hull is not faithful (the others are
    absent: they keep their hull): links whose hull holds at least ``MIN_HULL_VOLUME``,
    from the on-disk cache when it has them."""
    out = {}
    for name in links:
        ms = meshes.get(name)
        if not ms or not _big(ms):
            continue
        pieces = _cached(ms)
        if pieces:
            out[name] = pieces
    return out


def _big(meshes: Sequence[LinkMesh]) -> bool:
    """Whether the link's hull holds at least ``MIN_HULL_VOLUME``, the answer cached on disk
    beside the pieces (same key): every model of a robot asked for the hull of each of its
    mesh links again, about 0.5 s and scipy's import (as much again) per process."""
    path = pieces_cache_dir() / f"{_cache_key(meshes)}.size"
    try:
        return {"big": True, "small": False}[path.read_text()]
    except (OSError, KeyError, UnicodeDecodeError):
        pass
    hull = _hull(np.concatenate([m.vertices for m in meshes]))
    big = not (hull is None or hull.volume < MIN_HULL_VOLUME)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp")
        tmp.write_text("big" if big else "small")
        os.replace(tmp, path)
    except OSError:  # a read-only home: measure again next time
        pass
    return big
