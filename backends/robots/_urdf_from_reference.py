"""Regenerate laban's own mesh-free Pepper and NAO URDFs from the reference figures.

    python -m laban.backends.robots._urdf_from_reference

Reads the kinematic figures (joint origins, axes, limits, inertias) of the ros-naoqi
description files kept beside the repository (``../shared/reference/robots``; not part
of the project, not shipped), and writes ``pepper/pepper.urdf`` and ``nao/nao.urdf`` with
laban's own primitive collision shapes and an attribution header. Fingers, wheels,
sensors and meshes are left out; a few NAO inertias are widened to satisfy MuJoCo's
triangle inequality. After running it, rebuild the seed tables
(``python -m laban.backends.seeds pepper nao``).
"""
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

HERE = Path(__file__).resolve().parent
REF = str(HERE.parents[2] / "shared" / "reference" / "robots")


def _collision(xyz: str, geometry: str) -> list[str]:
    """One URDF <collision> element at ``xyz`` (no rotation)."""
    return ["    <collision>", f'      <origin xyz="{xyz}" rpy="0 0 0"/>',
            f"      <geometry>{geometry}</geometry>", "    </collision>"]

def vec(s): return [float(x) for x in s.split()]

def fmt(v): return " ".join(("%.6g" % x) for x in v)

def gen(ref_path, out_path, robot_name, keep_fixed, shapes, header, mimic_ok=True):
    root = ET.parse(ref_path).getroot()
    links = {l.get("name"): l for l in root.findall("link")}
    joints = []
    for j in root.findall("joint"):
        t = j.get("type")
        if t == "revolute" or (t == "fixed" and j.get("name") in keep_fixed):
            joints.append(j)
    keep_links = {"base_link"}
    for j in joints:
        keep_links.add(j.find("parent").get("link")); keep_links.add(j.find("child").get("link"))
    out = ['<?xml version="1.0"?>', header, f'<robot name="{robot_name}">']
    for ln in [l for l in links if l in keep_links]:
        out.append(f'  <link name="{ln}">')
        out.extend(_inertial(links[ln]))
        for shp in shapes.get(ln, []):
            out.extend(_shape(shp))
        out.append("  </link>")
    for j in joints:
        out.extend(_joint(j, mimic_ok))
    out.append("</robot>")
    open(out_path, "w").write("\n".join(out) + "\n")

def _inertial(l):
    ine = l.find("inertial")
    if ine is None:
        return []
    m = float(ine.find("mass").get("value"))
    if m <= 0:
        return []
    o = ine.find("origin"); I = ine.find("inertia")
    out = ["    <inertial>"]
    out.append(f'      <origin xyz="{fmt(vec(o.get("xyz")))}" rpy="0 0 0"/>' if o is not None else '      <origin xyz="0 0 0" rpy="0 0 0"/>')
    out.append(f'      <mass value="{m:.6g}"/>')
    iv = {k: float(I.get(k)) for k in ("ixx","ixy","ixz","iyy","iyz","izz")}
    import numpy as np
    M = np.array([[iv["ixx"], iv["ixy"], iv["ixz"]], [iv["ixy"], iv["iyy"], iv["iyz"]], [iv["ixz"], iv["iyz"], iv["izz"]]])
    w, V = np.linalg.eigh(M)
    # MuJoCo rejects principal inertias violating A + B >= C (a few NAO links): widen the small ones
    if w[0] + w[1] < 1.02 * w[2]:
        w[0] = w[1] = max(w[1], 0.52 * w[2])
        M = V @ np.diag(w) @ V.T
        iv = {"ixx": M[0,0], "ixy": M[0,1], "ixz": M[0,2], "iyy": M[1,1], "iyz": M[1,2], "izz": M[2,2]}
    vals = " ".join(f'{k}="{iv[k]:.6g}"' for k in ("ixx","ixy","ixz","iyy","iyz","izz"))
    out.append(f"      <inertia {vals}/>")
    out.append("    </inertial>")
    return out

def _shape(shp):
    kind = shp[0]
    if kind == "capsule_to":  # capsule from origin to the child joint origin / given point
        r, end = shp[1], shp[2]
        L = math.sqrt(sum(c*c for c in end))
        mid = [c/2 for c in end]
        # rotate z axis onto end direction
        ex = [c/L for c in end]
        pitch = math.atan2(math.hypot(ex[0], ex[1]), ex[2]); yaw = math.atan2(ex[1], ex[0])
        # a capsule as a cylinder and two spheres: urdfdom (pinocchio) has no capsule type
        out = ["    <collision>",
               f'      <origin xyz="{fmt(mid)}" rpy="0 {pitch:.6g} {yaw:.6g}"/>',
               f'      <geometry><cylinder radius="{r}" length="{L:.6g}"/></geometry>',
               "    </collision>"]
        for p in ([0.0, 0.0, 0.0], end):
            out.extend(_collision(fmt(p), f'<sphere radius="{r}"/>'))
        return out
    if kind == "box":
        size, xyz = shp[1], shp[2]
        return _collision(fmt(xyz), f'<box size="{fmt(size)}"/>')
    if kind == "sphere":
        r, xyz = shp[1], shp[2]
        return _collision(fmt(xyz), f'<sphere radius="{r}"/>')
    return []

def _joint(j, mimic_ok):
    t = j.get("type")
    out = [f'  <joint name="{j.get("name")}" type="{t}">',
           f'    <parent link="{j.find("parent").get("link")}"/>',
           f'    <child link="{j.find("child").get("link")}"/>']
    o = j.find("origin")
    xyz = vec(o.get("xyz")) if o is not None else [0,0,0]
    rpy = vec(o.get("rpy")) if o is not None and o.get("rpy") else [0,0,0]
    out.append(f'    <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>')
    if t == "revolute":
        a = vec(j.find("axis").get("xyz"))
        out.append(f'    <axis xyz="{fmt(a)}"/>')
        lim = j.find("limit")
        out.append(f'    <limit lower="{float(lim.get("lower")):.6g}" upper="{float(lim.get("upper")):.6g}" '
                   f'velocity="{float(lim.get("velocity")):.6g}" effort="{float(lim.get("effort")):.6g}"/>')
        m = j.find("mimic")
        if m is not None and mimic_ok:
            out.append(f'    <mimic joint="{m.get("joint")}" multiplier="{m.get("multiplier", "1")}" offset="{m.get("offset", "0")}"/>')
    out.append("  </joint>")
    return out

def pepper(out):
    S = {
        "torso": [("box", [0.16, 0.18, 0.26], [-0.02, 0, 0.0])],
        "Head": [("sphere", 0.095, [0.0, 0, 0.11])],
        "Pelvis": [("capsule_to", 0.07, [0, 0, -0.268])],
        "Tibia": [("box", [0.36, 0.36, 0.28], [-0.02, 0, -0.19])],
        "LBicep": [("capsule_to", 0.045, [0.1812, 0.015, 0.00013])],
        "RBicep": [("capsule_to", 0.045, [0.1812, -0.015, 0.00013])],
        "LForeArm": [("capsule_to", 0.035, [0.15, 0, 0])],
        "RForeArm": [("capsule_to", 0.035, [0.15, 0, 0])],
        "l_gripper": [("sphere", 0.04, [0.04, 0, 0])],
        "r_gripper": [("sphere", 0.04, [0.04, 0, 0])],
    }
    header = ("<!-- laban's own mesh-free Pepper 1.0 model (17 DOF, no fingers or wheels). Joint origins, axes,\n"
              "     limits and inertias are the figures of pepper_description (ros-naoqi, Apache-2.0);\n"
              "     collision geometry is laban's own primitive shapes. -->")
    gen(f"{REF}/pepper/pepper.urdf", out, "pepper", {"base_link_fixedjoint", "base_footprint_joint"}, S, header)

def nao(out):
    S = {
        "torso": [("box", [0.09, 0.13, 0.17], [-0.01, 0, 0.04])],
        "Head": [("sphere", 0.06, [0.0, 0, 0.06])],
        "LBicep": [("capsule_to", 0.028, [0.09, 0, 0])],
        "RBicep": [("capsule_to", 0.028, [0.09, 0, 0])],
        "LForeArm": [("capsule_to", 0.025, [0.05055, 0, 0])],
        "RForeArm": [("capsule_to", 0.025, [0.05055, 0, 0])],
        "l_wrist": [("capsule_to", 0.02, [0.058, 0, -0.0159])],
        "r_wrist": [("capsule_to", 0.02, [0.058, 0, -0.0159])],
        "LThigh": [("capsule_to", 0.022, [0, 0, -0.1])],
        "RThigh": [("capsule_to", 0.022, [0, 0, -0.1])],
        "LTibia": [("capsule_to", 0.022, [0, 0, -0.1029])],
        "RTibia": [("capsule_to", 0.022, [0, 0, -0.1029])],
        "l_ankle": [("box", [0.16, 0.08, 0.02], [0.02, 0, -0.035])],
        "r_ankle": [("box", [0.16, 0.08, 0.02], [0.02, 0, -0.035])],
    }
    header = ("<!-- laban's own mesh-free NAO V3.2 model (25 DOF, no fingers). Joint origins, axes, limits and\n"
              "     inertias are the figures of nao_description (ros-naoqi, BSD); collision geometry is\n"
              "     laban's own primitive shapes. -->")
    gen(f"{REF}/nao/nao.urdf", out, "nao", {"base_link_fixedjoint", "gaze_joint", "LLeg_effector_fixedjoint", "RLeg_effector_fixedjoint"}, S, header)

if __name__ == "__main__":
    if not Path(REF).is_dir():
        sys.exit(f"reference figures not found: {REF}")
    pepper(str(HERE / "pepper" / "pepper.urdf"))
    nao(str(HERE / "nao" / "nao.urdf"))
