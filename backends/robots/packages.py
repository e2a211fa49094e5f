"""Where a URDF's mesh URIs point: ``package://NAME/...``, ``file://...`` and paths
relative to the URDF.

A robot a user brings is usually a ROS package checked out somewhere (``my_robot_description/
urdf/robot.urdf`` beside ``my_robot_description/meshes/``), or an exporter's folder whose
URIs name a package that was never installed. ``package://NAME`` resolves, in this order:

1. example-robot-data (the bundled robots' models), when installed;
2. the folders of ``ROS_PACKAGE_PATH`` (a folder named NAME, or one whose ``package.xml``
   says ``<name>NAME</name>``, up to two levels down), as ROS itself resolves them;
3. the URDF's own surroundings: an ancestor folder named NAME or holding NAME's
   ``package.xml``, or a folder NAME beside one of them (a workspace's ``src/``).

Nothing is downloaded or guessed beyond that: an unresolved URI stays unresolved and
``unresolved_meshes`` lists it, so ``laban robots init`` can say which meshes it could not
read instead of silently falling back to capsules.
"""

from __future__ import annotations

import functools
import os
import re
from pathlib import Path

from laban.backends.robots.urdfxml import parse_urdf

__all__ = ["example_robot_data_root", "find_package", "resolve_uri", "file_uri_path", "mesh_uris", "unresolved_meshes", "search_dirs", "ANCESTOR_LEVELS"]

ANCESTOR_LEVELS = 4  # how far above the URDF a package folder is looked for
_NAME = re.compile(r"<name>\s*([^<\s]+)\s*</name>")


def _package_xml_name(folder: Path) -> str | None:
    try:
        m = _NAME.search((folder / "package.xml").read_text(encoding="utf-8", errors="replace"))
    except OSError:
        return None
    return m.group(1) if m else None


def _is_package(folder: Path, name: str) -> bool:
    return folder.is_dir() and (folder.name == name or _package_xml_name(folder) == name)


def _below(top: Path, name: str, depth: int) -> Path | None:
    """A folder at most ``depth`` levels below ``top`` that is package ``name``."""
    if _is_package(top, name):
        return top
    if depth <= 0:
        return None
    direct = top / name
    if direct.is_dir():
        return direct
    try:
        subs = sorted(p for p in top.iterdir() if p.is_dir() and not p.name.startswith("."))
    except OSError:
        return None
    for sub in subs:
        if _package_xml_name(sub) == name:
            return sub
    for sub in subs:
        hit = _below(sub, name, depth - 1) if depth > 1 else None
        if hit is not None:
            return hit
    return None


def example_robot_data_root() -> Path | None:
    """The folder ``package://example-robot-data/`` names (None: not installed)."""
    try:
        from laban.backends.robots.description import example_robot_data_dir

        return example_robot_data_dir().parent
    except Exception:  # noqa: BLE001 - not installed: an ordinary unresolved package
        return None


@functools.lru_cache(maxsize=256)
def _find(name: str, urdf_dir: str, ros_package_path: str) -> Path | None:
    hit = example_robot_data_root() if name == "example-robot-data" else None
    if hit is not None:
        return hit
    for top in filter(None, ros_package_path.split(os.pathsep)):
        hit = _below(Path(top), name, 2)
        if hit is not None:
            return hit
    here = Path(urdf_dir)
    for anc in [here, *here.parents][:ANCESTOR_LEVELS + 1]:
        if _is_package(anc, name):
            return anc
        if (anc / name).is_dir():
            return anc / name
    return None


def find_package(name: str, urdf_path: Path) -> Path | None:
    """The folder of ROS package ``name`` as seen from ``urdf_path`` (None: not found)."""
    return _find(name, str(Path(urdf_path).resolve().parent), os.environ.get("ROS_PACKAGE_PATH", ""))


def resolve_uri(filename: str, urdf_path: Path) -> Path | None:
    """The file a mesh URI names, or None when its package cannot be found.

    ``package:///NAME/...`` (an empty authority, as some exporters write: TALOS's
    talos_full_v2 for most of its meshes) names the same file as ``package://NAME/...``."""
    if filename.startswith("package://"):
        pkg, _, rest = filename[len("package://"):].lstrip("/").partition("/")
        root = find_package(pkg, urdf_path)
        return root / rest if root is not None else None
    if filename.startswith("file://"):
        return file_uri_path(filename[len("file://"):], urdf_path)
    return (Path(urdf_path).parent / filename).resolve()


def file_uri_path(rest: str, urdf_path: Path) -> Path:
    """The file ``file://REST`` names: ``file:///abs/x.stl`` is ``/abs/x.stl``; a relative
    ``file://meshes/x.stl`` (Gazebo-style exports, e.g. gym-ignition's iCub) is relative to the
    URDF's folder, as a bare relative name is, not to the working directory."""
    p = Path(rest)
    return p if p.is_absolute() else (Path(urdf_path).parent / p).resolve()


def mesh_uris(urdf_path: Path, kinds: tuple[str, ...] = ("collision",)) -> dict[str, Path | None]:
    """Each distinct mesh URI of the URDF's ``kinds`` elements -> the readable file it
    names (None: no such file)."""
    out: dict[str, Path | None] = {}
    for link in parse_urdf(urdf_path).findall("link"):
        for kind in kinds:
            for el in link.findall(kind):
                mesh = el.find("geometry/mesh")
                uri = mesh.get("filename", "") if mesh is not None else None
                if uri is not None and uri not in out:
                    p = resolve_uri(uri, urdf_path)
                    out[uri] = p if p is not None and p.is_file() else None
    return out


def unresolved_meshes(urdf_path: Path, kinds: tuple[str, ...] = ("collision",)) -> list[str]:
    """The distinct mesh URIs of the URDF's ``kinds`` elements that name no readable file."""
    return [uri for uri, p in mesh_uris(urdf_path, kinds).items() if p is None]


_PACKAGE_URI = re.compile(r'filename\s*=\s*"package://+([^/"]+)/')


def search_dirs(urdf_path: Path) -> list[str]:
    """Folders in which ``package://NAME/rest`` is ``FOLDER/NAME/rest`` for every package
    the URDF names that :func:`find_package` finds in a folder called NAME: the
    ``package_dirs`` pinocchio's URDF reader takes."""
    text = Path(urdf_path).read_text(encoding="utf-8", errors="replace")
    out: list[str] = []
    for name in dict.fromkeys(_PACKAGE_URI.findall(text)):
        root = find_package(name, urdf_path)
        if root is not None and root.name == name and str(root.parent) not in out:
            out.append(str(root.parent))
    return out
