"""Where a URDF's ``package://`` mesh URIs resolve (backends/robots/packages.py), and what
`laban robots init` says when they do not."""

from __future__ import annotations

import re
import shutil

import pytest

from laban.backends.capsules import link_clouds
from laban.backends.robots.packages import find_package, resolve_uri, search_dirs, unresolved_meshes

STL = """solid t
facet normal 0 0 1
outer loop
vertex 0 0 0
vertex 0.1 0 0
vertex 0 0.1 0
endloop
endfacet
facet normal 0 0 1
outer loop
vertex 0 0 0.1
vertex 0.1 0 0.1
vertex 0 0.1 0.1
endloop
endfacet
endsolid t
"""


def _urdf(uri: str) -> str:
    return (f'<robot name="r">\n  <link name="a">\n    <collision><geometry><mesh filename="{uri}"/></geometry>'
            '</collision>\n  </link>\n</robot>\n')


def _package(root, folder: str, name: str | None = None):
    """A package folder with urdf/r.urdf naming its mesh through package://NAME/."""
    pkg = root / folder
    (pkg / "meshes").mkdir(parents=True)
    (pkg / "urdf").mkdir()
    (pkg / "meshes" / "a.stl").write_text(STL)
    if name is not None:
        (pkg / "package.xml").write_text(f"<package format='3'>\n  <name>{name}</name>\n</package>\n")
    urdf = pkg / "urdf" / "r.urdf"
    urdf.write_text(_urdf(f"package://{name or folder}/meshes/a.stl"))
    return pkg, urdf


def test_a_urdf_inside_its_package_finds_its_meshes(tmp_path, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    pkg, urdf = _package(tmp_path / "ws" / "src", "my_robot_description")
    assert find_package("my_robot_description", urdf) == pkg
    assert resolve_uri("package://my_robot_description/meshes/a.stl", urdf) == pkg / "meshes" / "a.stl"
    assert unresolved_meshes(urdf) == []
    assert set(link_clouds(urdf, {})) == {"a"}  # the contact model reads it
    assert str(pkg.parent) in search_dirs(urdf)  # and pinocchio's reader is told where


def test_package_xml_names_a_package_in_another_folder(tmp_path, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    pkg, urdf = _package(tmp_path, "checkout-2024", name="robo_description")
    assert find_package("robo_description", urdf) == pkg


def test_ros_package_path_and_unresolved_meshes(tmp_path, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    pkg, _ = _package(tmp_path / "share", "arm_description")
    elsewhere = tmp_path / "exports" / "r.urdf"
    elsewhere.parent.mkdir()
    elsewhere.write_text(_urdf("package://arm_description/meshes/a.stl"))
    assert unresolved_meshes(elsewhere) == ["package://arm_description/meshes/a.stl"]
    assert link_clouds(elsewhere, {}) == {}
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "share"))
    assert find_package("arm_description", elsewhere) == pkg
    assert unresolved_meshes(elsewhere) == []


def test_init_says_which_meshes_it_could_not_read(tmp_path, monkeypatch):
    from laban.backends.robots.description import example_robot_data_dir
    from laban.backends.robots.init import init_robot

    try:
        src = example_robot_data_dir() / "ur_description" / "urdf" / "ur5_robot.urdf"
    except Exception:  # noqa: BLE001
        pytest.skip("example-robot-data is not installed")
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.setenv("LABAN_CACHE_DIR", str(tmp_path / "cache"))
    text = re.sub(r"package://example-robot-data/robots/ur_description", "package://myur_description",
                  src.read_text())
    lone = tmp_path / "ur5.urdf"
    lone.write_text(text)
    rep = init_robot(lone, tmp_path / "lone")
    said = " ".join(rep.check)
    assert "collision mesh file(s) not found" in said and "`myur_description`" in said, said
    # the same URDF inside its package folder: the meshes read, the hulls used
    pkg = tmp_path / "ws" / "myur_description"
    (pkg / "urdf").mkdir(parents=True)
    shutil.copytree(src.parent.parent / "meshes", pkg / "meshes")
    (pkg / "urdf" / "ur5.urdf").write_text(text)
    rep = init_robot(pkg / "urdf" / "ur5.urdf", tmp_path / "inpkg")
    assert not any("not found" in c for c in rep.check), rep.check
    assert 'geometry = "hull"' in (tmp_path / "inpkg" / "robot.toml").read_text()


def test_init_names_mesh_files_it_cannot_read(tmp_path, monkeypatch):
    from laban.backends.robots.init import _missing_meshes

    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    (tmp_path / "a.glb").write_bytes(b"glTF")
    (tmp_path / "b.stl").write_text(STL)
    urdf = tmp_path / "r.urdf"
    urdf.write_text(_urdf("a.glb").replace("</robot>", '  <link name="b"><collision><geometry>'
                                           '<mesh filename="b.stl"/></geometry></collision></link>\n</robot>'))
    said = _missing_meshes(urdf)
    assert len(said) == 1 and "1 collision mesh file(s) could not be read (e.g. `a.glb`" in said[0], said


def test_a_relative_file_uri_is_relative_to_the_urdf(tmp_path, monkeypatch):
    """gym-ignition-models' iCub writes ``file://meshes/simmechanics/x.stl`` (Gazebo-style):
    it was read from the working directory, so init found none of its 37 meshes and fell
    back to capsules; the text placo and MuJoCo load must name the same file."""
    from laban.backends.robots.description import absolute_meshes

    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.chdir(tmp_path.parent)
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "a.stl").write_text(STL)
    urdf = tmp_path / "r.urdf"
    urdf.write_text(_urdf("file://meshes/a.stl"))
    assert resolve_uri("file://meshes/a.stl", urdf) == tmp_path / "meshes" / "a.stl"
    assert resolve_uri(f"file://{tmp_path}/meshes/a.stl", urdf) == tmp_path / "meshes" / "a.stl"
    assert unresolved_meshes(urdf) == []
    assert set(link_clouds(urdf, {})) == {"a"}
    text = absolute_meshes(urdf.read_text(), tmp_path)
    assert f'filename="{tmp_path / "meshes" / "a.stl"}"' in text, text
    absolute = _urdf(f"file://{tmp_path}/meshes/a.stl")
    assert absolute_meshes(absolute, tmp_path) == absolute  # an absolute file:// stays as written
