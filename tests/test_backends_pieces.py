"""Convex pieces of concave collision meshes (backends/pieces.py): faithful where one hull
is not, and the same pieces for the verifier's MuJoCo model and the compiler's contact model."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from laban.backends.capsules import LinkMesh
from laban.backends.pieces import decompose

ROOT = Path(__file__).resolve().parents[1]


def _box(lo, hi):
    """A closed box mesh (8 vertices, 12 outward triangles)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    V = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return V, F


def _u_shape():
    """A U of three 0.1 m thick boxes (0.5 m wide, 0.4 m tall) as one mesh, in metres: the
    notch between the arms is 0.3 m wide and 0.3 m deep."""
    parts = [_box([0, 0, 0], [0.5, 0.1, 0.1]), _box([0, 0, 0.1], [0.1, 0.1, 0.4]), _box([0.4, 0, 0.1], [0.5, 0.1, 0.4])]
    V, F, n = [], [], 0
    for v, f in parts:
        V.append(v)
        F.append(f + n)
        n += len(v)
    return LinkMesh(np.concatenate(V), np.concatenate(F), "u")


def _inside(pieces, p, tol=1e-9):
    from scipy.spatial import ConvexHull

    for x in pieces:
        eq = ConvexHull(x).equations
        if (eq[:, :3] @ p + eq[:, 3] <= tol).all():
            return True
    return False


def test_a_u_shape_is_cut_so_its_notch_is_free():
    mesh = _u_shape()
    pieces = decompose([mesh])
    assert pieces is not None and 2 <= len(pieces) <= 8
    notch = np.array([0.25, 0.05, 0.3])
    assert _inside([mesh.vertices], notch)  # the one hull holds the notch
    assert not _inside(pieces, notch)  # the pieces leave it free
    for p in ([0.05, 0.05, 0.35], [0.45, 0.05, 0.35], [0.25, 0.05, 0.05], [0.02, 0.02, 0.02]):
        assert _inside(pieces, np.array(p), tol=1e-3), p  # and still cover every arm of the U
    # deterministic: the same pieces every time
    again = decompose([mesh])
    assert len(again) == len(pieces) and all(np.array_equal(a, b) for a, b in zip(again, pieces))


def test_the_pieces_do_not_hang_on_the_last_bits():
    """CPUs differ in the last bits of the same float arithmetic (SIMD widths): the cuts are
    decided on volumes in whole cubic millimetres, lattice points on a hull's face count as
    inside, and a flat hull (coplanar points, which qhull rejects or not by the last bits)
    is no piece. So a mesh moved by 1e-13 of its size is cut the same way."""
    from scipy.spatial import ConvexHull

    mesh = _u_shape()
    pieces = decompose([mesh])
    rng = np.random.default_rng(7)
    for _ in range(3):
        moved = LinkMesh(mesh.vertices * (1 + 1e-13 * rng.standard_normal(mesh.vertices.shape)), mesh.faces, "u")
        again = decompose([moved])
        assert len(again) == len(pieces)
        for a, b in zip(again, pieces):  # the same solids (qhull may list a point on a face or not)
            assert np.allclose(a.min(axis=0), b.min(axis=0), atol=1e-9)
            assert np.allclose(a.max(axis=0), b.max(axis=0), atol=1e-9)
            assert abs(ConvexHull(a).volume - ConvexHull(b).volume) < 1e-12
    assert all(ConvexHull(p).volume > 1e-12 for p in pieces)  # no flat piece
    from laban.backends.pieces import _hull

    square = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0.1, 0.1, 0]], float)
    for z in (0.0, 1e-13, -1e-11):  # qhull rejects the exact square, not the bits beside it
        assert _hull(square + np.array([[0, 0, 0]] * 3 + [[0, 0, z]])) is None


def test_a_convex_mesh_keeps_its_one_hull():
    V, F = _box([0, 0, 0], [0.4, 0.3, 0.2])
    assert decompose([LinkMesh(V, F, "box")]) is None
    assert decompose([LinkMesh(V, np.zeros((0, 3), int), "cloud")]) is None  # no triangles: no inside


def _write_stl(path, mesh: LinkMesh):
    tri = mesh.vertices[mesh.faces]
    with open(path, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(tri)))
        for t in tri:
            f.write(struct.pack("<3f", 0, 0, 0) + struct.pack("<9f", *t.ravel()) + b"\0\0")


def test_verifier_and_compiler_collide_the_same_pieces(tmp_path, monkeypatch):
    """Pepper with a U-shaped tray (one STL mesh) fixed to its torso and `[collision]
    geometry = "hull"`: the verifier's MuJoCo model carries one geom per piece of the tray,
    and the compiler's contact model queries that same model (the same meshes)."""
    pytest.importorskip("mujoco")
    from laban.backends.contact import contact_model_for
    from laban.backends.robots import get_robot
    from laban.backends.simmodel import build_model, piece_links, sim_model_for

    monkeypatch.setenv("LABAN_CACHE_DIR", str(tmp_path / "cache"))
    _write_stl(tmp_path / "u.stl", _u_shape())
    src = ROOT / "backends" / "robots" / "pepper"
    text = (src / "pepper.urdf").read_text()
    tray = (f'<link name="tray"><collision><geometry><mesh filename="{tmp_path / "u.stl"}"/></geometry></collision></link>'
            '<joint name="tray_fixed" type="fixed"><parent link="torso"/><child link="tray"/>'
            '<origin xyz="0.4 -0.25 -0.6"/></joint></robot>')
    (tmp_path / "pepper.urdf").write_text(text.replace("</robot>", tray))
    toml = (src / "robot.toml").read_text().replace('name = "pepper"', 'name = "traybot"\nstrip_meshes = true')
    (tmp_path / "robot.toml").write_text(toml + '\n[collision]\ngeometry = "hull"\n')
    robot = get_robot(tmp_path / "robot.toml")
    pieces = piece_links(robot)
    assert set(pieces) == {"tray"} and len(pieces["tray"]) >= 2
    sm = build_model(robot)
    assert "1 link in convex pieces" in sm.geometry
    assert sum(b == "tray" for b in sm.geom_body) == len(pieces["tray"])
    cm = contact_model_for(robot, list(robot.joints))
    shared = sim_model_for(robot).model
    assert cm.m.ngeom == shared.ngeom == sm.model.ngeom
    assert np.array_equal(cm.m.mesh_vert, sm.model.mesh_vert) and np.array_equal(cm.m.geom_dataid, sm.model.geom_dataid)


def test_the_hull_size_answer_is_cached_beside_the_pieces(tmp_path, monkeypatch):
    """link_pieces asks each mesh link whether its hull is big enough to cut once per mesh
    set: the answer (the hull's volume against MIN_HULL_VOLUME) is written to the cache and
    read back by the next model instead of computing the hull again."""
    from scipy.spatial import ConvexHull

    from laban.backends import pieces as P

    monkeypatch.setenv("LABAN_CACHE_DIR", str(tmp_path))
    small = LinkMesh(*_box([0, 0, 0], [0.05, 0.05, 0.05]), "small-box")
    big = _u_shape()
    assert ConvexHull(small.vertices).volume < P.MIN_HULL_VOLUME < ConvexHull(big.vertices).volume
    got = P.link_pieces({"s": [small], "b": [big]}, ["s", "b"])
    assert set(got) == {"b"} and len(got["b"]) >= 2
    files = {p.name: p.read_text() for p in P.pieces_cache_dir().glob("*.size")}
    assert sorted(files.values()) == ["big", "small"]
    size_small = P.pieces_cache_dir() / f"{P._cache_key([small])}.size"
    assert size_small.read_text() == "small"
    npz = size_small.with_suffix(".npz")
    assert not npz.exists()  # a small link is never decomposed
    size_small.write_text("big")  # the cache is what the next call believes: now the box is decomposed
    assert set(P.link_pieces({"s": [small], "b": [big]}, ["s", "b"])) == {"b"}  # (a box's one hull is faithful)
    assert npz.exists()
    size_small.write_text("garbage")  # an unreadable answer is measured again
    assert set(P.link_pieces({"s": [small]}, ["s"])) == set()
    assert size_small.read_text() == "small"
