"""A robot is data: a kinematic model (URDF) plus a small TOML description.

The description names the torso frame and the Laban axes in it, the frames that define
each body segment, the joint groups driven by the score's columns, the rest posture,
velocity/acceleration limits, the output joints and the DOF rewrite rules. Adding a robot
needs no compiler code: write a ``robot.toml`` (see ``docs/robots.md``) and pass its path
as ``--robot``.

Pure Python (stdlib ``tomllib`` and ``xml.etree``) on purpose: ``laban robots`` and the
validation of a description never import placo or pinocchio.
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Collection, Mapping

from laban.backends.robots.mobilebase import base_joints
from laban.backends.robots.urdfxml import declare_prefixes
from laban.lang import columns as ir  # the column -> group map
from laban.lang.errors import Diagnostic, LabanError, Severity

__all__ = [
    "Robot",
    "Segment",
    "JointLimits",
    "load_robot",
    "joint_limits",
    "REWRITE_RULES",
    "SEGMENT_COLUMNS",
    "ARM_COLUMNS",
    "COLLISION_GEOMETRIES",
    "COLLISION_FALLBACKS",
    "example_robot_data_dir",
]

SEGMENT_COLUMNS: tuple[str, ...] = ("head", "right_arm", "right_forearm", "left_arm", "left_forearm")
ARM_COLUMNS: tuple[str, ...] = ("right_arm", "right_forearm", "left_arm", "left_forearm")
GROUPS: tuple[str, ...] = ir.GROUPS
"""Joint groups: a column drives the group of its limb (forearm columns drive the arm group)."""

REWRITE_RULES: dict[str, str] = {
    "forearm_follows_upper_arm": "no elbow DOF: forearm symbols are dropped, the forearm follows the upper arm",
    "head_yaw_only": "no head pitch: head directions keep only their horizontal part",
    "head_pitch_only": "no head yaw: head directions keep only their forward/up/down part",
    "no_head": "no head DOF: head symbols are dropped",
    "torso_turn_to_head": "no torso rotation joint (or not enough range): the turn goes to head yaw",
    "one_arm": "one arm: the missing arm's symbols are performed, mirrored, by the present arm when it is free, "
               "dropped otherwise",
    "one_arm_midline": "one arm on the body's midline (a fixed-base arm): the missing arm's symbols are performed "
                       "as written (not mirrored) by the arm when it is free, dropped otherwise",
    "nearest_reachable": "a direction out of the robot's reach becomes the nearest reachable one",
}
"""Every rewrite rule a description may declare, with what it does (docs/robots.md)."""
ONE_ARM_RULES: tuple[str, ...] = ("one_arm", "one_arm_midline")
"""The rules of a one-arm robot (exactly one of them when one arm is declared)."""

COLLISION_GEOMETRIES: dict[str, str] = {
    "hull": "one convex hull per link of the model's collision meshes; the URDF's primitives where it has them",
    "capsule": "one capsule fitted per link to the model's collision meshes; the URDF's primitives where it has them",
    "urdf": "the URDF's primitive shapes only",
}
"""``[collision] geometry``: the shapes the compiler's path check and the verifier share."""
COLLISION_FALLBACKS: tuple[str, ...] = ("capsule", "sphere", "none")
"""``[collision] fallback``: the shape of a link whose only collision shape is a mesh that
the chosen geometry does not turn into a shape (meshes stripped, or the file unreadable):
a capsule fitted to the mesh (or along the link to its children when the file cannot be
read), a sphere, or nothing."""

COLLISION_START: dict[str, str] = {
    "auto": "tolerated, and checked for a gesture whose moves out of a start deep in the body stay unfree (backends/startpose.py)",
    "checked": "the start pose is freed of contact beyond the rest pose's, like every key pose",
    "tolerated": "the start pose's contact is the gesture's baseline (only deeper contact counts later)",
}
"""``[collision] start``: how the compiler judges the gesture's start pose. Without the key,
``auto``: the rule of backends/startpose.py, per gesture (neither fixed reading is right for
every robot: ``tolerated`` let TIAGo Pro's moves out of an elbow 101 mm in its base sweep a
wheel, 48 of 92 gestures; ``checked`` made TIAGo's returns to its tilted starts sweep the
torso column, 84 -> 38). `robots init` does not write the key (docs/robots.md)."""

_ERD_PREFIX = "example-robot-data:"
_DEFAULT_ACCEL = 40.0  # [rad/s^2] when neither the description nor the URDF gives one


@dataclass(frozen=True)
class JointLimits:
    """Limits of one joint: position [rad], velocity [rad/s], acceleration [rad/s^2]."""

    lower: float
    upper: float
    velocity: float
    acceleration: float


@dataclass(frozen=True)
class Segment:
    """How the robot realises one score column.

    Limb segments are the unit vector from the origin of frame ``origin`` to the origin of
    frame ``end`` (shoulder -> elbow, elbow -> wrist); the head is the axis ``facing``
    (expressed in frame ``frame``) that points where the face points at q = 0."""

    column: str
    origin: str | None = None
    end: str | None = None
    frame: str | None = None
    facing: tuple[float, float, float] | None = None

    @property
    def is_axis(self) -> bool:
        return self.frame is not None


@dataclass(frozen=True)
class Robot:
    """A bundled or user robot, loaded from its description. Immutable and pure data.

    ``joints`` are the output joints in output order (the columns of a trajectory);
    ``limits`` covers every actuated joint of the model; ``groups`` maps the joint groups
    (head, right_arm, left_arm, torso) to the joints IK may move for them."""

    name: str
    description: str
    path: Path
    urdf_path: Path
    attribution: str
    torso_frame: str
    laban_axes: tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]
    segments: Mapping[str, Segment]
    groups: Mapping[str, tuple[str, ...]]
    joints: tuple[str, ...]
    model_joints: tuple[str, ...]
    limits: Mapping[str, JointLimits]
    rest: Mapping[str, float]
    rewrite: tuple[str, ...]
    torso_yaw_joint: str | None = None
    torso_yaw_sign: float = 1.0
    reach_threshold_deg: float = 10.0
    collision_tilt_deg: float = 0.0  # a colliding key pose may leave its symbols by up to this (ROB-W008)
    output_format: str = "json"
    strip_meshes: bool = False
    mimic: Mapping[str, tuple[str, float, float]] = field(default_factory=dict)
    ignore_contacts: tuple[tuple[str, str, str], ...] = ()
    """Link pairs whose collision shapes overlap where the real robot does not touch
    (SRDF's disable_collisions): (link, link, reason). Declared, never inferred."""
    drop_shapes: tuple[tuple[str, str], ...] = ()
    """Links whose collision meshes are left out of the collision model: (link, reason),
    e.g. a second copy of a mesh another link already carries. Declared, never inferred."""
    collision_geometry: str | None = None
    """``hull`` / ``capsule`` / ``urdf`` (COLLISION_GEOMETRIES); None: chosen by the
    verifier from the model (the behaviour before the key existed, kept for the bundled robots)."""
    collision_fallback: str = "capsule"
    collision_start: str = "auto"
    """``auto`` / ``checked`` / ``tolerated`` (COLLISION_START): how the start pose's contact is judged (backends/startpose.py)."""
    root_up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    """Which way is up in the root link's frame (gravity acts along minus this)."""
    effort: Mapping[str, float] = field(default_factory=dict)
    """Effort limits [N m or N] that replace the URDF's (``[joints] effort``)."""
    urdf_fixes: tuple[str, ...] = ()
    """What ``urdf_text`` repairs in the model (inertias MuJoCo would reject), for the report."""
    _fp: list = field(default_factory=list, init=False, compare=False, repr=False)  # fingerprint cache (not shared by replace())

    # -- derived, cheap -------------------------------------------------------------
    @property
    def dof(self) -> int:
        """Actuated degrees of freedom of the model (mimic joints excluded)."""
        return len(self.model_joints) - len(self.mimic)

    @property
    def driven_joints(self) -> tuple[str, ...]:
        """Joints the compiler moves (union of the groups), in model order."""
        used = {j for js in self.groups.values() for j in js}
        return tuple(j for j in self.model_joints if j in used)

    def has_rule(self, rule: str) -> bool:
        return rule in self.rewrite

    def group_of_column(self, column: str) -> str:
        return ir.group_of_column(column)

    def fingerprint(self) -> str:
        """Hash of everything the IK seed table depends on (model + segments + groups +
        the collision model its solutions are judged by)."""
        if self._fp:
            return self._fp[0]
        h = hashlib.sha256()
        raw = self.urdf_path.read_bytes()
        h.update(raw)
        if b'"continuous"' in raw or b"'continuous'" in raw:  # urdf_text drives them as revolute
            h.update(b"continuous-as-revolute")
        h.update(repr((self.torso_frame, self.laban_axes, sorted(self.segments.items()),
                       sorted(self.groups.items()), sorted(self.rest.items()))).encode())
        h.update(repr(("collision", self.strip_meshes, self.collision_geometry, self.collision_fallback,
                       sorted(self.ignore_contacts), sorted(self.drop_shapes))).encode())
        from laban.backends.robots.packages import unresolved_meshes

        missing = unresolved_meshes(self.urdf_path)
        if missing:  # the contact model the table was judged by lacks these (ROS_PACKAGE_PATH unset?)
            h.update(repr(("missing meshes", missing)).encode())
        self._fp.append(h.hexdigest()[:16])
        return self._fp[0]

    def urdf_text(self) -> str:
        """The URDF, with ``package://`` meshes removed when the description asks (models
        from example-robot-data): placo and MuJoCo then load it in milliseconds."""
        text = self.urdf_path.read_text()
        text = strip_meshes(text) if self.strip_meshes else absolute_meshes(text, self.urdf_path.parent)
        text = strip_degenerate_shapes(text)
        if self.effort:
            text = _override_efforts(text, self.effort)
        if 'type="continuous"' in text or "type='continuous'" in text:
            text = _continuous_as_revolute(text)
        text = weld_base_joints(text)
        if self.urdf_fixes:
            text = _fix_inertias(text)
        return text

    def summary(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "dof": self.dof,
            "output_joints": len(self.joints),
            "columns": [c for c in SEGMENT_COLUMNS if c in self.segments],
            "torso_yaw": self.torso_yaw_joint,
            "rewrite": list(self.rewrite),
            "description": self.description,
        }


_JOINT_RE = re.compile(r"<joint\b[^>]*?\bname\s*=\s*[\"']([^\"']+)[\"'][^>]*>.*?</joint>", re.S)
_LIMIT_EFFORT_RE = re.compile(r"(<limit\b[^>]*?\beffort\s*=\s*[\"'])([^\"']*)([\"'])")
_INERTIAL_RE = re.compile(r"(<link\b[^>]*?\bname\s*=\s*[\"']([^\"']+)[\"'][^>]*>)(.*?)(</link>)", re.S)
_INERTIA_RE = re.compile(r"<inertia\b[^>]*/>")


def _override_efforts(urdf: str, effort: Mapping[str, float]) -> str:
    def fix(m: re.Match) -> str:
        if m.group(1) not in effort:
            return m.group(0)
        v = f"{effort[m.group(1)]:g}"
        body = m.group(0)
        if _LIMIT_EFFORT_RE.search(body):
            return _LIMIT_EFFORT_RE.sub(lambda e: e.group(1) + v + e.group(3), body, count=1)
        return re.sub(r"<limit\b", f'<limit effort="{v}"', body, count=1)
    return _JOINT_RE.sub(fix, urdf)


_CONT_RE = re.compile(r"<joint\b[^>]*?\btype\s*=\s*[\"']continuous[\"'][^>]*>.*?</joint>", re.S)


_COMMENT_RE = re.compile(r"<!--.*?-->", re.S)
_BASE_JOINT_RE = re.compile(r"(<joint\b[^>]*?\btype\s*=\s*[\"'])(planar|floating)([\"'])")
"""A planar or floating joint (a mobile base's, Reachback's `base_joint`) is welded: laban
drives no base, and the IK and limits know only one-angle joints."""


def weld_base_joints(urdf: str) -> str:
    """Planar and floating joints made fixed, and a mobile base drawn as joints
    (``mobilebase.base_joints``): the text is unchanged when it has none outside comments."""
    if ("planar" in urdf or "floating" in urdf) and _BASE_JOINT_RE.search(_COMMENT_RE.sub("", urdf)):
        urdf = _BASE_JOINT_RE.sub(r"\1fixed\3", urdf)
    if "prismatic" in urdf:
        import xml.etree.ElementTree as ET

        try:
            names = base_joints(ET.fromstring(declare_prefixes(urdf)))
        except ET.ParseError:
            names = frozenset()
        if names:
            urdf = _JOINT_RE.sub(lambda m: _welded(m.group(0)) if m.group(1) in names else m.group(0), urdf)
    return urdf


def _welded(joint: str) -> str:
    """A ``<joint>`` element made fixed, without its ``<limit>`` (urdfdom parses a fixed
    joint's limit too, and refuses one without effort: ManiSkill's base joints)."""
    joint = re.sub(r"(<joint\b[^>]*?\btype\s*=\s*[\"'])[^\"']*([\"'])", r"\1fixed\2", joint, count=1)
    return re.sub(r"<limit\b[^>]*?(/>|>.*?</limit>)", "", joint, flags=re.S)


def _continuous_as_revolute(urdf: str) -> str:
    """Continuous joints as revolute ones on [-pi, pi], the range the description gives
    them: placo and pinocchio model a continuous joint with two coordinates (cos, sin),
    which the one-angle-per-joint IK and seed tables cannot drive (PR2's forearm roll)."""
    def fix(m: re.Match) -> str:
        body = re.sub(r"(\btype\s*=\s*[\"'])continuous([\"'])", r"\1revolute\2", m.group(0), count=1)
        lim = re.search(r"<limit\b[^>]*?/?>", body)
        if lim is None:
            return body.replace("</joint>", '<limit lower="-3.14159265" upper="3.14159265" effort="0" velocity="0"/></joint>')
        tag = re.sub(r"\s(lower|upper)\s*=\s*[\"'][^\"']*[\"']", "", lim.group(0))
        tag = re.sub(r"<limit\b", '<limit lower="-3.14159265" upper="3.14159265"', tag, count=1)
        return body[: lim.start()] + tag + body[lim.end():]
    return _CONT_RE.sub(fix, urdf)


def bad_inertias(urdf: str) -> list[str]:
    """Links whose inertia tensor has a non-positive principal moment (MuJoCo rejects the
    model: "inertia must have positive eigenvalues"), in file order."""
    out = []
    for m in _INERTIAL_RE.finditer(urdf):
        if _inertia_bad(m.group(3)):
            out.append(m.group(2))
    return out


def _inertia_values(body: str) -> dict[str, float] | None:
    it = _INERTIA_RE.search(body)
    if it is None:
        return None
    vals = dict(re.findall(r"\b(i[xyz]{2})\s*=\s*[\"']([^\"']*)[\"']", it.group(0)))
    try:
        return {k: float(vals.get(k, "0")) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
    except ValueError:
        return None


def _inertia_bad(body: str) -> bool:
    g = _inertia_values(body)
    if g is None:
        return False
    m = re.search(r"<mass\b[^>]*\bvalue\s*=\s*[\"']([^\"']*)[\"']", body)
    if m is None or float(m.group(1) or 0) <= 0:
        return False
    # Sylvester: a symmetric 3x3 matrix is positive definite iff its leading minors are > 0;
    # tested on I + eps 1, so zero inertias and round-off (MuJoCo bounds those) pass and
    # only a clearly negative principal moment (eigenvalue < -eps) is caught.
    eps = 1e-12
    a, b, c, d, e, f = g["ixx"] + eps, g["iyy"] + eps, g["izz"] + eps, g["ixy"], g["ixz"], g["iyz"]
    m1, m2 = a, a * b - d * d
    m3 = a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e)
    return not (m1 > 0 and m2 > 0 and m3 > 0)


def _fix_inertias(urdf: str) -> str:
    """Replace each non-positive-definite inertia by a small sphere's of the link's mass
    (radius 2 cm): such links are sensor and antenna frames, too light to matter."""
    def fix(m: re.Match) -> str:
        body = m.group(3)
        if not _inertia_bad(body):
            return m.group(0)
        mass = float(re.search(r"<mass\b[^>]*\bvalue\s*=\s*[\"']([^\"']*)[\"']", body).group(1))
        i = 0.4 * mass * 0.02 ** 2
        body = _INERTIA_RE.sub(f'<inertia ixx="{i:.6g}" iyy="{i:.6g}" izz="{i:.6g}" ixy="0" ixz="0" iyz="0"/>',
                               body, count=1)
        return m.group(1) + body + m.group(4)
    return _INERTIAL_RE.sub(fix, urdf)


_MESH_RE = re.compile(r"<(visual|collision)\b[^>]*>.*?</\1>", re.S)


def strip_meshes(urdf: str) -> str:
    """Remove every visual/collision element that uses a mesh (keeps primitive shapes)."""
    return _MESH_RE.sub(lambda m: "" if "<mesh" in m.group(0) else m.group(0), urdf)


_MESH_FILE_RE = re.compile(r"(<mesh\b[^>]*?\bfilename\s*=\s*)([\"'])([^\"']*)\2")


def absolute_meshes(urdf: str, folder: Path) -> str:
    """Mesh file names relative to the URDF's folder (``../meshes/base_link.STL``, as the
    URDF format means them) made absolute: placo and MuJoCo load the text without knowing
    where it came from, so a relative name would be read from the working directory."""
    def fix(m: re.Match) -> str:
        name = m.group(3)
        if name.startswith("file://") and not Path(name[len("file://"):]).is_absolute():
            name = name[len("file://"):]  # Gazebo-style `file://meshes/x.stl`: relative too
        if not name or "://" in name or Path(name).is_absolute():
            return m.group(0)
        return f"{m.group(1)}{m.group(2)}{(folder / name).resolve()}{m.group(2)}"
    return _MESH_FILE_RE.sub(fix, urdf) if "<mesh" in urdf else urdf


_PRIMITIVE_RE = re.compile(r"<(box|sphere|cylinder|capsule)\b([^>]*)>")
_SIZE_RE = re.compile(r"\b(size|radius|length)\s*=\s*[\"']([^\"']*)[\"']")


def degenerate_shape(element: str) -> bool:
    """Whether a visual/collision element's primitive has a size of zero or less
    (ARMAR-4's `<sphere radius="0.00"/>` placeholders): it is no shape, and MuJoCo refuses
    the whole model for it ("size 0 must be positive in geom")."""
    m = _PRIMITIVE_RE.search(element)
    if m is None:
        return False
    for _key, value in _SIZE_RE.findall(m.group(2)):
        try:
            if any(float(v) <= 0 for v in value.split()):
                return True
        except ValueError:
            return False
    return False


def strip_degenerate_shapes(urdf: str) -> str:
    """Remove every visual/collision element whose primitive has a zero size."""
    return _MESH_RE.sub(lambda m: "" if degenerate_shape(m.group(0)) else m.group(0), urdf)


def example_robot_data_dir() -> Path:
    """The ``robots/`` folder of the installed example-robot-data package."""
    import importlib.metadata  # here: `laban serve`'s start lists robots without it (0.02-0.04 s)

    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise LabanError(_err("ROB-E010", "the example-robot-data package is not installed",
                              hint="pip install example-robot-data==6.0.0")) from None
    return Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))


def _err(code: str, msg: str, hint: str | None = None) -> Diagnostic:
    return Diagnostic(code, Severity.ERROR, msg, hint=hint)


class _Reader:
    """Typed access to the TOML tables, with errors that name the file and key."""

    def __init__(self, path: Path, data: dict):
        self.path, self.data = path, data

    def fail(self, key: str, msg: str, hint: str | None = None) -> LabanError:
        return LabanError(_err("ROB-E002", f"{self.path}: `{key}`: {msg}", hint))

    def get(self, table: Mapping, key: str, typ: type | tuple, where: str, default: Any = ...) -> Any:
        if key not in table:
            if default is ...:
                raise self.fail(f"{where}{key}", "missing required key")
            return default
        v = table[key]
        if typ is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if not isinstance(v, typ):
            tname = typ.__name__ if isinstance(typ, type) else " or ".join(t.__name__ for t in typ)
            raise self.fail(f"{where}{key}", f"expected {tname}, got {type(v).__name__} {v!r}")
        return v

    def vec3(self, table: Mapping, key: str, where: str, default: Any = ...) -> tuple[float, float, float]:
        v = self.get(table, key, list, where, default)
        if v is default and default is not ...:
            return default
        if len(v) != 3 or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            raise self.fail(f"{where}{key}", f"expected 3 numbers, got {v!r}")
        n = math.sqrt(sum(float(x) ** 2 for x in v))
        if n < 1e-9:
            raise self.fail(f"{where}{key}", "zero vector")
        return (float(v[0]) / n, float(v[1]) / n, float(v[2]) / n)

    def check_keys(self, table: Mapping, allowed: set[str], where: str) -> None:
        for k in table:
            if k not in allowed:
                raise self.fail(f"{where}{k}", "unknown key",
                                hint=f"valid keys here: {', '.join(sorted(allowed))}")


@dataclass(frozen=True)
class _UrdfInfo:
    joints: tuple[str, ...]
    limits: dict[str, tuple[float, float, float]]
    frames: frozenset[str]
    mimic: dict[str, tuple[str, float, float]]
    parent: dict[str, str] = field(default_factory=dict)  # frame -> parent frame (link -> its joint -> parent link)
    bad_inertia: tuple[str, ...] = ()

    def ancestors(self, frame: str) -> list[str]:
        """``frame`` and every frame above it (links and joints), nearest first."""
        out = [frame]
        while out[-1] in self.parent and len(out) < 10000:
            out.append(self.parent[out[-1]])
        return out


def _read_urdf(path: Path) -> _UrdfInfo:
    import xml.etree.ElementTree as ET

    from laban.backends.robots.urdfxml import parse_urdf

    try:
        root = parse_urdf(path)
    except (OSError, ET.ParseError) as e:
        raise LabanError(_err("ROB-E003", f"cannot read the robot model {path}: {e}")) from None
    try:
        return _urdf_info(path, root)
    except ValueError as e:  # a number that is not one
        raise LabanError(_err("ROB-E003", f"{path}: {e}",
                              hint=f"`laban robots inspect {path}` locates the element")) from None


def joint_limits(joint_type: str | None, limit) -> tuple[float, float, float, float]:
    """(lower, upper, velocity, effort) of a URDF joint from its ``<limit>`` element (or
    None); a continuous joint turns all the way round. Raises ValueError on a bad number."""
    if limit is None and joint_type in ("revolute", "prismatic"):
        # the URDF format requires it; urdfdom (placo's and pinocchio's reader) refuses the
        # whole model ("joint xml is not initialized correctly"), an internal error before
        raise ValueError(f"a {joint_type} joint needs a <limit lower=... upper=... effort=... velocity=.../> "
                         "(or type=\"continuous\" for one that turns all the way round)")
    missing = [k for k in ("effort", "velocity") if limit is not None and limit.get(k) is None]
    if missing:
        # urdfdom requires both on any joint's <limit> ("joint limit: no effort"), an
        # internal error before (ManiSkill's mobile Panda: its lift)
        raise ValueError(f"<limit> has no {' and no '.join(missing)}=..., which URDF requires (urdfdom refuses "
                         f"the model); give {'them' if len(missing) > 1 else 'it'}, 0 if unknown")

    def get(key: str) -> float:
        v = float(limit.get(key, "0")) if limit is not None else 0.0
        if not math.isfinite(v):  # urdfdom refuses the model (an internal error before)
            raise ValueError(f"<limit {key}={limit.get(key)!r}> is not a finite number")
        return v

    lo, hi = (-math.pi, math.pi) if joint_type == "continuous" else (get("lower"), get("upper"))
    if lo > hi and joint_type in ("revolute", "prismatic"):
        # NICO's l_arm_x (gaikpy's URDF): 0.314 to -1.57; pybullet reads lower > upper as no
        # limit, the IK and the verifier would read an empty range
        raise ValueError(f"<limit> lower {lo:g} is above upper {hi:g}: no range the joint can take "
                         "(swap them, or give the range the joint has)")
    return lo, hi, get("velocity"), get("effort")


def _urdf_info(path: Path, root) -> _UrdfInfo:
    joints: list[str] = []
    limits: dict[str, tuple[float, float, float]] = {}
    mimic: dict[str, tuple[str, float, float]] = {}
    frames = {ln.get("name", "") for ln in root.findall("link")}
    parent: dict[str, str] = {}
    base = base_joints(root)  # welded (``weld_base_joints``): no joint of the model
    for j in root.findall("joint"):
        name = j.get("name", "")
        frames.add(name)
        pe, ce = j.find("parent"), j.find("child")
        if pe is not None and ce is not None:
            parent[ce.get("link", "")] = name
            parent[name] = pe.get("link", "")
        typ = j.get("type")
        if typ not in ("revolute", "continuous", "prismatic") or name in base:
            continue
        lo, hi, vel, _effort = joint_limits(typ, j.find("limit"))
        joints.append(name)
        limits[name] = (lo, hi, vel)
        m = j.find("mimic")
        if m is not None:
            mimic[name] = (m.get("joint", ""), float(m.get("multiplier", "1")), float(m.get("offset", "0")))
    bad = tuple(bad_inertias(path.read_text()))
    return _UrdfInfo(tuple(joints), limits, frozenset(frames), mimic, parent, bad)


_TOP_KEYS = {"name", "description", "urdf", "attribution", "rewrite", "output_format", "strip_meshes",
             "frames", "segments", "groups", "torso", "joints", "reach", "collision"}


def load_robot(path: str | Path) -> Robot:
    """Load and validate a robot description (``robot.toml``).

    Raises LabanError (code ROB-E002) naming the file, the key and the valid choices."""
    import tomllib

    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as e:
        raise LabanError(_err("ROB-E001", f"cannot read robot description {path}: {e.strerror}")) from None
    except tomllib.TOMLDecodeError as e:
        raise LabanError(_err("ROB-E002", f"{path}: invalid TOML: {e}")) from None
    r = _Reader(path, data)
    r.check_keys(data, _TOP_KEYS, "")
    urdf_path, strip_default = _model_path(r, path, data)
    d = _Description(r, urdf_path, _read_urdf(urdf_path))
    torso, axes, root_up = d.frames(data)
    segments = d.segments(data)
    groups = d.groups(data, segments, torso)
    rewrite = d.rewrite(data, segments)
    yaw_joint, yaw_sign = d.torso(data, groups, rewrite)
    joints_t = r.get(data, "joints", dict, "")
    r.check_keys(joints_t, {"output", "rest", "velocity", "velocity_max", "acceleration", "velocity_scale", "effort"},
                 "joints.")
    output = d.output(joints_t)
    limits = d.limits(joints_t)
    collision = d.collision(data)
    reach_t = r.get(data, "reach", dict, "", {})
    r.check_keys(reach_t, {"threshold_deg", "collision_tilt_deg"}, "reach.")
    fmt = r.get(data, "output_format", str, "", "json")
    if fmt not in ("json", "csv", "naoqi"):
        raise r.fail("output_format", f"unknown format {fmt!r}", hint="valid formats: json, csv, naoqi")
    info = d.info
    return Robot(
        name=r.get(data, "name", str, ""),
        description=r.get(data, "description", str, "", ""),
        path=path.resolve(),
        urdf_path=urdf_path,
        attribution=r.get(data, "attribution", str, "", ""),
        torso_frame=torso,
        laban_axes=axes,
        segments=segments,
        groups=groups,
        joints=output,
        model_joints=info.joints,
        limits=limits,
        rest=d.rest(joints_t, limits),
        rewrite=rewrite,
        torso_yaw_joint=yaw_joint,
        torso_yaw_sign=yaw_sign,
        reach_threshold_deg=r.get(reach_t, "threshold_deg", float, "reach.", 10.0),
        collision_tilt_deg=r.get(reach_t, "collision_tilt_deg", float, "reach.", 0.0),
        output_format=fmt,
        strip_meshes=r.get(data, "strip_meshes", bool, "", strip_default),
        mimic=info.mimic,
        root_up=root_up,
        effort=d.effort(joints_t),
        urdf_fixes=tuple(f"inertia of {ln!r} is not positive definite: replaced by a 2 cm sphere's"
                         for ln in info.bad_inertia),
        **collision,
    )


def _model_path(r: _Reader, path: Path, data: dict) -> tuple[Path, bool]:
    """The URDF the description names, and whether meshes are stripped by default."""
    urdf_ref = r.get(data, "urdf", str, "")
    if urdf_ref.startswith(_ERD_PREFIX):
        urdf_path, strip_default = example_robot_data_dir() / urdf_ref[len(_ERD_PREFIX):], True
    else:
        urdf_path, strip_default = (path.parent / urdf_ref).resolve(), False
    if not urdf_path.is_file():
        raise r.fail("urdf", f"model file not found: {urdf_path}",
                     hint=f"a path relative to {path.name}, or '{_ERD_PREFIX}<path under robots/>'")
    return urdf_path, strip_default


class _Description:
    """The tables of one ``robot.toml``, validated against its model, one section each."""

    def __init__(self, r: _Reader, urdf_path: Path, info: _UrdfInfo):
        self.r, self.urdf_path, self.info = r, urdf_path, info

    def frame(self, where: str, v: str) -> str:
        if v not in self.info.frames:
            close = sorted(f for f in self.info.frames if v.lower()[:4] in f.lower())[:8]
            raise self.r.fail(where, f"no frame {v!r} in {self.urdf_path.name}",
                              hint=f"close frame names: {', '.join(close)}" if close else None)
        return v

    def joint(self, where: str, v: str) -> str:
        if v not in self.info.limits:
            raise self.r.fail(where, f"no actuated joint {v!r} in {self.urdf_path.name}",
                              hint=f"joints: {', '.join(self.info.joints)}")
        return v

    def frames(self, data: dict) -> tuple[str, tuple, tuple[float, float, float]]:
        """(torso frame, Laban axes (forward, left, up), root up axis)."""
        r = self.r
        frames_t = r.get(data, "frames", dict, "")
        r.check_keys(frames_t, {"torso", "forward", "left", "up", "root_up"}, "frames.")
        root_up = r.vec3(frames_t, "root_up", "frames.", (0.0, 0.0, 1.0))
        torso = self.frame("frames.torso", r.get(frames_t, "torso", str, "frames."))
        fwd = r.vec3(frames_t, "forward", "frames.", (1.0, 0.0, 0.0))
        left = r.vec3(frames_t, "left", "frames.", (0.0, 1.0, 0.0))
        up = r.vec3(frames_t, "up", "frames.", (0.0, 0.0, 1.0))
        dots = (sum(a * b for a, b in zip(fwd, left)), sum(a * b for a, b in zip(fwd, up)),
                sum(a * b for a, b in zip(left, up)))
        if max(abs(d) for d in dots) > 1e-6:
            raise r.fail("frames", "forward, left and up must be orthogonal")
        return torso, (fwd, left, up), root_up

    def segments(self, data: dict) -> dict[str, Segment]:
        r = self.r
        seg_t = r.get(data, "segments", dict, "")
        r.check_keys(seg_t, set(SEGMENT_COLUMNS), "segments.")
        segments: dict[str, Segment] = {}
        for col, st in seg_t.items():
            where = f"segments.{col}."
            if not isinstance(st, dict):
                raise r.fail(f"segments.{col}", "expected a table")
            if col == "head":
                r.check_keys(st, {"frame", "facing"}, where)
                segments[col] = Segment(col, frame=self.frame(where + "frame", r.get(st, "frame", str, where)),
                                        facing=r.vec3(st, "facing", where, (1.0, 0.0, 0.0)))
            else:
                r.check_keys(st, {"from", "to"}, where)
                segments[col] = Segment(col, origin=self.frame(where + "from", r.get(st, "from", str, where)),
                                        end=self.frame(where + "to", r.get(st, "to", str, where)))
        for a, b in (("right_arm", "left_arm"), ("right_forearm", "left_forearm")):
            sa, sb = segments.get(a), segments.get(b)
            if sa is not None and sb is not None and (sa.origin, sa.end) == (sb.origin, sb.end):
                raise r.fail(f"segments.{b}", f"the same frames as segments.{a}: one limb cannot perform two columns",
                             hint="declare the one arm once and add the rewrite rule 'one_arm'")
        return segments

    def groups(self, data: dict, segments: dict[str, Segment], torso: str) -> dict[str, tuple[str, ...]]:
        r = self.r
        groups_t = r.get(data, "groups", dict, "")
        r.check_keys(groups_t, set(GROUPS), "groups.")
        groups: dict[str, tuple[str, ...]] = {}
        for g, js in groups_t.items():
            if not isinstance(js, list) or not all(isinstance(j, str) for j in js):
                raise r.fail(f"groups.{g}", "expected a list of joint names")
            groups[g] = tuple(self.joint(f"groups.{g}", j) for j in js)
        for col in segments:
            g = ir.group_of_column(col)
            if not groups.get(g):
                raise r.fail(f"groups.{g}", f"segment {col!r} is declared but group {g!r} has no joints")
        shared = set(groups.get("right_arm", ())) & set(groups.get("left_arm", ()))
        if shared:
            raise r.fail("groups", f"groups.right_arm and groups.left_arm share {', '.join(sorted(shared))}: one set "
                         "of joints cannot perform two columns",
                         hint="declare the one arm once and add the rewrite rule 'one_arm'")
        for col, seg in segments.items():
            self._check_moves(col, seg, groups[ir.group_of_column(col)], torso)
        return groups

    def _check_moves(self, col: str, seg: Segment, joints: tuple[str, ...], torso: str) -> None:
        """A group whose joints cannot turn its segment is an error (not a seed-builder crash)."""
        g = ir.group_of_column(col)
        end = seg.frame if seg.is_axis else seg.end
        above = set(self.info.ancestors(end))  # type: ignore[arg-type]
        if not seg.is_axis:
            # a joint above both ends turns the segment only if it is below the torso frame
            above -= set(self.info.ancestors(torso)) - {torso}
        if not any(j in above for j in joints):
            raise self.r.fail(f"groups.{g}", f"none of its joints ({', '.join(joints)}) is between the torso frame "
                              f"{torso!r} and {end!r}: they cannot move segment {col!r}",
                              hint=f"list joints of the chain from {torso!r} to {end!r}")

    def rewrite(self, data: dict, segments: dict[str, Segment]) -> tuple[str, ...]:
        r = self.r
        rewrite = r.get(data, "rewrite", list, "", [])
        for rule in rewrite:
            if rule not in REWRITE_RULES:
                raise r.fail("rewrite", f"unknown rewrite rule {rule!r}",
                             hint=f"valid rules: {', '.join(REWRITE_RULES)}")
        rewrite = tuple(rewrite)
        # Every column needs a segment or a rule that says what happens to it.
        for col, rule in (("right_forearm", "forearm_follows_upper_arm"),
                          ("left_forearm", "forearm_follows_upper_arm"), ("head", "no_head")):
            if col.endswith("forearm") and col.replace("forearm", "arm") not in segments:
                continue  # the arm itself is missing: see below
            if col not in segments and rule not in rewrite:
                raise r.fail("segments", f"no segment for column {col!r}",
                             hint=f"declare segments.{col}, or add the rewrite rule {rule!r}")
        self._check_arms(segments, rewrite)
        return rewrite

    def _check_arms(self, segments: dict[str, Segment], rewrite: tuple[str, ...]) -> None:
        r = self.r
        arms = [c for c in ("right_arm", "left_arm") if c in segments]
        if not arms:
            raise r.fail("segments", "no arm: declare segments.right_arm or segments.left_arm (or both)")
        one = [x for x in ONE_ARM_RULES if x in rewrite]
        if len(one) > 1:
            raise r.fail("rewrite", "rules 'one_arm' and 'one_arm_midline' together: an arm is either at one side "
                         "(its partner's symbols mirrored) or on the midline (performed as written)",
                         hint="keep one of them")
        if len(arms) == 1:
            missing = "left" if arms[0] == "right_arm" else "right"
            if not one:
                raise r.fail("segments", f"no segment for column '{missing}_arm' (a one-arm robot)",
                             hint=f"declare segments.{missing}_arm, or add the rewrite rule 'one_arm' (the present "
                                  "arm performs the missing arm's symbols when it is free)")
            for c in (f"{missing}_arm", f"{missing}_forearm"):
                if c in segments:
                    raise r.fail(f"segments.{c}", f"declared without segments.{missing}_arm")
        elif one:
            raise r.fail("rewrite", f"rule {one[0]!r} on a robot with two arms", hint="remove it")

    def torso(self, data: dict, groups: dict, rewrite: tuple[str, ...]) -> tuple[str | None, float]:
        r = self.r
        torso_t = r.get(data, "torso", dict, "", {})
        r.check_keys(torso_t, {"yaw_joint", "yaw_sign"}, "torso.")
        yaw_joint = torso_t.get("yaw_joint")
        if yaw_joint is not None:
            yaw_joint = self.joint("torso.yaw_joint", r.get(torso_t, "yaw_joint", str, "torso."))
            groups.setdefault("torso", (yaw_joint,))
        yaw_sign = r.get(torso_t, "yaw_sign", float, "torso.", 1.0)
        if yaw_joint is None and "torso_turn_to_head" not in rewrite:
            raise r.fail("torso", "no torso yaw joint and no rule for torso turns",
                         hint="set torso.yaw_joint, or add the rewrite rule 'torso_turn_to_head'")
        return yaw_joint, yaw_sign

    def output(self, joints_t: dict) -> tuple[str, ...]:
        output = tuple(self.joint("joints.output", j) for j in self.r.get(joints_t, "output", list, "joints."))
        if len(set(output)) != len(output):
            raise self.r.fail("joints.output", "a joint is listed twice")
        return output

    def effort(self, joints_t: dict) -> dict[str, float]:
        r = self.r
        effort_t = r.get(joints_t, "effort", dict, "joints.", {})
        effort: dict[str, float] = {}
        for k in effort_t:
            self.joint("joints.effort", k)
            v = r.get(effort_t, k, float, "joints.effort.")
            if not v > 0:
                raise r.fail(f"joints.effort.{k}", f"must be > 0 [N m], got {v}")
            effort[k] = v
        return effort

    def limits(self, joints_t: dict) -> dict[str, JointLimits]:
        r = self.r
        vel_t = r.get(joints_t, "velocity", dict, "joints.", {})
        acc = joints_t.get("acceleration", _DEFAULT_ACCEL)
        vscale = r.get(joints_t, "velocity_scale", float, "joints.", 1.0)
        vmax_cap = r.get(joints_t, "velocity_max", float, "joints.", math.inf)
        if not 0 < vscale <= 1:
            raise r.fail("joints.velocity_scale", "must be in (0, 1]")
        limits: dict[str, JointLimits] = {}
        for j in self.info.joints:
            lo, hi, v = self.info.limits[j]
            if j in vel_t:
                v = float(vel_t[j])
            elif "default" in vel_t and v <= 0:
                v = float(vel_t["default"])
            a = float(acc.get(j, acc.get("default", _DEFAULT_ACCEL))) if isinstance(acc, dict) else float(acc)
            if v <= 0:
                v = float(vel_t.get("default", 2.0))
            limits[j] = JointLimits(lo, hi, min(v, vmax_cap) * vscale, a)
        for k in vel_t:
            if k != "default":
                self.joint("joints.velocity", k)
        return limits

    def rest(self, joints_t: dict, limits: dict[str, JointLimits]) -> dict[str, float]:
        rest_t = self.r.get(joints_t, "rest", dict, "joints.", {})
        rest: dict[str, float] = {}
        for j in self.info.joints:
            lo, hi = limits[j].lower, limits[j].upper
            v = float(rest_t.get(j, 0.0))
            rest[j] = min(max(v, lo), hi)  # pitfall: a joint outside its limits makes the QP infeasible
        for k, v in rest_t.items():
            self.joint("joints.rest", k)
            lim = limits[k]
            if not lim.lower - 1e-9 <= float(v) <= lim.upper + 1e-9:
                raise self.r.fail(f"joints.rest.{k}",
                                  f"{v} is outside the joint limits [{lim.lower:.4g}, {lim.upper:.4g}]")
        return rest

    def collision(self, data: dict) -> dict[str, Any]:
        """The Robot fields of ``[collision]``."""
        r = self.r
        coll_t = r.get(data, "collision", dict, "", {})
        r.check_keys(coll_t, {"ignore", "drop", "geometry", "fallback", "start"}, "collision.")
        def choice(key: str, valid: Collection[str], default: str | None, what: str) -> str | None:
            value = r.get(coll_t, key, str, "collision.", default)
            if value is not None and value not in valid:
                raise r.fail(f"collision.{key}", f"unknown {what} {value!r}", hint=f"valid: {', '.join(valid)}")
            return value

        geometry = choice("geometry", COLLISION_GEOMETRIES, None, "geometry")
        start = choice("start", COLLISION_START, "auto", "start rule")
        fallback = choice("fallback", COLLISION_FALLBACKS, "capsule", "fallback")
        ignore: list[tuple[str, str, str]] = []
        for i, item in enumerate(r.get(coll_t, "ignore", list, "collision.", [])):
            where = f"collision.ignore[{i}]"
            if not (isinstance(item, list) and len(item) == 3 and all(isinstance(x, str) for x in item)
                    and item[2].strip()):
                raise r.fail(where, "each entry is [link, link, reason]",
                             hint='e.g. ["head", "chest", "convex hull of the concave neck"]')
            ignore.append((self.frame(where, item[0]), self.frame(where, item[1]), item[2]))
        drop: list[tuple[str, str]] = []
        for i, item in enumerate(r.get(coll_t, "drop", list, "collision.", [])):
            where = f"collision.drop[{i}]"
            if not (isinstance(item, list) and len(item) == 2 and all(isinstance(x, str) for x in item)
                    and item[1].strip()):
                raise r.fail(where, "each entry is [link, reason]",
                             hint='e.g. ["body", "carries a second copy of the torso mesh"]')
            drop.append((self.frame(where, item[0]), item[1]))
        return {"ignore_contacts": tuple(ignore), "drop_shapes": tuple(drop), "collision_geometry": geometry,
                "collision_fallback": fallback, "collision_start": start}
