"""Collision capsules fitted to a model's collision meshes.

The example-robot-data models are loaded without their meshes (``strip_meshes``: mesh
loading costs 0.2-1.8 s and ``package://`` paths break MuJoCo), so their collision shapes
are rebuilt here, once per model: the vertices of each link's collision meshes (STL,
binary or ASCII, COLLADA ``.dae`` position arrays with their node transforms, unit
and up axis, Wavefront ``.obj`` vertices) are put in the link frame
(``<origin>`` and ``scale`` of the URDF element) and one capsule is fitted per link: axis =
principal direction of the vertices, radius = 75th percentile of their distance to the
axis, end points = the extreme projections pulled in by the radius. Pure numpy + the
standard library. A link whose mesh cannot be read gets no capsule (the caller falls back
to the kinematic-tree capsules).
"""

from __future__ import annotations

import math
import re
import struct
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from laban.backends.robots.urdf_tree import rpy_matrix

__all__ = ["Capsule", "LinkMesh", "fit_capsules", "link_clouds", "link_meshes", "read_mesh", "read_mesh_vertices"]


@dataclass(frozen=True)
class Capsule:
    """A capsule in a link's frame: segment ``p0``-``p1`` [m], ``radius`` [m]."""

    link: str
    p0: tuple[float, float, float]
    p1: tuple[float, float, float]
    radius: float


def _read_stl(path: Path) -> tuple[np.ndarray, np.ndarray]:
    data = path.read_bytes()
    if len(data) >= 84:
        n = struct.unpack_from("<I", data, 80)[0]
        if 84 + 50 * n == len(data):
            rec = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                                count=n, offset=84)
            v = rec["v"].reshape(-1, 3).astype(float)
            return v, np.arange(len(v)).reshape(-1, 3)
    txt = data.decode("ascii", "ignore")
    vs = re.findall(r"vertex\s+(\S+)\s+(\S+)\s+(\S+)", txt)
    v = np.array(vs, float).reshape(-1, 3)
    return v, np.arange(len(v) // 3 * 3).reshape(-1, 3)


def _dae_positions(mesh, ns: str) -> np.ndarray:
    vert = mesh.find(f"{ns}vertices")
    src_id = None
    if vert is not None:
        for inp in vert.findall(f"{ns}input"):
            if inp.get("semantic") == "POSITION":
                src_id = inp.get("source", "").lstrip("#")
    for src in mesh.findall(f"{ns}source"):
        if src_id is not None and src.get("id") != src_id:
            continue
        fa = src.find(f"{ns}float_array")
        if fa is not None and fa.text:
            a = np.array(fa.text.split(), float)
            return a[: len(a) // 3 * 3].reshape(-1, 3)
    return np.zeros((0, 3))


def _dae_faces(mesh, ns: str) -> np.ndarray:
    """Triangles (m, 3) of a COLLADA <mesh>: its <triangles>, <polylist> and <polygons>
    (polygons as fans), indices into the mesh's position array."""
    tris = []
    for kind in ("triangles", "polylist", "polygons"):
        for prim in mesh.findall(f"{ns}{kind}"):
            inputs = prim.findall(f"{ns}input")
            off = next((int(i.get("offset", "0")) for i in inputs if i.get("semantic") == "VERTEX"), None)
            if off is None:
                continue
            stride = 1 + max(int(i.get("offset", "0")) for i in inputs)
            polys = [np.array((p.text or "").split(), int)[off::stride] for p in prim.findall(f"{ns}p")]
            flat = np.concatenate(polys) if polys else np.zeros(0, int)
            if kind == "triangles":
                tris.append(flat[: len(flat) // 3 * 3].reshape(-1, 3))
                continue
            if kind == "polylist":
                vc = prim.find(f"{ns}vcount")
                counts = np.array((vc.text or "").split() if vc is not None else [], int)
                starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)
                polys = [flat[a:a + c] for a, c in zip(starts, counts) if a + c <= len(flat)]
            for poly in polys:  # a fan from the first corner
                if len(poly) >= 3:
                    tris.append(np.stack([np.full(len(poly) - 2, poly[0]), poly[1:-1], poly[2:]], axis=1))
    return np.concatenate(tris).astype(int) if tris else np.zeros((0, 3), int)


def _node_matrix(node, ns: str) -> np.ndarray:
    """The node's local transform: its <matrix>/<translate>/<rotate>/<scale> in order."""
    M = np.eye(4)
    for el in node:
        tag = el.tag[len(ns):]
        vals = np.array((el.text or "").split(), float) if tag in ("matrix", "translate", "rotate", "scale") else None
        if tag == "matrix" and vals is not None and len(vals) == 16:
            T = vals.reshape(4, 4)
        elif tag == "translate" and vals is not None and len(vals) == 3:
            T = np.eye(4)
            T[:3, 3] = vals
        elif tag == "scale" and vals is not None and len(vals) == 3:
            T = np.diag([*vals, 1.0])
        elif tag == "rotate" and vals is not None and len(vals) == 4:
            ax = vals[:3] / (np.linalg.norm(vals[:3]) or 1.0)
            a = math.radians(vals[3])
            K = np.array([[0, -ax[2], ax[1]], [ax[2], 0, -ax[0]], [-ax[1], ax[0], 0]])
            T = np.eye(4)
            T[:3, :3] = np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * K @ K
        else:
            continue
        M = M @ T
    return M


def _read_dae(path: Path) -> tuple[np.ndarray, np.ndarray]:
    root = ET.parse(path).getroot()
    ns = root.tag.split("}")[0] + "}" if root.tag.startswith("{") else ""
    unit = root.find(f"{ns}asset/{ns}unit")
    scale = float(unit.get("meter", "1")) if unit is not None else 1.0
    geoms = {}
    for g in root.iter(f"{ns}geometry"):
        m = g.find(f"{ns}mesh")
        if m is not None:
            geoms[g.get("id")] = (_dae_positions(m, ns), _dae_faces(m, ns))
    out: list[tuple[np.ndarray, np.ndarray]] = []

    def walk(node, M):
        M = M @ _node_matrix(node, ns)
        for ig in node.findall(f"{ns}instance_geometry"):
            vf = geoms.get(ig.get("url", "").lstrip("#"))
            if vf is not None and len(vf[0]):
                out.append((vf[0] @ M[:3, :3].T + M[:3, 3], vf[1]))
        for ch in node.findall(f"{ns}node"):
            walk(ch, M)

    scenes = list(root.iter(f"{ns}visual_scene"))
    for sc in scenes:
        for n in sc.findall(f"{ns}node"):
            walk(n, np.eye(4))
    if not scenes:  # no scene graph: the raw position arrays
        out = [vf for vf in geoms.values() if len(vf[0])]
    faces, n = [], 0
    for v_k, f_k in out:
        faces.append(f_k[((f_k >= 0) & (f_k < len(v_k))).all(axis=1)] + n)
        n += len(v_k)
    v = (np.concatenate([vf[0] for vf in out]) if out else np.zeros((0, 3))) * scale
    f = np.concatenate(faces).astype(int) if faces else np.zeros((0, 3), int)
    up = root.find(f"{ns}asset/{ns}up_axis")
    if up is not None and (up.text or "").strip().upper() == "Y_UP":
        # what assimp (ROS, pinocchio, hpp-fcl) does with Y_UP files: Y becomes Z
        # (iCub's collision meshes: 84 deg off the arm without it, 6.7 deg with it)
        v = v @ np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]).T
    return v, f


def _read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The ``v x y z`` and ``f`` lines of a Wavefront OBJ file (polygons as fans; normals,
    textures unused)."""
    data = path.read_bytes()
    vs = re.findall(rb"^[ \t]*v[ \t]+(\S+)[ \t]+(\S+)[ \t]+(\S+)", data, re.M)
    v = np.array(vs, float).reshape(-1, 3)
    tris = []
    for line in re.findall(rb"^[ \t]*f[ \t]+(.+)$", data, re.M):
        idx = [int(tok.split(b"/")[0]) for tok in line.split()]
        idx = [i - 1 if i > 0 else len(v) + i for i in idx]
        tris += [(idx[0], idx[k], idx[k + 1]) for k in range(1, len(idx) - 1)]
    f = np.array(tris, int).reshape(-1, 3)
    return v, f[((f >= 0) & (f < len(v))).all(axis=1)]


_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
              "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
              "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}


def _ply_header(data: bytes) -> tuple[str, list[tuple[str, int, list[tuple]]], int]:
    """(format, [(element, count, [(property, type) or (property, count type, item type)])],
    offset of the body)."""
    end = data.index(b"end_header") + len(b"end_header")
    end += 2 if data[end:end + 2] == b"\r\n" else 1
    fmt, elements = "ascii", []
    for line in data[:end].decode("ascii", "replace").splitlines():
        tok = line.split()
        if tok[:1] == ["format"]:
            fmt = tok[1]
        elif tok[:1] == ["element"]:
            elements.append((tok[1], int(tok[2]), []))
        elif tok[:1] == ["property"] and elements:
            elements[-1][2].append((tok[-1], *tok[2:4]) if tok[1] == "list" else (tok[-1], tok[1]))
    return fmt, elements, end


def _read_ply(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (x, y, z) and faces (polygons as fans) of an ASCII or binary PLY file."""
    data = path.read_bytes()
    fmt, elements, pos = _ply_header(data)
    order = ">" if fmt == "binary_big_endian" else "<"
    rows = data[pos:].split() if fmt == "ascii" else None
    v, tris = np.zeros((0, 3)), []
    for name, count, props in elements:
        fixed = all(len(p) == 2 for p in props)
        if rows is not None and fixed:
            n = len(props)
            block = np.array(rows[:count * n], float).reshape(count, n)
            rows = rows[count * n:]
            cols = {p[0]: block[:, k] for k, p in enumerate(props)}
        elif fixed:
            dt = np.dtype([(p[0], order + _PLY_TYPES[p[1]]) for p in props])
            block = np.frombuffer(data, dt, count, pos)
            pos += dt.itemsize * count
            cols = {p[0]: block[p[0]].astype(float) for p in props}
        elif rows is None and len(props) == 1 and _ply_triangles(data, pos, count, props[0], order, tris):
            cols, pos = {}, pos + count * (np.dtype(_PLY_TYPES[props[0][1]]).itemsize
                                          + 3 * np.dtype(_PLY_TYPES[props[0][2]]).itemsize)
        else:  # a list property (faces): row by row
            cols, pos, rows = {}, *_ply_lists(data, pos, rows, count, props, order, tris if name == "face" else [])
        if name == "vertex":
            v = np.stack([cols["x"], cols["y"], cols["z"]], axis=1)
    f = np.array(tris, int).reshape(-1, 3)
    return v, f[((f >= 0) & (f < len(v))).all(axis=1)]


def _ply_triangles(data: bytes, pos: int, count: int, prop: tuple, order: str, tris: list) -> bool:
    """The common binary case in one read: every face a triangle (False: not so)."""
    dt = np.dtype([("n", order + _PLY_TYPES[prop[1]]), ("i", order + _PLY_TYPES[prop[2]], 3)])
    if len(data) < pos + dt.itemsize * count:
        return False
    block = np.frombuffer(data, dt, count, pos)
    if count and not (block["n"] == 3).all():
        return False
    tris += block["i"].astype(int).tolist()
    return True


def _ply_lists(data: bytes, pos: int, rows, count: int, props, order: str, tris: list):
    """Read ``count`` rows of an element with list properties; the first list is a polygon
    (fanned into ``tris``). Returns (new offset, remaining ASCII tokens)."""
    for _ in range(count):
        lists = []
        for p in props:
            if rows is not None:
                if len(p) == 2:
                    rows = rows[1:]
                    continue
                k = int(rows[0])
                lists.append([int(x) for x in rows[1:1 + k]])
                rows = rows[1 + k:]
                continue
            if len(p) == 2:
                pos += np.dtype(_PLY_TYPES[p[1]]).itemsize
                continue
            ct, it = np.dtype(order + _PLY_TYPES[p[1]]), np.dtype(order + _PLY_TYPES[p[2]])
            k = int(np.frombuffer(data, ct, 1, pos)[0])
            lists.append(np.frombuffer(data, it, k, pos + ct.itemsize).astype(int).tolist())
            pos += ct.itemsize + it.itemsize * k
        if lists:
            idx = lists[0]
            tris += [(idx[0], idx[j], idx[j + 1]) for j in range(1, len(idx) - 1)]
    return pos, rows


def read_mesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) [mesh units] and triangles (m, 3) (indices into the vertices) of an
    STL, COLLADA, OBJ or PLY file; both empty if unreadable (the triangles alone: no faces)."""
    try:
        suf = path.suffix.lower()
        if suf == ".stl":
            return _read_stl(path)
        if suf == ".dae":
            return _read_dae(path)
        if suf == ".obj":
            return _read_obj(path)
        if suf == ".ply":
            return _read_ply(path)
    except (OSError, ET.ParseError, ValueError, struct.error, KeyError, IndexError):
        pass
    return np.zeros((0, 3)), np.zeros((0, 3), int)


def read_mesh_vertices(path: Path) -> np.ndarray:
    """Vertices (n, 3) [mesh units] of an STL, COLLADA, OBJ or PLY file; empty if unreadable."""
    return read_mesh(path)[0]


def _resolve(filename: str, urdf_path: Path, package_roots: dict[str, Path]) -> Path | None:
    """The file a mesh URI names: ``package_roots`` first, then the search of
    :mod:`laban.backends.robots.packages` (ROS_PACKAGE_PATH, the URDF's own package)."""
    from laban.backends.robots.packages import resolve_uri

    if filename.startswith("package://"):
        pkg, _, rest = filename[len("package://"):].lstrip("/").partition("/")
        root = package_roots.get(pkg)
        if root is not None:
            return root / rest
    return resolve_uri(filename, urdf_path)


def _fit(link: str, pts: np.ndarray) -> Capsule | None:
    if len(pts) < 4:
        return None
    c = pts.mean(axis=0)
    X = pts - c
    _, _, vt = np.linalg.svd(X, full_matrices=False)
    axis = vt[0]
    t = X @ axis
    radial = np.linalg.norm(X - np.outer(t, axis), axis=1)
    r = float(np.percentile(radial, 75))
    lo, hi = float(t.min()) + r, float(t.max()) - r
    if hi < lo:  # a round link: a sphere
        lo = hi = 0.5 * (float(t.min()) + float(t.max()))
        r = max(r, 0.5 * (float(t.max()) - float(t.min())))
    if r < 0.004:
        return None
    p0, p1 = c + lo * axis, c + hi * axis
    return Capsule(link, tuple(map(float, p0)), tuple(map(float, p1)), r)


_Y_TO_Z = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # _read_dae's turn of a Y_UP file


def _y_up(path: Path) -> bool:
    """A COLLADA file whose header declares ``<up_axis>Y_UP``."""
    if path.suffix.lower() != ".dae":
        return False
    try:
        with open(path, "rb") as f:
            head = f.read(8192)
    except OSError:
        return False
    return re.search(rb"<up_axis>\s*Y_UP\s*</up_axis>", head) is not None


def _element_frame(el) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """(scale, xyz, rpy) of a URDF <collision> or <visual> element's mesh and origin."""
    mesh = el.find("geometry/mesh")
    sc = np.array([float(x) for x in ((mesh.get("scale") if mesh is not None else None) or "1 1 1").split()] or [1.0])
    org = el.find("origin")
    xyz = np.array([float(x) for x in (org.get("xyz", "0 0 0") if org is not None else "0 0 0").split()])
    rpy = [float(x) for x in (org.get("rpy", "0 0 0") if org is not None else "0 0 0").split()]
    return sc, xyz, rpy


def _box_overlap(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of the two point sets' axis-aligned bounding boxes."""
    lo, hi = np.maximum(a.min(axis=0), b.min(axis=0)), np.minimum(a.max(axis=0), b.max(axis=0))
    inter = float(np.prod(np.clip(hi - lo, 0.0, None)))
    va, vb = float(np.prod(a.max(axis=0) - a.min(axis=0))), float(np.prod(b.max(axis=0) - b.min(axis=0)))
    return inter / max(va + vb - inter, 1e-12)


def _visual_cloud(link, urdf_path: Path, package_roots: dict[str, Path], cache: dict) -> np.ndarray | None:
    """The vertices [m, link frame] of the link's visual meshes whose orientation is not in
    doubt (not a Y_UP COLLADA file); None when it has none."""
    clouds = []
    for vis in link.findall("visual"):
        mesh = vis.find("geometry/mesh")
        if mesh is None:
            continue
        p = _resolve(mesh.get("filename", ""), urdf_path, package_roots)
        if p is None or not p.is_file() or _y_up(p):
            continue
        if p not in cache:
            cache[p] = read_mesh_vertices(p)
        if len(cache[p]):
            sc, xyz, rpy = _element_frame(vis)
            clouds.append((cache[p] * sc) @ rpy_matrix(rpy).T + xyz)
    return np.concatenate(clouds) if clouds else None


def _placed(link, col, v: np.ndarray, p: Path, urdf_path: Path, package_roots: dict[str, Path], cache: dict,
            visual: list) -> np.ndarray:
    """The vertices ``v`` of collision element ``col``'s mesh file ``p`` in the link frame.

    A Y_UP COLLADA file is turned Y to Z (what iCub's meshes need), unless the link's own
    visual mesh, in a format without the doubt, lies clearly better along the file's
    coordinates as they are: TIAGo's ``arm_*_collision.dae`` declare Y_UP but are drawn
    Z-up (turned, each arm link's hull lay 90 deg off its visual mesh, 0.27 m of forearm
    sideways; coal, which the mesh second opinion uses, reads them as they are).
    ``visual``: a one-element list caching the link's visual cloud (empty: not read yet)."""
    sc, xyz, rpy = _element_frame(col)
    placed = (v * sc) @ rpy_matrix(rpy).T + xyz
    if _y_up(p):
        if not visual:
            visual.append(_visual_cloud(link, urdf_path, package_roots, cache))
        if visual[0] is not None:
            as_is = ((v @ _Y_TO_Z) * sc) @ rpy_matrix(rpy).T + xyz  # undo the turn
            if _box_overlap(as_is, visual[0]) > _box_overlap(placed, visual[0]) + 0.2:
                placed = as_is
    return placed


def _collision_mesh_files(link: ET.Element, urdf_path: Path, package_roots: dict[str, Path]):
    """(``<collision>`` element, readable mesh file) of each of ``link``'s mesh collisions."""
    for col in link.findall("collision"):
        mesh = col.find("geometry/mesh")
        if mesh is None:
            continue
        p = _resolve(mesh.get("filename", ""), urdf_path, package_roots)
        if p is not None and p.is_file():
            yield col, p


def link_clouds(urdf_path: Path, package_roots: dict[str, Path]) -> dict[str, np.ndarray]:
    """Vertices (n, 3) [m] of each link's readable collision meshes, in the link frame
    (a Y_UP COLLADA file turned or not: :func:`_placed`)."""
    from laban.backends.robots.urdfxml import parse_urdf

    root = parse_urdf(urdf_path)
    out: dict[str, np.ndarray] = {}
    cache: dict[Path, np.ndarray] = {}
    for link in root.findall("link"):
        clouds: list[np.ndarray] = []
        visual: list = []
        for col, p in _collision_mesh_files(link, urdf_path, package_roots):
            if p not in cache:
                cache[p] = read_mesh_vertices(p)
            if len(cache[p]):
                clouds.append(_placed(link, col, cache[p], p, urdf_path, package_roots, cache, visual))
        if clouds:
            out[link.get("name", "")] = np.concatenate(clouds)
    return out


def fit_capsules(urdf_path: Path, package_roots: dict[str, Path]) -> dict[str, Capsule]:
    """One capsule per link that has readable collision meshes, in the link's frame."""
    out: dict[str, Capsule] = {}
    for name, pts in link_clouds(urdf_path, package_roots).items():
        cap = _fit(name, pts)
        if cap is not None:
            out[name] = cap
    return out


@dataclass(frozen=True)
class LinkMesh:
    """One collision mesh of a link, in the link frame: ``vertices`` (n, 3) [m],
    ``faces`` (m, 3) (indices; empty when the file gives none), ``key``: a digest of the
    file's bytes and of the placed vertices (scale, origin and orientation included)."""

    vertices: np.ndarray
    faces: np.ndarray
    key: str


def link_meshes(urdf_path: Path, package_roots: dict[str, Path]) -> dict[str, list[LinkMesh]]:
    """Each link's readable collision meshes with their triangles, in the link frame (the
    same vertices as :func:`link_clouds`, mesh by mesh)."""
    import hashlib

    from laban.backends.robots.urdfxml import parse_urdf

    root = parse_urdf(urdf_path)
    out: dict[str, list[LinkMesh]] = {}
    files: dict[Path, tuple[np.ndarray, np.ndarray, str]] = {}
    cache: dict[Path, np.ndarray] = {}  # the visual meshes' vertices
    for link in root.findall("link"):
        meshes = []
        visual: list = []
        for col, p in _collision_mesh_files(link, urdf_path, package_roots):
            if p not in files:
                v, f = read_mesh(p)
                files[p] = (v, f, hashlib.sha1(p.read_bytes()).hexdigest())
            v, f, digest = files[p]
            if not len(v):
                continue
            placed = _placed(link, col, v, p, urdf_path, package_roots, cache, visual)
            key = hashlib.sha1(np.ascontiguousarray(placed, dtype=np.float64).tobytes() + digest.encode()).hexdigest()
            meshes.append(LinkMesh(placed, f, key))
        if meshes:
            out[link.get("name", "")] = meshes
    return out
