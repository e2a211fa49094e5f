"""Capsules fitted to collision meshes: readers and the fit on known shapes."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from laban.backends.capsules import _fit, fit_capsules, read_mesh_vertices


def _cylinder(r=0.04, h=0.2, n=400, seed=0):
    rng = np.random.default_rng(seed)
    a = rng.uniform(0, 2 * np.pi, n)
    z = rng.uniform(0, h, n)
    return np.c_[r * np.cos(a), r * np.sin(a), z]


def test_fit_recovers_a_cylinder_along_z():
    cap = _fit("arm", _cylinder())
    p0, p1 = np.array(cap.p0), np.array(cap.p1)
    axis = (p1 - p0) / np.linalg.norm(p1 - p0)
    assert abs(abs(axis[2]) - 1) < 1e-3
    assert cap.radius == pytest.approx(0.04, rel=0.06)
    assert sorted([p0[2], p1[2]]) == pytest.approx([0.04, 0.16], abs=0.01)  # ends pulled in by r


def test_binary_stl_and_urdf_origin(tmp_path):
    tri = _cylinder(n=300).reshape(-1, 3, 3)
    stl = tmp_path / "arm.STL"
    with open(stl, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(tri)))
        for t in tri:
            f.write(struct.pack("<3f", 0, 0, 0) + struct.pack("<9f", *t.ravel()) + b"\0\0")
    assert read_mesh_vertices(stl).shape == (300, 3)
    urdf = tmp_path / "r.urdf"
    urdf.write_text('<robot name="r"><link name="arm"><collision><origin xyz="0 0 -0.1" rpy="1.5707963 0 0"/>'
                    '<geometry><mesh filename="arm.STL" scale="2 2 2"/></geometry></collision></link></robot>')
    cap = fit_capsules(urdf, {})["arm"]
    axis = np.subtract(cap.p1, cap.p0)
    assert abs(axis[2]) < 0.05 * np.linalg.norm(axis)  # rolled 90 deg about x: along y now
    assert cap.radius == pytest.approx(0.08, rel=0.1)  # scaled x2


def test_collada_unit_node_scale_and_y_up(tmp_path):
    pts = _cylinder(n=120)
    dae = tmp_path / "a.dae"
    arr = " ".join(f"{x:.6f}" for x in pts.ravel())
    dae.write_text(f"""<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
 <asset><unit meter="0.5"/><up_axis>Y_UP</up_axis></asset>
 <library_geometries><geometry id="g"><mesh>
  <source id="g-pos"><float_array id="g-arr" count="{pts.size}">{arr}</float_array></source>
  <vertices id="g-v"><input semantic="POSITION" source="#g-pos"/></vertices>
 </mesh></geometry></library_geometries>
 <library_visual_scenes><visual_scene id="s"><node id="n"><scale>2 2 2</scale>
  <instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
</COLLADA>""")
    v = read_mesh_vertices(dae)
    assert v.shape == (120, 3)
    # unit 0.5 x node scale 2 = 1; Y_UP: the file's z axis becomes -y
    assert np.allclose(v[:, 1], -pts[:, 2], atol=1e-5) and np.allclose(v[:, 2], pts[:, 1], atol=1e-5)


def test_unreadable_mesh_gives_nothing(tmp_path):
    bad = tmp_path / "x.stl"
    bad.write_bytes(b"garbage")
    assert read_mesh_vertices(bad).shape == (0, 3)
    assert read_mesh_vertices(tmp_path / "missing.dae").shape == (0, 3)


PLY_HEAD = ("ply\nformat {fmt} 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
            "property uchar red\nelement face {nf}\nproperty list uchar int vertex_indices\nend_header\n")
TETRA = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]])


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
@pytest.mark.parametrize("faces", [[[0, 1, 2], [0, 1, 3]], [[0, 1, 2], [0, 2, 3, 1]]])  # triangles; a quad too
def test_ply_vertices_and_faces(tmp_path, fmt, faces):
    import struct

    from laban.backends.capsules import read_mesh

    head = PLY_HEAD.format(fmt=fmt, nf=len(faces)).encode()
    if fmt == "ascii":
        body = "".join(f"{x} {y} {z} 9\n" for x, y, z in TETRA) + "".join(
            f"{len(f)} {' '.join(map(str, f))}\n" for f in faces)
        data = head + body.encode()
    else:
        o = "<" if fmt == "binary_little_endian" else ">"
        data = head + b"".join(struct.pack(o + "fffB", *v, 9) for v in TETRA) + b"".join(
            struct.pack(o + "B" + "i" * len(f), len(f), *f) for f in faces)
    ply = tmp_path / "m.ply"
    ply.write_bytes(data)
    v, f = read_mesh(ply)
    fans = [(fc[0], fc[k], fc[k + 1]) for fc in faces for k in range(1, len(fc) - 1)]
    assert np.allclose(v, TETRA, atol=1e-7) and [tuple(t) for t in f.tolist()] == fans
    ply.write_bytes(data[: len(head) + 5])  # cut short: nothing, not an exception
    assert read_mesh_vertices(ply).shape == (0, 3)


def _y_up_dae(path, pts):
    arr = " ".join(f"{x:.6f}" for x in pts.ravel())
    path.write_text(f"""<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
 <asset><up_axis>Y_UP</up_axis></asset>
 <library_geometries><geometry id="g"><mesh>
  <source id="g-pos"><float_array id="g-arr" count="{pts.size}">{arr}</float_array></source>
  <vertices id="g-v"><input semantic="POSITION" source="#g-pos"/></vertices>
 </mesh></geometry></library_geometries>
 <library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#g"/></node></visual_scene>
 </library_visual_scenes>
</COLLADA>""")


def test_y_up_collision_mesh_follows_the_links_visual_mesh(tmp_path):
    """A Y_UP COLLADA collision mesh is turned Y to Z, unless the link's visual mesh in a
    format without an up axis (STL) lies along the file's coordinates as they are (TIAGo's
    arm_*_collision.dae: Y_UP declared, drawn Z-up)."""
    from laban.backends.capsules import link_clouds

    pts = _cylinder(r=0.03, h=0.3, n=120)  # along the file's z
    _y_up_dae(tmp_path / "arm_collision.dae", pts)
    tri = pts[:120].reshape(-1, 3, 3)
    with open(tmp_path / "arm.stl", "wb") as f:  # the visual, drawn along z as well
        f.write(b"\0" * 80 + struct.pack("<I", len(tri)))
        for t in tri:
            f.write(struct.pack("<3f", 0, 0, 0) + struct.pack("<9f", *t.ravel()) + b"\0\0")
    _y_up_dae(tmp_path / "arm_visual.dae", pts)
    col = '<collision><geometry><mesh filename="arm_collision.dae"/></geometry></collision>'
    for visual, along_z in (("arm.stl", True), ("arm_visual.dae", False), (None, False)):
        vis = f'<visual><geometry><mesh filename="{visual}"/></geometry></visual>' if visual else ""
        urdf = tmp_path / "r.urdf"
        urdf.write_text(f'<robot name="r"><link name="arm">{vis}{col}</link></robot>')
        ext = np.ptp(link_clouds(urdf, {})["arm"], axis=0)
        assert (int(np.argmax(ext)) == 2) == along_z, (visual, ext)


def test_package_uri_with_an_empty_authority(tmp_path):
    """`package:///NAME/file` (three slashes, as TALOS's talos_full_v2 writes most of its
    meshes) is the file `package://NAME/file` names: before, 45 of its 47 mesh links had
    no readable mesh, and `robots init` fell back to capsules (81/92 verified, 7 `shape`;
    92/92 with the meshes read)."""
    from laban.backends.capsules import _resolve

    roots = {"pkg": tmp_path}
    urdf = tmp_path / "robot.urdf"
    assert _resolve("package://pkg/meshes/a.stl", urdf, roots) == tmp_path / "meshes/a.stl"
    assert _resolve("package:///pkg/meshes/a.stl", urdf, roots) == tmp_path / "meshes/a.stl"
    assert _resolve("package://other/a.stl", urdf, roots) is None
