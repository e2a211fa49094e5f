"""Mutation harness for ``laban robots init``: the same robot written another way.

    python benchmarks/mutate_urdf.py                       # anatomy of every model x mutation
    python benchmarks/mutate_urdf.py MODEL.urdf -m neutral # some models / mutations
    python benchmarks/mutate_urdf.py --write DIR ...       # also write the mutated URDFs

A vendor writes a URDF in its own way: its own names (or none: ``joint_1``), its own side
convention, extra sensor frames, axes written negative, joint frames rotated, the whole
model rotated at the root, a world link, a floating root joint. Each mutation here keeps
the robot physically the same (or says what it changes) and the harness checks that
``anatomy.analyse`` guesses the same anatomy as on the original: the arms and their sides,
the upper arm and forearm (compared by where their frames are, so that renamed or inserted
frames do not count), the groups (by the original joint names), the head, the torso yaw
joint and the Laban axes in the original root's frame. Rows that differ are printed with
what differs; the exit status is the number of differing rows (0: all the same).

The mutations are plain functions of an ElementTree (tests import them).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

MODELS = (  # robots that init handles today (bundled ones, and example-robot-data's)
    "pepper", "nao", "g1", "talos", "romeo", "icub",
    "tiago_description/robots/tiago.urdf",
    "baxter_description/urdf/baxter.urdf",
    "simple_humanoid_description/urdf/simple_humanoid.urdf",
    "human_description/robots/human.urdf",
    "pr2_description/urdf/pr2.urdf",
    "kinova_description/robots/kinova.urdf",
)


@dataclass
class Mutated:
    """A mutated model: its XML root, new -> original names, the joints whose sign is
    flipped (axis written negative) and the rotation from the new root frame to the old."""

    xml: ET.Element
    names: dict[str, str] = field(default_factory=dict)
    flipped: set[str] = field(default_factory=set)
    root_rot: np.ndarray = field(default_factory=lambda: np.eye(3))
    changes: str = ""  # what the mutation changes in the robot ("" = nothing)
    expect: dict = field(default_factory=dict)  # signature entries the change should give


# -- helpers ---------------------------------------------------------------------------

def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw of a rotation matrix (URDF's fixed-axis XYZ)."""
    p = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    if abs(math.cos(p)) > 1e-9:
        r = math.atan2(R[2, 1], R[2, 2])
        y = math.atan2(R[1, 0], R[0, 0])
    else:
        r, y = math.atan2(-R[1, 2], R[1, 1]), 0.0
    return r, p, y


def _mat(rpy) -> np.ndarray:
    from laban.backends.robots.urdf_tree import rpy_matrix
    return rpy_matrix(rpy)


def _v(s: str | None, d=(0.0, 0.0, 0.0)) -> np.ndarray:
    return np.array([float(x) for x in s.split()]) if s else np.array(d, float)


def _s(v) -> str:
    return " ".join(repr(float(round(x, 12)) + 0.0) for x in v)


def _origin(el: ET.Element) -> ET.Element:
    o = el.find("origin")
    if o is None:
        o = ET.SubElement(el, "origin")
    return o


def _links(x: ET.Element) -> list[ET.Element]:
    return x.findall("link")


def _joints(x: ET.Element) -> list[ET.Element]:
    return x.findall("joint")


def _actuated(j: ET.Element) -> bool:
    return j.get("type") in ("revolute", "continuous", "prismatic") and j.find("mimic") is None


def load(path: Path) -> ET.Element:
    """The model's XML with relative mesh file names made absolute (a mutated copy is
    written elsewhere) and non-kinematic elements (transmission, gazebo) dropped."""
    x = ET.parse(path).getroot()
    for el in list(x):
        if el.tag not in ("link", "joint", "material"):
            x.remove(el)
    from laban.backends.capsules import _resolve
    from laban.backends.simmodel import package_roots
    roots = package_roots()
    for m in x.iter("mesh"):
        fn = m.get("filename", "")
        if fn and "://" not in fn and not fn.startswith("/"):
            m.set("filename", str((path.parent / fn).resolve()))
        elif fn.startswith("package://"):  # (the copy is written outside the package)
            found = _resolve(fn, path, roots)
            if found is not None and found.is_file():
                m.set("filename", str(found.resolve()))
    return x


def _rename(x: ET.Element, fn) -> dict[str, str]:
    """Rename links and joints by ``fn(name, kind)``; new -> old."""
    lmap = {ln.get("name"): fn(ln.get("name"), "link") for ln in _links(x)}
    jmap = {j.get("name"): fn(j.get("name"), "joint") for j in _joints(x)}
    for ln in _links(x):
        ln.set("name", lmap[ln.get("name")])
    for j in _joints(x):
        j.set("name", jmap[j.get("name")])
        for tag in ("parent", "child"):
            e = j.find(tag)
            e.set("link", lmap[e.get("link")])
        m = j.find("mimic")
        if m is not None:
            m.set("joint", jmap[m.get("joint")])
    out = {v: k for k, v in lmap.items()}
    out.update({v: k for k, v in jmap.items()})
    return out


# -- mutations ---------------------------------------------------------------------------

def neutral(x: ET.Element, rng) -> Mutated:
    """Every link ``link_N``, every joint ``joint_N`` (in document order): only the
    geometry tells arms from legs and left from right."""
    counter = {"link": 0, "joint": 0}

    def fn(name, kind):
        counter[kind] += 1
        return f"{kind}_{counter[kind]}"

    return Mutated(x, _rename(x, fn))


_SIDE_STRIP = [
    (re.compile(r"(?i)left|right"), ""),
    (re.compile(r"(?i)(^|(?<=[_\-./]))(l|r|lft|rgt)(?=[_\-./]|$)"), ""),
    (re.compile(r"^[LR](?=[A-Z])"), ""),
    (re.compile(r"(?i)(^|(?<=[_\-./]))(arm|leg|hand|foot)[lr](?=[_\-./\d]|$)"), r"\2"),
    (re.compile(r"(?i)(^|(?<=[_\-./]))[lr](arm|leg|hand|foot)(?=[_\-./\d]|$)"), r"\2"),
]

CONVENTIONS = {  # side -> new name
    "l_": lambda s, n: f"{s[0]}_{n}",
    "Left": lambda s, n: f"{s.capitalize()}{n[:1].upper()}{n[1:]}",
    "_L": lambda s, n: f"{n}_{s[0].upper()}",
    "lft": lambda s, n: f"{'lft' if s == 'left' else 'rgt'}_{n}",
    "LArm": lambda s, n: f"{s[0].upper()}{n[:1].upper()}{n[1:]}",
    "arm1": lambda s, n: f"{n}{1 if s == 'left' else 2}",  # a number: no side at all
    "german": lambda s, n: f"{'links' if s == 'left' else 'rechts'}_{n}",
    "spanish": lambda s, n: f"{n}_{'izquierdo' if s == 'left' else 'derecho'}",
}


def _strip_side(name: str) -> str:
    for rx, rep in _SIDE_STRIP:
        name = rx.sub(rep, name)
    name = re.sub(r"[_\-]{2,}", "_", name).strip("_-")
    return name or "x"


def sides(convention: str):
    """Side words rewritten in another convention (a name's side read with laban's own
    rule on the original, then its side token replaced)."""
    def mutate(x: ET.Element, rng) -> Mutated:
        from laban.backends.robots.anatomy import _side_word
        used: set[str] = set()

        def fn(name, kind):
            side = _side_word([name])
            new = CONVENTIONS[convention](side, _strip_side(name)) if side else name
            while new in used:
                new += "_"
            used.add(new)
            return new

        return Mutated(x, _rename(x, fn))
    mutate.__name__ = f"sides_{convention}"
    return mutate


def shuffled(x: ET.Element, rng) -> Mutated:
    """Links and joints in a random order."""
    kids = list(x)
    for k in kids:
        x.remove(k)
    for i in rng.permutation(len(kids)):
        x.append(kids[i])
    return Mutated(x)


def _add_link(x: ET.Element, name: str, parent: str, xyz=(0, 0, 0), rpy=(0, 0, 0), mass: float | None = None):
    ln = ET.SubElement(x, "link", name=name)
    if mass is not None:
        i = ET.SubElement(ln, "inertial")
        ET.SubElement(i, "mass", value=repr(mass))
        ET.SubElement(i, "inertia", ixx="1e-6", iyy="1e-6", izz="1e-6", ixy="0", ixz="0", iyz="0")
    j = ET.SubElement(x, "joint", name=f"{name}_joint", type="fixed")
    ET.SubElement(j, "parent", link=parent)
    ET.SubElement(j, "child", link=name)
    ET.SubElement(j, "origin", xyz=_s(xyz), rpy=_s(rpy))
    return ln


def sensor_frames(x: ET.Element, rng) -> Mutated:
    """Fixed sensor frames (imu, camera, force-torque, massless or zero-mass) on about half
    the links, within 2 cm of the link's origin."""
    for k, ln in enumerate(list(_links(x))):
        if rng.random() < 0.5:
            kind = ("imu", "camera_optical_frame", "ft_sensor", "marker")[k % 4]
            _add_link(x, f"{kind}_{k}", ln.get("name"), rng.uniform(-0.02, 0.02, 3), rng.uniform(-3, 3, 3),
                      mass=0.0 if k % 3 == 0 else None)
    return Mutated(x)


def tool_frames(x: ET.Element, rng) -> Mutated:
    """A massless ``tool0`` frame 10 cm beyond each arm's last link, along its forearm (an
    end-effector frame for a planner): nothing physical."""
    an = _anatomy(x)
    P = an.tree.poses()
    for side, a in an.arms.items():
        last = an.tree.joints[a.output[-1]].child
        f = a.forearm or a.upper
        d = P[f[1]][:3, 3] - P[f[0]][:3, 3]
        d = P[last][:3, :3].T @ (d / max(float(np.linalg.norm(d)), 1e-9))
        _add_link(x, f"{side}_tool0", last, 0.1 * d)
    return Mutated(x)


def dummy_links(x: ET.Element, rng) -> Mutated:
    """Every actuated joint split into a fixed joint (its origin) to a massless dummy link
    and the joint itself at the dummy's origin."""
    for j in [j for j in _joints(x) if j.get("type") != "fixed"]:
        name = j.get("name")
        par = j.find("parent")
        o = _origin(j)
        _add_link(x, f"{name}_dummy", par.get("link"), _v(o.get("xyz")), _v(o.get("rpy")))
        par.set("link", f"{name}_dummy")
        o.set("xyz", "0 0 0")
        o.set("rpy", "0 0 0")
    return Mutated(x)


def negative_axes(x: ET.Element, rng) -> Mutated:
    """About half the actuated joints with their axis written negative (limits negated and
    swapped: the same motion, the joint value's sign flipped)."""
    flipped = set()
    mimicked = {m.get("joint") for m in x.iter("mimic")}
    for j in _joints(x):
        if j.get("type") not in ("revolute", "continuous", "prismatic") or j.find("mimic") is not None:
            continue
        if j.get("name") in mimicked or rng.random() < 0.5:
            continue
        ax = j.find("axis")
        if ax is None:
            ax = ET.SubElement(j, "axis", xyz="1 0 0")
        ax.set("xyz", _s(-_v(ax.get("xyz"))))
        lim = j.find("limit")
        if lim is not None and lim.get("lower") is not None and lim.get("upper") is not None:
            lo, hi = float(lim.get("lower")), float(lim.get("upper"))
            lim.set("lower", repr(-hi))
            lim.set("upper", repr(-lo))
        flipped.add(j.get("name"))
    return Mutated(x, flipped=flipped)


def _rand_rot(rng) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, a, b, c = q
    return np.array([[1 - 2 * (b * b + c * c), 2 * (a * b - c * w), 2 * (a * c + b * w)],
                     [2 * (a * b + c * w), 1 - 2 * (a * a + c * c), 2 * (b * c - a * w)],
                     [2 * (a * c - b * w), 2 * (b * c + a * w), 1 - 2 * (a * a + b * b)]])


def _reframe_child(x: ET.Element, child: str, Q: np.ndarray) -> None:
    """Express everything attached to link ``child`` in its frame rotated by ``Q`` (the
    link's new frame = old frame . Q): inertial, visual, collision and child joints' origins."""
    ln = next(ln for ln in _links(x) if ln.get("name") == child)
    for el in [e for e in ln if e.tag in ("inertial", "visual", "collision")]:
        o = _origin(el)
        R = Q.T @ _mat(_v(o.get("rpy")))
        o.set("xyz", _s(Q.T @ _v(o.get("xyz"))))
        o.set("rpy", _s(_rpy(R)))
        if el.tag == "inertial":  # the tensor is in the inertial frame: unchanged with it
            pass
    for j in _joints(x):
        if j.find("parent").get("link") == child:
            o = _origin(j)
            o.set("xyz", _s(Q.T @ _v(o.get("xyz"))))
            o.set("rpy", _s(_rpy(Q.T @ _mat(_v(o.get("rpy"))))))


def rotated_frames(x: ET.Element, rng) -> Mutated:
    """About half the joints' frames rotated (origin rpy) by a random rotation, the axis and
    the child link's contents written in the rotated frame: the same robot."""
    for j in list(_joints(x)):
        if rng.random() < 0.5:
            continue
        Q = _rand_rot(rng)
        o = _origin(j)
        o.set("rpy", _s(_rpy(_mat(_v(o.get("rpy"))) @ Q)))
        ax = j.find("axis")
        if j.get("type") != "fixed" or ax is not None:
            if ax is None:
                ax = ET.SubElement(j, "axis", xyz="1 0 0")
            ax.set("xyz", _s(Q.T @ _v(ax.get("xyz"), (1, 0, 0))))
        _reframe_child(x, j.find("child").get("link"), Q)
    return Mutated(x)


def _new_root(x: ET.Element, name: str, R: np.ndarray, jtype: str = "fixed") -> np.ndarray:
    """A new root link ``name`` holding the old root by a ``jtype`` joint rotated by R (the
    old root's frame in the new one); returns the new -> old rotation."""
    children = {j.find("child").get("link") for j in _joints(x)}
    old = next(ln.get("name") for ln in _links(x) if ln.get("name") not in children)
    ln = ET.Element("link", name=name)
    x.insert(0, ln)
    j = ET.SubElement(x, "joint", name=f"{name}_to_{old}", type=jtype)
    ET.SubElement(j, "parent", link=name)
    ET.SubElement(j, "child", link=old)
    ET.SubElement(j, "origin", xyz="0 0 0", rpy=_s(_rpy(R)))
    return R.T


def root_rotation(kind: str):
    R = {"y_up": _mat((-math.pi / 2, 0, 0)), "x_up": _mat((0, math.pi / 2, 0)),
         "facing_minus_x": _mat((0, 0, math.pi)), "facing_y": _mat((0, 0, math.pi / 2))}[kind]

    def mutate(x: ET.Element, rng) -> Mutated:
        return Mutated(x, root_rot=_new_root(x, "model_root", R))
    mutate.__name__ = f"root_{kind}"
    return mutate


def _free(x: ET.Element, name: str) -> str:
    taken = {ln.get("name") for ln in _links(x)}
    while name in taken:
        name = "_" + name
    return name


def world_link(x: ET.Element, rng) -> Mutated:
    """A massless ``world`` link fixed above the root."""
    return Mutated(x, root_rot=_new_root(x, _free(x, "world"), np.eye(3)))


def floating_root(x: ET.Element, rng) -> Mutated:
    """A ``world`` link with a floating joint to the root."""
    return Mutated(x, root_rot=_new_root(x, _free(x, "world"), np.eye(3), "floating"))


def planar_root(x: ET.Element, rng) -> Mutated:
    """A ``world`` link with a planar joint to the root (a mobile base)."""
    m = Mutated(x, root_rot=_new_root(x, "odom", np.eye(3), "planar"))
    j = _joints(x)[-1]
    ET.SubElement(j, "axis", xyz="0 0 1")
    return m


def continuous(x: ET.Element, rng) -> Mutated:
    """Revolute joints whose range is a full turn or more written continuous (limits kept
    for effort and velocity only)."""
    for j in _joints(x):
        lim = j.find("limit")
        if j.get("type") == "revolute" and lim is not None:
            if float(lim.get("upper", 0)) - float(lim.get("lower", 0)) >= 2 * math.pi - 1e-3:
                j.set("type", "continuous")
    return Mutated(x)


def continuous_all(x: ET.Element, rng) -> Mutated:
    """Every revolute joint written continuous (its limits gone: not the same robot)."""
    for j in _joints(x):
        if j.get("type") == "revolute":
            j.set("type", "continuous")
            lim = j.find("limit")
            if lim is not None:
                lim.attrib.pop("lower", None)
                lim.attrib.pop("upper", None)
    return Mutated(x, changes="every joint unlimited")


def _write_stl(path: Path, v: np.ndarray, f: np.ndarray) -> None:
    import struct
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    with path.open("wb") as fh:
        fh.write(b"\0" * 80 + struct.pack("<I", len(f)))
        for k in range(len(f)):
            fh.write(struct.pack("<12fH", *n[k], *tri[k].ravel(), 0))


def meshes_in_mm(x: ET.Element, rng) -> Mutated:
    """Every mesh rewritten as a binary STL in millimetres, its ``scale`` multiplied by 0.001
    (a CAD export): the same shapes."""
    import tempfile
    from laban.backends.capsules import read_mesh
    out = Path(tempfile.mkdtemp(prefix="laban_mm_"))
    done: dict[str, str] = {}
    for k, m in enumerate(x.iter("mesh")):
        fn = m.get("filename", "")
        if fn not in done:
            v, f = read_mesh(Path(fn))
            if not len(f):
                continue
            dst = out / f"mesh_{k}.stl"
            _write_stl(dst, v * 1000.0, f)
            done[fn] = str(dst)
        m.set("filename", done[fn])
        sc = _v(m.get("scale"), (1, 1, 1)) * 0.001
        m.set("scale", _s(sc))
    return Mutated(x)


def mimic_fingers(x: ET.Element, rng) -> Mutated:
    """The actuated joints past each arm's last joint (its hand's) written as mimic joints of
    the first one: a gripper driven by one motor."""
    an = _anatomy(x)
    js = {j.get("name"): j for j in _joints(x)}
    hands: dict[str, list[str]] = {}
    for side, a in an.arms.items():  # the joints past the arm's own (a gripper on its chain)
        wrist = an.tree.joints[a.output[-1]].child
        hands.setdefault(side, []).extend(j.name for j in an.tree.subtree_joints(wrist) if j.actuated)
    for joints in hands.values():
        for j in joints[1:]:
            if js[j].find("mimic") is None:
                ET.SubElement(js[j], "mimic", joint=joints[0], multiplier="1.0", offset="0")
    return Mutated(x)


def wrists_welded(x: ET.Element, rng) -> Mutated:
    """Every arm joint after the elbow welded (fixed): a 4-DOF arm (or fewer) whose forearm
    no longer turns at the wrist. The upper arm, and where the forearm starts, stay."""
    an = _anatomy(x)
    js = {j.get("name"): j for j in _joints(x)}
    for a in an.arms.values():
        if a.forearm is None:
            continue
        start = next(k for k, j in enumerate(a.chain.joints) if j.child == a.forearm[0])
        for j in a.chain.joints[start + 1:]:
            js[j.name].set("type", "fixed")
    return Mutated(x, changes="wrists welded", expect={"ignore_groups": True})


def upper_arm_split(x: ET.Element, rng) -> Mutated:
    """A roll joint added half-way along each upper arm (an 8-DOF arm of a 7-DOF one): the
    upper arm's frames stay where they are; the group gains the roll joint."""
    an = _anatomy(x)
    js = {j.get("name"): j for j in _joints(x)}
    for side, a in an.arms.items():
        elbow = next(j for j in a.chain.joints if j.child == a.upper[1])
        el = js[elbow.name]
        o = _origin(el)
        off = _v(o.get("xyz"))
        if float(np.linalg.norm(off)) < 1e-3:
            continue
        mid = f"{side}_upper_arm_roll_link"
        ln = ET.SubElement(x, "link", name=mid)
        del ln
        j = ET.SubElement(x, "joint", name=f"{side}_upper_arm_roll", type="revolute")
        ET.SubElement(j, "parent", link=el.find("parent").get("link"))
        ET.SubElement(j, "child", link=mid)
        ET.SubElement(j, "origin", xyz=_s(off / 2), rpy="0 0 0")
        ET.SubElement(j, "axis", xyz=_s(off / np.linalg.norm(off)))
        ET.SubElement(j, "limit", lower="-1.5", upper="1.5", effort="10", velocity="2")
        el.find("parent").set("link", mid)
        o.set("xyz", _s(off / 2))
    return Mutated(x, changes="a roll joint in each upper arm", expect={"ignore_groups": True})


def _anatomy(x: ET.Element):
    from laban.backends.robots.anatomy import analyse
    from laban.backends.robots.urdf_tree import read_tree
    return analyse(read_tree(Path("model.urdf"), ET.tostring(x, encoding="unicode")))


def _remove_subtree(x: ET.Element, joint: str) -> None:
    """Remove ``joint`` and everything below its child link."""
    js = {j.get("name"): j for j in _joints(x)}
    doomed_links, stack = set(), [js[joint].find("child").get("link")]
    while stack:
        ln = stack.pop()
        doomed_links.add(ln)
        stack += [j.find("child").get("link") for j in js.values() if j.find("parent").get("link") == ln]
    for j in list(js.values()):
        if j.find("child").get("link") in doomed_links:
            x.remove(j)
    for ln in _links(x):
        if ln.get("name") in doomed_links:
            x.remove(ln)


def no_head(x: ET.Element, rng) -> Mutated:
    """The head (its joints and everything they carry) removed: no_head, the rest the same."""
    an = _anatomy(x)
    if an.head is not None:
        _remove_subtree(x, an.head.joints[0])
    return Mutated(x, changes="no head", expect={"head": None})


def no_torso_joint(x: ET.Element, rng) -> Mutated:
    """The trunk's joints (torso yaw, lift, waist) welded: no torso joint, the rest the same."""
    an = _anatomy(x)
    for j in _joints(x):
        if j.get("name") in an.trunk_joints:
            j.set("type", "fixed")
    return Mutated(x, changes="trunk welded", expect={"torso_yaw": None})


MUTATIONS = {f.__name__: f for f in (
    neutral, *(sides(c) for c in CONVENTIONS), shuffled, sensor_frames, tool_frames, dummy_links, negative_axes,
    rotated_frames, *(root_rotation(k) for k in ("y_up", "x_up", "facing_minus_x", "facing_y")),
    world_link, floating_root, planar_root, continuous, continuous_all, no_head, no_torso_joint, meshes_in_mm,
    mimic_fingers, wrists_welded, upper_arm_split)}


# -- the anatomy signature ----------------------------------------------------------------

def signature(tree, an, m: Mutated | None = None) -> dict:
    """What init guessed, comparable across mutations: frames by position (original root
    frame, q = 0), joints by their original names, axes in the original root frame."""
    names = m.names if m else {}
    R = m.root_rot if m else np.eye(3)
    P = tree.poses()  # every new root here sits at the old root's origin

    def at(link):
        return tuple(float(x) for x in np.round(R @ P[link][:3, 3], 4) + 0.0)

    def jn(j):
        return names.get(j, j)

    out = {"up": tuple(float(x) for x in np.round(R @ an.up_world, 3) + 0.0),
           "forward": tuple(float(x) for x in np.round(R @ an.forward_world, 3) + 0.0)}
    for side, a in sorted(an.arms.items()):
        out[f"{side}_arm"] = (at(a.upper[0]), at(a.upper[1]))
        out[f"{side}_forearm"] = (at(a.forearm[0]), at(a.forearm[1])) if a.forearm else None
        out[f"{side}_group"] = tuple(jn(j) for j in a.group)
    out["head"] = (at(an.head.frame), tuple(jn(j) for j in an.head.joints)) if an.head else None
    out["torso_yaw"] = jn(an.torso_yaw) if an.torso_yaw else None
    out["midline"] = an.midline
    if an.midline:  # an arm turning on its base has no front: forward is the root's x by convention
        del out["forward"]
    return out


def _same(a, b, tol: float = 2e-3) -> bool:
    """Equal, numbers within ``tol`` (positions are rounded: 0.0869 vs 0.087)."""
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y, tol) for x, y in zip(a, b))
    if isinstance(a, (float, int, np.floating)) and isinstance(b, (float, int, np.floating)) \
            and not isinstance(a, bool) and not isinstance(b, bool):
        return abs(float(a) - float(b)) <= tol
    return a == b


def differences(s0: dict, s1: dict) -> dict:
    """The keys whose values differ (numbers within 2 mm / 0.002)."""
    return {k: (s0.get(k), s1.get(k)) for k in sorted(set(s0) | set(s1)) if not _same(s0.get(k), s1.get(k))}


def _expected(s0: dict, s1: dict, m: Mutated) -> tuple[dict, dict]:
    """The two signatures to compare: the original's with what the mutation changes, the
    groups (and where a forearm ends) left out when it changes the arms' joints."""
    e = dict(m.expect)
    if e.pop("ignore_groups", False):
        s0, s1 = dict(s0), dict(s1)
        for s in (s0, s1):
            for k in [k for k in s if k.endswith("_group")]:
                del s[k]
            for k in [k for k in s if k.endswith("_forearm") and s[k]]:
                s[k] = s[k][0]
    return {**s0, **e}, s1


def resolve(model: str) -> Path:
    p = Path(model)
    if p.is_file():
        return p
    bundled = ROOT / "backends" / "robots" / model / "robot.toml"
    if bundled.is_file():
        import tomllib
        from laban.backends.robots.description import example_robot_data_dir
        ref = tomllib.loads(bundled.read_text())["urdf"]
        if ref.startswith("example-robot-data:"):
            return example_robot_data_dir() / ref.split(":", 1)[1]
        return bundled.parent / ref
    from laban.backends.robots.description import example_robot_data_dir
    return example_robot_data_dir() / model


def mutate(path: Path, name: str, seed: int = 0) -> Mutated:
    x = load(path)
    m = MUTATIONS[name](x, np.random.default_rng(seed))
    return m


def analyse_text(text: str, path: Path):
    from laban.backends.robots.anatomy import analyse
    from laban.backends.robots.urdf_tree import read_tree
    tree = read_tree(path, text)
    return tree, analyse(tree)


def compare(path: Path, name: str, seed: int = 0) -> tuple[dict, dict, Mutated]:
    """(signature of the original, of the mutated model, the mutation)."""
    x = load(path)
    t0, a0 = analyse_text(ET.tostring(x, encoding="unicode"), path)
    m = mutate(path, name, seed)
    t1, a1 = analyse_text(ET.tostring(m.xml, encoding="unicode"), path)
    return signature(t0, a0), signature(t1, a1, m), m


def toml_signature(toml: Path, m: Mutated | None = None, vectors: bool = True) -> dict:
    """A robot.toml that ``robots init`` wrote, in the original's names (rest values of
    flipped joints negated): frames, segments, groups, torso, output, rest, ignored pairs.
    ``vectors``: also the [frames] axes and the head's facing (they are in link frames, which
    a mutation that rotates joint frames changes)."""
    import tomllib
    d = tomllib.loads(toml.read_text())
    names = m.names if m else {}
    flipped = m.flipped if m else set()

    def n(x):
        return names.get(x, x)

    out = {"rewrite": tuple(d.get("rewrite", ())), "torso": n(d["frames"]["torso"])}
    if vectors:
        out.update({k: tuple(d["frames"][k]) for k in ("forward", "left", "up")})
        out["root_up"] = tuple(d["frames"].get("root_up", (0.0, 0.0, 1.0)))
    for k, v in sorted(d.get("segments", {}).items()):
        out[f"segment {k}"] = (n(v.get("frame", "")), n(v.get("from", "")), n(v.get("to", "")),
                               tuple(v.get("facing", ())) if vectors else ())
    for k, v in sorted(d.get("groups", {}).items()):
        out[f"group {k}"] = tuple(n(j) for j in v)
    t = d.get("torso", {})
    out["torso yaw"] = (n(t.get("yaw_joint", "")), t.get("yaw_sign", 1.0) * (-1 if t.get("yaw_joint") in flipped else 1))
    out["output"] = tuple(n(j) for j in d["joints"]["output"])
    out["rest"] = tuple(sorted((n(j), round(-v if j in flipped else v, 3)) for j, v in d["joints"].get("rest", {}).items()))
    out["ignore"] = tuple(sorted(tuple(sorted((n(a), n(b)))) for a, b, *_ in d.get("collision", {}).get("ignore", ())))
    out["geometry"] = d.get("collision", {}).get("geometry")
    return out


def compare_init(path: Path, name: str, out: Path, seed: int = 0) -> tuple[dict, dict]:
    """``robots init`` on the model and on its mutation (written to ``out``): the two
    robot.toml signatures (see :func:`toml_signature`)."""
    from laban.backends.robots.init import init_robot
    out.mkdir(parents=True, exist_ok=True)
    m = mutate(path, name, seed)
    stem = path.stem
    mpath = out / f"{stem}-{name}.urdf"
    mpath.write_text(ET.tostring(m.xml, encoding="unicode"))
    orig = out / f"{stem}-original.urdf"  # the original as load() writes it (absolute meshes)
    orig.write_text(ET.tostring(load(path), encoding="unicode"))
    r0 = init_robot(orig, out / f"{stem}-original", force=True)
    r1 = init_robot(mpath, out / f"{stem}-{name}", force=True)
    vectors = name not in ("rotated_frames",) and not name.startswith("root_")
    return toml_signature(r0.path, vectors=vectors), toml_signature(r1.path, m, vectors=vectors)


def _label(model: str) -> str:
    return Path(model).stem if Path(model).suffix else model


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("models", nargs="*", default=list(MODELS))
    ap.add_argument("-m", "--mutation", action="append", choices=sorted(MUTATIONS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--write", type=Path, help="write each mutated URDF here (MODEL-MUTATION.urdf)")
    ap.add_argument("--init", type=Path, metavar="DIR", help="also run `robots init` on the original and the "
                    "mutated model (written to DIR) and compare the two robot.toml (rest, groups, ignored pairs)")
    ap.add_argument("--dump", type=Path, help="write the originals' signatures here (to diff two versions of laban)")
    args = ap.parse_args(argv)
    bad = 0
    dumped: dict[str, str] = {}
    for model in args.models:
        path = resolve(model)
        for name in args.mutation or list(MUTATIONS):
            try:
                s0, s1, m = compare(path, name, args.seed)
            except Exception as e:  # noqa: BLE001 - a row of the table, not the end of it
                print(f"{_label(model):14.14} {name:22} ERROR {type(e).__name__}: {str(e)[:200]}")
                bad += 1
                continue
            if args.write:
                args.write.mkdir(parents=True, exist_ok=True)
                stem = Path(model).stem if Path(model).suffix else model
                (args.write / f"{stem}-{name}.urdf").write_text(ET.tostring(m.xml, encoding="unicode"))
                (args.write / f"{stem}-{name}.names.json").write_text(json.dumps(
                    {"names": m.names, "flipped": sorted(m.flipped), "root_rot": m.root_rot.tolist()}, indent=1))
            if args.dump is not None:
                dumped.setdefault(model, repr(s0))
            diff = differences(*_expected(s0, s1, m))
            if diff and (not m.changes or m.expect):
                bad += 1
            print(f"{_label(model):14.14} {name:22} {'same' if not diff else 'DIFFERS' + (' (' + m.changes + ')' if m.changes else '')}")
            for k, (a, b) in diff.items():
                print(f"      {k}: {a}\n   -> {b}")
            if args.init is not None and not m.changes:
                try:
                    t0, t1 = compare_init(path, name, args.init, args.seed)
                except Exception as e:  # noqa: BLE001 - a row of the table
                    print(f"{'':14} {'':22} robot.toml ERROR {type(e).__name__}: {str(e)[:300]}")
                    bad += 1
                    continue
                tdiff = differences(t0, t1)
                bad += bool(tdiff)
                print(f"{'':14} {'':22} robot.toml {'same' if not tdiff else 'DIFFERS'}")
                for k, (a, b) in tdiff.items():
                    print(f"      {k}: {a}\n   -> {b}")
    if args.dump is not None:
        args.dump.write_text("\n".join(f"{k}: {v}" for k, v in dumped.items()) + "\n")
    return min(bad, 125)


if __name__ == "__main__":
    sys.exit(main())
