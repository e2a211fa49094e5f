"""The MuJoCo model of a robot, built from the same description the compiler used.

:func:`build_model` turns a :class:`~laban.backends.robots.Robot` into a :class:`SimModel`:

- the robot's URDF (``Robot.urdf_text()``: the project model, or the example-robot-data
  model with its ``package://`` meshes stripped), loaded by ``mujoco.MjSpec``; the root link
  is welded to the world (base fixed for the wheeled and the legged robots);
- every joint the trajectory does not drive (legs of the fixed-base humanoids, fingers,
  mimic joints) is *frozen*: deleted, its body welded at the rest angle. Equality
  constraints of mimic joints go with them (Pepper's 28 finger joints made stepping 4x
  slower);
- collision shapes: the URDF's primitives where the model has them (the project's Pepper,
  NAO and gestureBot); otherwise one convex hull per link of the model's own collision
  meshes (example-robot-data's STL/COLLADA files, read by ``capsules.py``; with
  ``[collision] geometry = "hull"`` declared, a big link whose hull fills deep
  concavities is cut into convex pieces, ``pieces.py``), or with
  ``collision="capsules"`` one capsule fitted per link; failing both, capsules along the
  kinematic tree (each link to each child, ends pulled back so capsules of consecutive
  links do not touch at the joint) plus a trunk capsule, sized from the shoulder width;
- armature and damping on each driven joint (URDF has neither), scaled with the robot's
  mass;
- one position actuator per driven joint, with ``kp = (M_ii + armature) * omega^2`` and
  critical damping ``kv = 2 sqrt(kp (M_ii + armature))`` at the joint's largest inertia over
  the rest pose and 32 sampled postures (``omega`` = 2 pi 8 Hz), forces limited by the URDF effort; gravity compensation on every body,
  routed through the actuators (``actgravcomp``) so it counts against the effort limit;
- contacts between *adjacent* links (a link and its nearest ancestor that has geometry,
  and links at most two joints apart) are excluded (``SimModel.excluded_pairs``); pairs
  already touching at the rest pose count only beyond their rest penetration
  (``SimModel.rest_depth``); every other contact is a self-collision. Contacts are
  detected on the simulated motion, not simulated (contact forces are off).

``mujoco`` is imported lazily inside the functions: importing this module is cheap.
"""

from __future__ import annotations

import math
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from laban.backends.robots import Robot
from laban.lang.errors import Diagnostic, LabanError, Severity

__all__ = ["SimModel", "ControllerConfig", "build_model", "sim_model_for", "select_gl", "DEFAULT_CONTROLLER",
           "package_roots", "piece_links"]


@dataclass(frozen=True)
class ControllerConfig:
    """The documented controller (docs/verify.md).

    ``bandwidth_hz`` [Hz]: natural frequency of each joint's PD loop at its largest inertia
    over the rest pose and ``gain_samples`` postures (seeded, within the limits; 0: rest only).
    ``damping_ratio``: of that loop. ``timestep`` [s]: MuJoCo step.
    ``armature_per_kg`` [kg m^2 / kg] and ``damping_per_kg`` [N m s / rad / kg]: joint
    armature and viscous damping, times the robot's total mass.
    ``velocity_feedforward``, ``gravity_compensation``: the two feed-forward terms.
    ``friction_deadband_rad`` [rad]: a joint with dry friction gets ``kp`` of at least its
    friction over this (the error at which the loop still pushes through the friction),
    up to ``MAX_OMEGA_DT``."""

    bandwidth_hz: float = 8.0
    gain_samples: int = 32
    damping_ratio: float = 1.0
    timestep: float = 0.004
    armature_per_kg: float = 5e-4
    damping_per_kg: float = 2e-3
    velocity_feedforward: bool = True
    gravity_compensation: bool = True
    friction_deadband_rad: float = math.radians(0.5)


MAX_OMEGA_DT = 0.6  # a loop's natural frequency [rad/s] times the step [s] stays below this (stable, well damped)


DEFAULT_CONTROLLER = ControllerConfig()


@dataclass
class SimModel:
    """A compiled MuJoCo model of one robot, with the maps playback and checks need.

    ``joints``: driven joints (the trajectory's joints) in actuator order; ``qpos_adr`` /
    ``dof_adr``: their addresses; ``kp``/``kv`` [N m/rad, N m s/rad]; ``effort`` [N m]
    (inf when the URDF gives none); ``geom_body``: body name of each geom;
    ``excluded_pairs``: body pairs whose contacts are ignored."""

    robot: Robot
    model: Any
    joints: list[str]
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    kp: np.ndarray
    kv: np.ndarray
    damping: np.ndarray
    effort: np.ndarray
    frozen: list[str]
    geom_body: list[str]
    excluded_pairs: list[tuple[str, str]] = field(default_factory=list)
    rest_depth: dict[tuple[str, str], float] = field(default_factory=dict)
    generated_geometry: bool = False
    geometry: str = "urdf"
    controller: ControllerConfig = DEFAULT_CONTROLLER
    spec_xml: str | None = None

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)


def select_gl() -> str:
    """The GL backend for offscreen rendering (``MUJOCO_GL``), set to ``egl`` if unset."""
    if "mujoco" in sys.modules and "MUJOCO_GL" not in os.environ:
        return "unknown"
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"] if os.environ["MUJOCO_GL"] != "glfw" else "")
    return os.environ["MUJOCO_GL"]


# -- helpers -------------------------------------------------------------------------------


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _axis_angle_quat(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = np.asarray(axis, float)
    axis = axis / (np.linalg.norm(axis) or 1.0)
    s = math.sin(angle / 2)
    return np.array([math.cos(angle / 2), *(axis * s)])


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / (np.linalg.norm(v) or 1.0)


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``v`` rotated by the unit quaternion ``q`` (w, x, y, z)."""
    q = q / (np.linalg.norm(q) or 1.0)
    return _quat_mul(_quat_mul(q, np.array([0.0, *v])), q * np.array([1.0, -1.0, -1.0, -1.0]))[1:]


def _body_parent(b) -> Any:
    p = b.parent
    return p if p is not None and p.name != "world" else None


_MIMIC_RE = re.compile(r"<mimic\b[^>]*/>|<mimic\b[^>]*>.*?</mimic>", re.S)


def _load_spec(robot: Robot):
    import mujoco

    # Without <mimic>: _freeze deletes their joint-coupling equalities anyway, and MuJoCo
    # warns on every build for a mimic of a joint the model lacks (alex_psyonic_hands).
    text = _MIMIC_RE.sub("", robot.urdf_text())
    # Fixed links stay bodies: segment frames (wrists, elbows) are often fixed links.
    try:
        spec = mujoco.MjSpec.from_string(text)
    except ValueError as e:
        raise _rejected(robot, e) from None
    spec.compiler.fusestatic = False
    spec.compiler.discardvisual = True
    # A link without <inertial> is massless (URDF; pinocchio, the compiler's model, reads it
    # so): MuJoCo's default would give it the mass of its collision shapes at 1000 kg/m^3
    # (romeo_laas_small's wrists carry a 0.22 m cylinder and a 65 mm sphere as massless
    # links: 2.3 kg of made-up hand, 165 kg of robot instead of 40.8).
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.balanceinertia = True  # romeo/icub inertias violate the triangle inequality
    spec.compiler.boundmass = 1e-4
    spec.compiler.boundinertia = 1e-7
    return spec


def _freeze(spec, robot: Robot, keep: set[str]) -> list[str]:
    """Delete every joint not in ``keep`` (welding its body at the rest angle)."""
    import mujoco

    frozen = []
    for eq in list(spec.equalities):  # mimic joints: joint-coupling equalities
        spec.delete(eq)
    for j in list(spec.joints):
        if j.name in keep:
            continue
        rest = float(robot.rest.get(j.name, 0.0))
        lo, hi = (float(j.range[0]), float(j.range[1])) if j.limited == mujoco.mjtLimited.mjLIMITED_TRUE else (-math.inf, math.inf)
        rest = min(max(rest, lo), hi)
        body = j.parent
        if abs(rest) > 1e-12 and j.type == mujoco.mjtJoint.mjJNT_HINGE:
            body.quat = _quat_mul(np.asarray(body.quat, float), _axis_angle_quat(j.axis, rest))
        elif abs(rest) > 1e-12 and j.type == mujoco.mjtJoint.mjJNT_SLIDE:  # a held lift: at its rest, as the IK has it
            body.pos = np.asarray(body.pos, float) + _rotate(np.asarray(body.quat, float), _unit(j.axis) * rest)
        frozen.append(j.name)
        spec.delete(j)
    return frozen


def _shoulder_width(robot: Robot, kin) -> float:
    """Distance between the shoulders [m] (scale of generated collision capsules)."""
    kin.set_q(kin.rest)
    w = kin.wrapper
    arms = [robot.segments[c] for c in ("left_arm", "right_arm") if c in robot.segments]
    if len(arms) == 1:  # one arm: twice its shoulder's distance from the torso frame's axis
        a = w.get_T_world_frame(arms[0].origin)[:3, 3]
        T = w.get_T_world_frame(robot.torso_frame)
        up = T[:3, :3] @ np.asarray(robot.laban_axes[2], float)
        d = a - T[:3, 3]
        return max(2 * float(np.linalg.norm(d - up * (d @ up))), 0.05)
    a = w.get_T_world_frame(arms[0].origin)[:3, 3]
    b = w.get_T_world_frame(arms[1].origin)[:3, 3]
    return max(float(np.linalg.norm(a - b)), 0.05)


def package_roots() -> dict[str, Path]:
    """Where ``package://`` URIs of the bundled URDFs resolve: {NAME: folder} (empty when
    example-robot-data is not installed; every other package: robots/packages.py)."""
    from laban.backends.robots.packages import example_robot_data_root

    root = example_robot_data_root()
    return {} if root is None else {"example-robot-data": root}


def _mesh_hulls(spec, robot: Robot, n_mass_bodies: int, max_points: int = 2000, min_share: float = 0.5,
                pieces: bool = False) -> int | None:
    """Convex hulls of the model's own collision meshes (MuJoCo computes the hull of the
    vertices), when at least ``min_share`` of the links with mass get one; with ``pieces``,
    a big link whose one hull fills deep concavities gets the convex pieces of
    ``pieces.py`` instead (one geom each). Returns how many links were cut into pieces
    (None: no hulls added)."""
    import mujoco

    from laban.backends.capsules import link_clouds

    clouds = link_clouds(robot.urdf_path, package_roots())
    bodies = {b.name: b for b in spec.bodies if b.name != "world"}
    dropped = {link for link, _why in robot.drop_shapes}  # declared in robot.toml [collision] drop
    hits = [(n, v) for n, v in clouds.items()
            if n in bodies and n not in dropped and not len(bodies[n].geoms) and len(v) >= 4]
    if not hits or len(hits) < min_share * max(n_mass_bodies, 1):
        return None
    cut = piece_links(robot, [n for n, _v in hits]) if pieces else {}
    for name, v in hits:
        shapes = cut.get(name)
        if shapes is None:
            if len(v) > max_points:  # the hull only needs the extreme points; thin big clouds evenly
                v = v[np.linspace(0, len(v) - 1, max_points).astype(int)]
            shapes = [v]
        for k, pts in enumerate(shapes):
            tag = f"hull_{name}" if len(shapes) == 1 else f"hull_{name}_{k}"
            mesh = spec.add_mesh()
            mesh.name = tag
            mesh.uservert = np.ascontiguousarray(pts, dtype=np.float32).ravel()
            mesh.maxhullvert = 64
            g = bodies[name].add_geom()
            g.type = mujoco.mjtGeom.mjGEOM_MESH
            g.meshname = mesh.name
            g.density = 0.0
            g.name = tag
    return len(cut)


def piece_links(robot: Robot, links: "list[str] | None" = None) -> dict[str, list[np.ndarray]]:
    """The convex pieces (``pieces.py``) of the robot's links (default: all with collision
    meshes) whose one hull is not faithful: {link: [vertices (n, 3) of each piece]}."""
    from laban.backends.capsules import link_meshes
    from laban.backends.pieces import link_pieces

    meshes = link_meshes(robot.urdf_path, package_roots())
    return link_pieces(meshes, list(meshes) if links is None else links)


def _mesh_capsules(spec, robot: Robot, n_mass_bodies: int, min_share: float = 0.5) -> bool:
    """Capsules fitted to the model's own collision meshes (capsules.py), when at least
    half of the links with mass get one. Returns whether they were added."""
    from laban.backends.capsules import fit_capsules

    caps = fit_capsules(robot.urdf_path, package_roots())
    bodies = {b.name: b for b in spec.bodies if b.name != "world"}
    dropped = {link for link, _why in robot.drop_shapes}
    hits = [c for c in caps.values() if c.link in bodies and c.link not in dropped and not len(bodies[c.link].geoms)]
    if not hits or len(hits) < min_share * max(n_mass_bodies, 1):
        return False
    for c in hits:
        _add_capsule(bodies[c.link], c, f"cap_{c.link}")
    return True


def _add_capsule(body: Any, c: Any, name: str) -> None:
    """The fitted capsule ``c`` (capsules.py) as a geom of ``body``: a sphere when its two
    ends coincide."""
    import mujoco

    g = body.add_geom()
    p0, p1 = np.asarray(c.p0), np.asarray(c.p1)
    if np.linalg.norm(p1 - p0) < 1e-4:
        g.type = mujoco.mjtGeom.mjGEOM_SPHERE
        g.pos = 0.5 * (p0 + p1)
    else:
        g.type = mujoco.mjtGeom.mjGEOM_CAPSULE
        g.fromto = np.concatenate([p0, p1])
    g.size = np.array([c.radius, 0.0, 0.0])
    g.name = name


def _generate_capsules(spec, robot: Robot, kin, width: float, only: "set[str] | None" = None,
                       sphere: bool = False) -> None:
    """Capsules along the tree for links that have no collision geometry (``only``: for
    these links only, without the trunk capsule; ``sphere``: one sphere per link instead)."""
    import mujoco

    r_limb = 0.11 * width
    bodies = [b for b in spec.bodies if b.name != "world"]
    has_geom = {b.name for b in bodies if len(b.geoms)}
    for b in bodies:
        if b.name in has_geom or (only is not None and b.name not in only):
            continue
        if sphere:
            g = b.add_geom()
            g.type = mujoco.mjtGeom.mjGEOM_SPHERE
            g.size = np.array([r_limb, 0.0, 0.0])
            g.name = f"fallback_{b.name}"
            continue
        kids = [c for c in bodies if c.parent is not None and c.parent.name == b.name]
        pull = 1.5 * r_limb
        # a child too near for a capsule (a sensor or tool frame on a hand) leaves the link a leaf
        kids = [c for c in kids if float(np.linalg.norm(np.asarray(c.pos, float))) >= 2 * pull + 0.2 * r_limb]
        for c in kids:
            p = np.asarray(c.pos, float)
            L = float(np.linalg.norm(p))
            u = p / L
            g = b.add_geom()
            g.type = mujoco.mjtGeom.mjGEOM_CAPSULE
            g.fromto = np.concatenate([u * pull, p - u * pull])
            g.size = np.array([r_limb, 0.0, 0.0])
            g.name = f"cap_{b.name}_{c.name}"
        if not kids and b.mass > 1e-3:  # hands, feet, sensors with mass: a small sphere
            g = b.add_geom()
            g.type = mujoco.mjtGeom.mjGEOM_SPHERE
            g.size = np.array([0.8 * r_limb, 0.0, 0.0])
            g.name = f"cap_{b.name}"
    # The trunk: from the torso origin up the Laban up axis to below the shoulders.
    torso = spec.body(robot.torso_frame)
    if torso is None or only is not None or not {"left_arm", "right_arm"} <= set(robot.segments):
        return
    kin.set_q(kin.rest)
    wr = kin.wrapper
    T_t = wr.get_T_world_frame(robot.torso_frame)
    mid = 0.5 * (wr.get_T_world_frame(robot.segments["left_arm"].origin)[:3, 3]
                 + wr.get_T_world_frame(robot.segments["right_arm"].origin)[:3, 3])
    mid_local = T_t[:3, :3].T @ (mid - T_t[:3, 3])
    up_local = np.asarray(robot.laban_axes[2], float)
    r_trunk = 0.28 * width
    top = mid_local - up_local * (r_trunk + 0.5 * r_limb)
    bottom = top - up_local * max(1.2 * width, 0.1)
    g = torso.add_geom()
    g.type = mujoco.mjtGeom.mjGEOM_CAPSULE
    g.fromto = np.concatenate([bottom, top])
    g.size = np.array([r_trunk, 0.0, 0.0])
    g.name = "cap_trunk"


def _adjacent_pairs(spec) -> list[tuple[str, str]]:
    """Links that touch by construction: a link and its nearest ancestor with geometry,
    and any two links at most two joints apart along the tree (a shoulder's pitch and
    roll links meet at one point; their shapes overlap there)."""
    out: set[tuple[str, str]] = set()
    bodies = [b for b in spec.bodies if b.name != "world"]
    has_geom = {b.name for b in bodies if len(b.geoms)}
    for b in bodies:
        if b.name not in has_geom:
            continue
        joints = len(b.joints)  # joints between b and the ancestor p
        found_geom_parent = False
        p = _body_parent(b)
        while p is not None and (joints <= 2 or not found_geom_parent):
            if p.name in has_geom:
                out.add(tuple(sorted((p.name, b.name))))
                found_geom_parent = True
            joints += len(p.joints)
            p = _body_parent(p)
    return sorted(out)


def _automatic_geometry(spec, robot: Robot, kin, n_geom_bodies: int, n_mass_bodies: int,
                        collision: str) -> tuple[bool, str]:
    """No ``[collision] geometry`` declared: the URDF's primitives when at least half the
    links with mass have one, else hulls, else fitted capsules, else tree capsules."""
    if n_geom_bodies >= 0.5 * max(n_mass_bodies, 1):
        return False, "urdf"
    if collision == "hulls" and _mesh_hulls(spec, robot, n_mass_bodies) is not None:
        return True, "mesh hulls"
    if _mesh_capsules(spec, robot, n_mass_bodies):
        return True, "mesh capsules"
    _generate_capsules(spec, robot, kin, _shoulder_width(robot, kin))
    return True, "tree capsules"


def mesh_only_links(robot: Robot) -> list[str]:
    """Links whose every collision shape in the URDF file is a mesh (they have no shape once
    meshes are stripped, unless the geometry or the fallback gives them one)."""
    from laban.backends.robots.urdf_tree import read_tree

    tree = read_tree(robot.urdf_path)
    return [ln.name for ln in tree.links.values() if ln.shapes and all(s == "mesh" for s in ln.shapes)]


def _declared_geometry(spec, robot: Robot, kin, n_mass_bodies: int) -> tuple[bool, str]:
    """``[collision] geometry`` (hull / capsule / urdf) on every link without a primitive,
    then ``[collision] fallback`` on the mesh-only links still without a shape."""
    geometry = robot.collision_geometry
    added = False
    cut = None
    if geometry == "hull":
        cut = _mesh_hulls(spec, robot, n_mass_bodies, min_share=0.0, pieces=True)
        added = cut is not None
    elif geometry == "capsule":
        # fitted to the collision meshes; links without any shape: along the tree (and the trunk)
        added = _mesh_capsules(spec, robot, n_mass_bodies, min_share=0.0)
        bodies = [b for b in spec.bodies if b.name != "world"]
        if sum(1 for b in bodies if len(b.geoms)) < 0.5 * max(n_mass_bodies, 1):
            _generate_capsules(spec, robot, kin, _shoulder_width(robot, kin))
            added = True
    label = {"hull": "mesh hulls", "capsule": "mesh capsules", "urdf": "urdf"}[geometry or "urdf"]
    if cut:
        label += f" ({cut} link{'s' if cut > 1 else ''} in convex pieces)"
    dropped = {link for link, _why in robot.drop_shapes}
    bodies = {b.name: b for b in spec.bodies if b.name != "world"}
    bare = [ln for ln in mesh_only_links(robot) if ln in bodies and ln not in dropped and not len(bodies[ln].geoms)]
    if bare and robot.collision_fallback != "none":
        if robot.collision_fallback == "capsule" and geometry != "capsule":
            _mesh_capsules_for(spec, robot, set(bare))
        bare = [ln for ln in bare if not len(bodies[ln].geoms)]
        if bare:
            _generate_capsules(spec, robot, kin, _shoulder_width(robot, kin), only=set(bare),
                               sphere=robot.collision_fallback == "sphere")
        label += f" + {robot.collision_fallback} fallback"
        added = True
    return added, label


def _mesh_capsules_for(spec, robot: Robot, links: set[str]) -> None:
    """Fitted capsules (capsules.py) on ``links`` only."""
    from laban.backends.capsules import fit_capsules

    caps = fit_capsules(robot.urdf_path, package_roots())
    bodies = {b.name: b for b in spec.bodies if b.name != "world"}
    for c in caps.values():
        if c.link not in links or c.link not in bodies or len(bodies[c.link].geoms):
            continue
        _add_capsule(bodies[c.link], c, f"fallback_{c.link}")


def _rejected(robot: Robot, e: Exception) -> LabanError:
    return LabanError(Diagnostic("ROB-E013", Severity.ERROR,
                                 f"{robot.path}: MuJoCo rejects the model {robot.urdf_path.name}: {e}",
                                 hint="`laban robots inspect` on the robot.toml shows the links and their inertias"))


def _compile(spec, robot: Robot):
    try:
        return spec.compile()
    except ValueError as e:
        raise _rejected(robot, e) from None


# -- the builder ---------------------------------------------------------------------------


def _collision_geometry(spec, robot: Robot, kin, collision: str) -> tuple[bool, str]:
    """The collision shapes (see the module docstring): (generated, which geometry)."""
    bodies = [b for b in spec.bodies if b.name != "world"]
    n_geom_bodies = sum(1 for b in bodies if len(b.geoms))
    n_mass_bodies = sum(1 for b in bodies if b.mass > 1e-3)
    if robot.collision_geometry is not None:
        generated, geometry = _declared_geometry(spec, robot, kin, n_mass_bodies)
    else:
        generated, geometry = _automatic_geometry(spec, robot, kin, n_geom_bodies, n_mass_bodies, collision)
    for g in spec.geoms:
        g.margin = 0.0
        g.contype, g.conaffinity = 1, 1
        g.condim = 1  # frictionless: contacts are a finding, not something to simulate finely
    return generated, geometry


def _drive(spec, robot: Robot, bodies: list, driven: list[str], controller: ControllerConfig) -> tuple[dict, float]:
    """Gravity compensation on ``bodies``, armature and damping (scaled with the robot's
    mass) on the driven joints: (joints by name, the damping)."""
    for b in bodies:
        b.gravcomp = 1.0 if controller.gravity_compensation else 0.0
    m0 = _compile(spec, robot)
    mass = float(m0.body_subtreemass[0])
    armature = controller.armature_per_kg * mass
    damping = controller.damping_per_kg * mass
    by_name = {j.name: j for j in spec.joints}
    missing = [j for j in driven if j not in by_name]
    if missing:
        raise LabanError(Diagnostic("VER-E001", Severity.ERROR,
                                    f"{robot.name}: the MuJoCo model has no joint {missing[0]!r}"))
    for name in driven:
        j = by_name[name]
        j.armature = armature
        j.damping = np.array([damping, 0.0, 0.0]) if np.ndim(j.damping) else damping
        j.actgravcomp = controller.gravity_compensation
    return by_name, damping


@dataclass
class _Gains:
    qadr: np.ndarray
    dadr: np.ndarray
    kp: np.ndarray
    kv: np.ndarray
    effort: np.ndarray


def _joint_inertia(m, d, qadr: np.ndarray, dadr: np.ndarray, held: np.ndarray, q) -> np.ndarray:
    """Each driven joint's inertia at ``q`` as its loop sees it: ``M_ii`` (armature
    included) for a joint the gestures move; for a joint no group moves (``held``: a wrist
    the IK holds) ``sum_j |M_ij|`` over the driven joints, since its loop's one job is to
    reject the coupling through which the arm's accelerations push it."""
    import mujoco

    d.qpos[qadr] = q
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    Md = M[np.ix_(dadr, dadr)]
    return np.where(held, np.abs(Md).sum(1), np.diag(Md))


def _gains(spec, robot: Robot, driven: list[str], controller: ControllerConfig, by_name: dict) -> _Gains:
    """PD gains from each joint's largest effective inertia over the rest pose and
    ``controller.gain_samples`` postures within the limits (armature included), URDF efforts."""
    import mujoco

    m1 = _compile(spec, robot)
    d1 = mujoco.MjData(m1)
    qadr = np.array([m1.jnt_qposadr[m1.joint(n).id] for n in driven], int)
    dadr = np.array([m1.jnt_dofadr[m1.joint(n).id] for n in driven], int)
    moved = {j for g in robot.groups.values() for j in g} | ({robot.torso_yaw_joint} if robot.torso_yaw_joint else set())
    held = np.array([n not in moved for n in driven])
    inertia = np.maximum(_joint_inertia(m1, d1, qadr, dadr, held, [robot.rest.get(n, 0.0) for n in driven]), 1e-6)
    if controller.gain_samples:
        # the loop keeps its bandwidth wherever the arm goes: a rest pose that folds the arm
        # (z1) or lays a link along its roll axis (panda_joint3) has a fraction of the
        # inertia the joint moves in a gesture, and gains from it alone lag there
        rng = np.random.default_rng(0)
        lo = np.array([robot.limits[n].lower for n in driven])
        hi = np.array([robot.limits[n].upper for n in driven])
        for _ in range(controller.gain_samples):
            inertia = np.maximum(inertia, _joint_inertia(m1, d1, qadr, dadr, held, rng.uniform(lo, hi)))
    w = 2 * math.pi * controller.bandwidth_hz
    kp = inertia * w * w
    # stiff enough to hold against the joint's dry friction: a PD loop stops wherever
    # kp * error is below the friction (z1's wrist roll, 1 N m of friction on a loop of
    # 18 N m/rad: pushed off by the arm, it stuck 3.0-3.1 deg from its still command);
    # never so stiff that the step cannot integrate it (omega * timestep <= MAX_OMEGA_DT)
    friction = np.asarray(m1.dof_frictionloss, float)[dadr]
    w_max = MAX_OMEGA_DT / controller.timestep
    kp = np.maximum(kp, np.minimum(friction / controller.friction_deadband_rad, inertia * w_max * w_max))
    kv = 2 * controller.damping_ratio * np.sqrt(kp * inertia)
    effort = np.array([float(by_name[n].actfrcrange[1]) if by_name[n].actfrclimited != mujoco.mjtLimited.mjLIMITED_FALSE
                       and by_name[n].actfrcrange[1] > 0 else math.inf for n in driven])
    return _Gains(qadr, dadr, kp, kv, effort)


def _actuate(spec, robot: Robot, driven: list[str], g: _Gains, by_name: dict, controller: ControllerConfig) -> None:
    """A position actuator (force-limited by the effort) and pos/vel/force sensors per driven joint."""
    import mujoco

    for i, name in enumerate(driven):
        a = spec.add_actuator()
        a.name = f"act_{name}"
        a.target = name
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_position(kp=float(g.kp[i]), kv=float(g.kv[i]))
        j = by_name[name]
        if math.isfinite(g.effort[i]):
            j.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
            j.actfrcrange = np.array([-g.effort[i], g.effort[i]])
        else:
            j.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
    for kind, t in (("pos", mujoco.mjtSensor.mjSENS_JOINTPOS), ("vel", mujoco.mjtSensor.mjSENS_JOINTVEL),
                    ("frc", mujoco.mjtSensor.mjSENS_JOINTACTFRC)):
        for name in driven:
            s = spec.add_sensor()
            s.name = f"{kind}_{name}"
            s.type = t
            s.objtype = mujoco.mjtObj.mjOBJ_JOINT
            s.objname = name
    spec.option.timestep = controller.timestep
    up = np.asarray(robot.root_up, float)
    spec.option.gravity = -9.81 * up / np.linalg.norm(up)  # the root is welded at the world's origin
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # Contacts are detected (checks.check_collisions), not simulated: a collision is a
    # finding in itself, and contact forces would turn it into tracking errors too.
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT


def _exclude(spec, robot: Robot) -> list[tuple[str, str]]:
    """Contacts excluded: adjacent links, and the pairs the description ignores."""
    excluded = _adjacent_pairs(spec)
    bodies = {b.name for b in spec.bodies}
    for a_name, b_name, _why in robot.ignore_contacts:  # declared in robot.toml [collision]
        missing = [n for n in (a_name, b_name) if n not in bodies]
        if missing:
            raise LabanError(Diagnostic("ROB-E002", Severity.ERROR,
                                        f"{robot.path}: collision.ignore names {', '.join(missing)}, which is not a "
                                        "body of the simulation model (fixed links are merged into their parent)",
                                        hint="name the moving link that carries the shape"))
        excluded.append(tuple(sorted((a_name, b_name))))
    for a_name, b_name in excluded:
        e = spec.add_exclude()
        e.bodyname1, e.bodyname2 = a_name, b_name
    return excluded


def _rest_depth(m2, robot: Robot, driven: list[str], qadr: np.ndarray) -> dict[tuple[str, str], float]:
    """Pairs already touching at the rest pose: their rest penetration is part of the
    shapes (fitted capsules are a little fat), so only deeper contact counts."""
    import mujoco

    d2 = mujoco.MjData(m2)
    d2.qpos[qadr] = [robot.rest.get(n, 0.0) for n in driven]
    m2.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    mujoco.mj_forward(m2, d2)
    m2.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    rest_depth: dict[tuple[str, str], float] = {}
    for c in d2.contact[: d2.ncon]:
        b1 = m2.body(m2.geom_bodyid[c.geom1]).name
        b2 = m2.body(m2.geom_bodyid[c.geom2]).name
        key = tuple(sorted((b1, b2)))
        rest_depth[key] = max(rest_depth.get(key, 0.0), -float(c.dist))
    return rest_depth


def build_model(robot: Robot, controller: ControllerConfig = DEFAULT_CONTROLLER, collision: str = "hulls") -> SimModel:
    """Build the MuJoCo model of ``robot`` (see the module docstring). ~5-20 ms."""
    from laban.backends.kinematics import kinematics_for

    kin = kinematics_for(robot)
    spec = _load_spec(robot)
    driven = [j for j in robot.joints if j not in robot.mimic]
    frozen = _freeze(spec, robot, set(driven))
    bodies = [b for b in spec.bodies if b.name != "world"]
    generated, geometry = _collision_geometry(spec, robot, kin, collision)
    by_name, damping = _drive(spec, robot, bodies, driven, controller)
    g = _gains(spec, robot, driven, controller, by_name)
    _actuate(spec, robot, driven, g, by_name, controller)
    excluded = _exclude(spec, robot)
    model = _compile(spec, robot)
    rest_depth = _rest_depth(model, robot, driven, g.qadr)
    geom_body = [model.body(model.geom_bodyid[i]).name for i in range(model.ngeom)]
    return SimModel(robot=robot, model=model, joints=driven, qpos_adr=g.qadr, dof_adr=g.dadr, kp=g.kp, kv=g.kv,
                    damping=np.full(len(driven), damping), effort=g.effort, frozen=frozen, geom_body=geom_body,
                    excluded_pairs=sorted({tuple(sorted(p)) for p in excluded}), rest_depth=rest_depth,
                    generated_geometry=generated, geometry=geometry, controller=controller, spec_xml=None)


_CACHE: dict[tuple[int, ControllerConfig], tuple[Robot, SimModel]] = {}


def sim_model_for(robot: Robot, controller: ControllerConfig = DEFAULT_CONTROLLER) -> SimModel:
    """The cached :class:`SimModel` of a robot (built once per process, Robot and controller)."""
    key = (id(robot), controller)
    hit = _CACHE.get(key)
    if hit is None or hit[0] is not robot:
        hit = (robot, build_model(robot, controller))
        _CACHE[key] = hit
    return hit[1]
