"""A URDF's kinematic tree, read with ``xml.etree`` and posed with numpy.

What ``laban robots inspect`` prints and what ``laban robots init`` reasons about: links
(mass, collision shapes), joints (type, parent, child, origin, axis, limits, effort) and the
world pose of every link at a configuration (q = 0 unless given). No placo, no pinocchio:
a model that they would reject still gets inspected, with a located error for what is
wrong with it.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import xml.parsers.expat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from laban.backends.robots.description import degenerate_shape, joint_limits
from laban.backends.robots.mobilebase import base_joints
from laban.lang.errors import Diagnostic, LabanError, Severity

__all__ = ["Link", "Joint", "UrdfTree", "read_tree", "rpy_matrix"]

_ACTUATED = ("revolute", "continuous", "prismatic")
# what URDF defines (and pinocchio's urdfdom reads): anything else fails to load there
JOINT_TYPES = (*_ACTUATED, "fixed", "floating", "planar")
GEOMETRY_TYPES = ("box", "cylinder", "sphere", "mesh")


@dataclass(frozen=True)
class Link:
    name: str
    mass: float
    shapes: tuple[str, ...]  # collision shapes: "box", "sphere", "cylinder", "capsule", "mesh"
    inertia_ok: bool = True  # principal moments positive and satisfying the triangle inequality
    inertia_note: str = ""


@dataclass(frozen=True)
class Joint:
    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float
    upper: float
    velocity: float
    effort: float
    mimic: str | None = None
    line: int = 0

    @property
    def actuated(self) -> bool:
        return self.type in _ACTUATED and self.mimic is None


def rpy_matrix(rpy) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _vec(s: str | None, default: tuple[float, float, float], what: str = "") -> tuple[float, float, float]:
    if not s:
        return default
    parts = s.split()
    try:
        if len(parts) != 3:
            raise ValueError
        v = (float(parts[0]), float(parts[1]), float(parts[2]))
    except ValueError:
        # URDF vectors are three numbers separated by spaces; pinocchio and MuJoCo refuse
        # anything else (a comma: ARMAR-6's `rpy="1.5707963, 1.3089969 1.5707963"`)
        raise ValueError(f"{what + ' ' if what else ''}{s!r} is not three numbers separated by spaces"
                         " (pinocchio and MuJoCo read no other form)") from None
    if not all(math.isfinite(x) for x in v):  # nan / inf: every pose below it would be nan
        raise ValueError(f"{what + ' ' if what else ''}{s!r} is not three finite numbers")
    return v


def _axis_rot(axis: np.ndarray, a: float) -> np.ndarray:
    x, y, z = axis
    c, s = math.cos(a), math.sin(a)
    C = 1 - c
    return np.array([[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                     [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                     [z * x * C - y * s, z * y * C + x * s, c + z * z * C]])


@dataclass
class UrdfTree:
    """Links and joints of a model, with parent/children maps and forward kinematics."""

    path: Path
    name: str
    links: dict[str, Link]
    joints: dict[str, Joint]
    root: str
    children: dict[str, list[Joint]] = field(default_factory=dict)
    parent_joint: dict[str, Joint] = field(default_factory=dict)

    @property
    def actuated(self) -> list[Joint]:
        return [j for j in self.joints.values() if j.actuated]

    def poses(self, q: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
        """World (root) 4x4 pose of every link and joint frame at ``q`` (others 0)."""
        q = q or {}
        out: dict[str, np.ndarray] = {self.root: np.eye(4)}
        stack = [self.root]
        while stack:
            ln = stack.pop()
            T = out[ln]
            for j in self.children.get(ln, ()):
                Tj = np.eye(4)
                Tj[:3, :3] = rpy_matrix(j.rpy)
                Tj[:3, 3] = j.xyz
                Tj = T @ Tj
                out.setdefault(j.name, Tj)
                v = float(q.get(j.name, 0.0))
                M = np.eye(4)
                ax = np.asarray(j.axis, float)
                if j.type in ("revolute", "continuous") and v:
                    M[:3, :3] = _axis_rot(ax, v)
                elif j.type == "prismatic" and v:
                    M[:3, 3] = ax * v
                out[j.child] = Tj @ M
                stack.append(j.child)
        return out

    def chain(self, link: str) -> list[Joint]:
        """Joints from the root down to ``link``, root first."""
        out = []
        while link in self.parent_joint:
            j = self.parent_joint[link]
            out.append(j)
            link = j.parent
        return out[::-1]

    def subtree_links(self, link: str) -> list[str]:
        out, stack = [], [link]
        while stack:
            ln = stack.pop()
            out.append(ln)
            stack.extend(j.child for j in self.children.get(ln, ()))
        return out

    def subtree_joints(self, link: str) -> list[Joint]:
        return [self.parent_joint[ln] for ln in self.subtree_links(link) if ln in self.parent_joint and ln != link]


def _fail(path: Path, line: int, msg: str, hint: str | None = None) -> LabanError:
    where = f"{path}:{line}" if line else str(path)
    return LabanError(Diagnostic("ROB-E003", Severity.ERROR, f"{where}: {msg}", hint=hint))


def _inertia_check(inertial) -> tuple[bool, str]:
    """Whether the inertia tensor has positive principal moments satisfying the triangle
    inequality (MuJoCo rejects others)."""
    if inertial is None:
        return True, ""
    m = inertial.find("mass")
    mass = float(m.get("value", "0")) if m is not None else 0.0
    it = inertial.find("inertia")
    if it is None or mass <= 0:
        return True, ""
    g = {k: float(it.get(k, "0")) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
    I = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]], [g["ixz"], g["iyz"], g["izz"]]])
    ev = np.linalg.eigvalsh(I)
    if ev[0] <= 0:
        return False, f"inertia has a non-positive principal moment ({ev[0]:.3g})"
    if ev[0] + ev[1] < ev[2] * (1 - 1e-6):
        return False, "inertia violates the triangle inequality"
    return True, ""


XACRO_NS = "{http://www.ros.org/wiki/xacro}"  # the tag's prefix when read with namespaces
_FORMAT_HINTS = {
    "sdf": "laban reads URDF; convert the SDF first (e.g. `gz sdf -p` gives SDF, ROS's `sdformat_urdf` a URDF)",
    "mujoco": "laban reads URDF, not MJCF; export the robot's URDF (MuJoCo converts URDF to MJCF, not back)",
}


def _reject_xacro(path: Path, root, lines: dict) -> None:
    """A xacro file (macros, properties, ``${...}`` expressions) is not yet a URDF: the
    tree read from it would be missing every macro's links and joints, and init would
    report "no arm" instead of the real cause."""
    for el in root.iter():
        tag = el.tag.replace(XACRO_NS, "xacro:") if isinstance(el.tag, str) else ""
        unexpanded = next((v for v in el.attrib.values() if "${" in v or "$(" in v), None)
        if tag.startswith("xacro:") or unexpanded is not None:
            what = f"<{tag}>" if tag.startswith("xacro:") else f"the expression {unexpanded!r}"
            out = path.name.removesuffix(".xacro") if path.name.endswith(".urdf.xacro") else f"{path.stem}_expanded.urdf"
            raise _fail(path, lines.get(id(el), 0), f"{what}: this is a xacro file, not yet a URDF",
                        hint=f"expand it first: `xacro {path.name} > {out}` "
                             "(ROS's xacro, or `pip install xacro`), then give laban the .urdf")


def read_tree(path: str | Path, text: str | None = None) -> UrdfTree:
    """Parse a URDF into a :class:`UrdfTree`; a located ROB-E003 error for a bad file."""
    path = Path(path)
    try:
        if text is None:
            text = path.read_text()
        root, lines = _parse_with_lines(text)
    except OSError as e:
        raise _fail(path, 0, f"cannot read the robot model: {e.strerror or e}") from None
    except xml.parsers.expat.ExpatError as e:
        raise _fail(path, e.lineno, f"not valid XML: {xml.parsers.expat.ErrorString(e.code)} (column {e.offset + 1})") from None
    if root.tag != "robot":
        raise _fail(path, 1, f"the root element is <{root.tag}>, expected <robot>", hint=_FORMAT_HINTS.get(root.tag))
    _reject_xacro(path, root, lines)
    links: dict[str, Link] = {}
    for ln in root.findall("link"):
        link = _read_link(path, ln, lines.get(id(ln), 0))
        if link.name in links:  # else "0 root links", or a tree missing a branch
            raise _fail(path, lines.get(id(ln), 0), f"link {link.name!r} is defined twice")
        links[link.name] = link
    joints: dict[str, Joint] = {}
    base = base_joints(root)  # a mobile base drawn as joints: welded, as the loaders get it
    for j in root.findall("joint"):
        joint = _read_joint(path, j, lines.get(id(j), 0), links, welded=j.get("name") in base)
        if joint.name in joints:
            raise _fail(path, joint.line, f"joint {joint.name!r} is defined twice")
        joints[joint.name] = joint
    _check_mimics(path, joints)
    children: dict[str, list[Joint]] = {}
    parent_joint: dict[str, Joint] = {}
    for j in joints.values():
        if j.child in parent_joint:
            raise _fail(path, j.line, f"link {j.child!r} has two parent joints "
                        f"({parent_joint[j.child].name!r} and {j.name!r})")
        parent_joint[j.child] = j
        children.setdefault(j.parent, []).append(j)
    if not links:
        raise _fail(path, 1, "the model defines no <link>")
    roots = [ln for ln in links if ln not in parent_joint]
    if len(roots) != 1:
        raise _fail(path, 0, f"the model must be one tree: {len(roots)} root links ({', '.join(roots[:5])})")
    return UrdfTree(path, root.get("name", path.stem), links, joints, roots[0], children, parent_joint)


def _check_mimics(path: Path, joints: dict[str, Joint]) -> None:
    """Mimic joints form no cycle. (A mimic of a joint the model does not define is read as
    the loaders read it, a joint laban does not drive: alex_psyonic_hands' fingers mimic
    `index_q1` where the model has `Left_index_q1`.)"""
    for j in joints.values():
        seen, k = [j.name], j
        while k.mimic is not None and k.mimic in joints:
            k = joints[k.mimic]
            if k.name in seen:
                raise _fail(path, j.line, f"joint {j.name!r}: mimic joints follow each other in a cycle "
                            f"({' -> '.join(seen + [k.name])})", hint="one joint of the cycle must be driven")
            seen.append(k.name)


def _read_link(path: Path, ln, line: int) -> Link:
    name = ln.get("name")
    if not name:
        raise _fail(path, line, "a <link> without a name")
    inertial = ln.find("inertial")
    m = inertial.find("mass") if inertial is not None else None
    shapes = []
    for kind in ("collision", "visual"):
        for c in ln.findall(kind):
            geo = c.find("geometry")
            if geo is None or not len(geo):
                continue
            if geo[0].tag not in GEOMETRY_TYPES:
                raise _fail(path, line, f"link {name!r}: <{kind}> geometry <{geo[0].tag}> is not one of URDF's "
                            f"({', '.join(GEOMETRY_TYPES)}); the model cannot be loaded",
                            hint="replace it by a cylinder or a mesh (a capsule is a simulator's extension)")
            if kind == "collision" and not degenerate_shape(ET.tostring(geo[0], encoding="unicode")):
                shapes.append(geo[0].tag)  # a zero-size primitive is no shape (the loaders drop it)
    try:
        mass = float(m.get("value", "0")) if m is not None else 0.0
        ok, note = _inertia_check(inertial)
    except ValueError:
        raise _fail(path, line, f"link {name!r}: a number of its <inertial> is not a number") from None
    if not mass >= 0 or not math.isfinite(mass):  # (nan too) gravity would pull it up, or nowhere
        raise _fail(path, line, f"link {name!r}: <mass value={m.get('value')!r}> is not a mass (a finite number >= 0)")
    return Link(name, mass, tuple(shapes), ok, note)


def _read_joint(path: Path, j, line: int, links: dict[str, Link], welded: bool = False) -> Joint:
    name, typ = j.get("name"), ("fixed" if welded else j.get("type", ""))
    if not name:
        raise _fail(path, line, "a <joint> without a name")
    if typ not in JOINT_TYPES:
        raise _fail(path, line, f"joint {name!r} has type {typ!r}, which URDF does not define "
                    f"({', '.join(JOINT_TYPES)}); the model cannot be loaded",
                    hint="a ball joint is three revolute joints on massless links between the two bodies"
                    if typ in ("spherical", "ball") else None)
    par, chi = j.find("parent"), j.find("child")
    if par is None or chi is None:
        raise _fail(path, line, f"joint {name!r} needs <parent link=...> and <child link=...>")
    pl, cl = par.get("link", ""), chi.get("link", "")
    for ln in (pl, cl):
        if ln not in links:
            raise _fail(path, line, f"joint {name!r} names link {ln!r}, which the model does not define")
    org, ax, lim, mim = j.find("origin"), j.find("axis"), j.find("limit"), j.find("mimic")
    try:
        xyz = _vec(org.get("xyz") if org is not None else None, (0.0, 0.0, 0.0), "<origin xyz>")
        rpy = _vec(org.get("rpy") if org is not None else None, (0.0, 0.0, 0.0), "<origin rpy>")
        axis = _vec(ax.get("xyz") if ax is not None else None, (1.0, 0.0, 0.0), "<axis xyz>")
        lo, hi, vel, eff = joint_limits(typ, None if welded else lim)
    except ValueError as e:
        raise _fail(path, line, f"joint {name!r}: {e}") from None
    n = math.sqrt(sum(a * a for a in axis))
    if typ in _ACTUATED and n < 1e-9:
        raise _fail(path, line, f"joint {name!r} has a zero axis")
    axis = tuple(a / n for a in axis) if n > 1e-9 else axis
    return Joint(name, typ, pl, cl, xyz, rpy, axis, lo, hi, vel, eff,  # type: ignore[arg-type]
                 mim.get("joint") if mim is not None else None, line)


def _parse_with_lines(text: str):
    """ElementTree of ``text`` and the source line of each element (by id)."""
    p = xml.parsers.expat.ParserCreate()
    b = ET.TreeBuilder()
    lines: dict[int, int] = {}

    def start(tag, attrs):
        lines[id(b.start(tag, attrs))] = p.CurrentLineNumber

    p.StartElementHandler = start
    p.EndElementHandler = b.end
    p.CharacterDataHandler = b.data
    p.Parse(text, True)
    return b.close(), lines
