"""``laban robots init MODEL.urdf [-o DIR]``: a draft robot.toml from a kinematic tree.

1. :func:`laban.backends.robots.anatomy.analyse` finds the arms, the head, the torso frame,
   the torso yaw joint and the Laban axes (up from the model's geometry, y-up roots too);
2. the draft is written and loaded (so it passes the same validation as a hand-written one);
3. the rest posture: per arm, the first of a few candidate poses (hanging slightly out with
   the elbow a little bent; lower forward; forward) that the IK reaches, that touches
   nothing the zero pose does not, and that the arm holds within 80 % of its effort;
4. the collision pairs that touch at rest *and* in at least 90 % of sampled postures
   (shapes that overlap by construction: padding spheres, convex hulls of concave parts)
   are declared ignored, each with the measurement as its reason; pairs that touch at rest
   only are left to the verifier's rest baseline and listed for a person to check.

Everything guessed is printed, with what a person should check.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from laban.backends.robots.anatomy import Anatomy, analyse, axis_name
from laban.backends.robots.description import example_robot_data_dir, load_robot
from laban.backends.robots.urdf_tree import UrdfTree, read_tree
from laban.lang.errors import Diagnostic, LabanError, Severity

__all__ = ["InitReport", "init_robot", "draft_toml"]

REST_EFFORT_SHARE = 0.8  # a rest pose must hold within this share of each arm joint's effort
REST_CLEARANCE = 0.03  # [m] a rest pose keeps the arm this far from links it is not that close to at q = 0
REST_ARM_ERROR_DEG = 20.0  # [deg] a rest candidate the upper arm reaches within this is reached
STRUCTURAL_SHARE = 0.9  # a pair touching in this share of sampled postures overlaps by construction
N_SAMPLES = 48


@dataclass
class InitReport:
    path: Path
    robot: str
    guessed: list[str] = field(default_factory=list)
    check: list[str] = field(default_factory=list)
    seconds: float = 0.0


def _urdf_ref(urdf: Path, out_dir: Path) -> tuple[str, bool]:
    """The ``urdf`` value and whether it is an example-robot-data model."""
    try:
        erd = example_robot_data_dir().resolve()
        rel = urdf.resolve().relative_to(erd)
        return f"example-robot-data:{rel.as_posix()}", True
    except (LabanError, ValueError):
        return os.path.relpath(urdf.resolve(), out_dir.resolve()), False


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        r = round(v, 4)
        return repr(0.0 if r == 0 else r)
    if isinstance(v, (int,)):
        return str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    raise TypeError(type(v))


def _fmt_axis(v, axes) -> str:
    """An axis of [frames]: 4 decimals, or 9 when 4 would leave the three axes further from
    orthogonal than the loader accepts (a torso frame turned off the body's axes: a URDF
    whose joint frames are rotated and their children compensated)."""
    r4 = [[round(x, 4) for x in a] for a in axes]
    dots = [sum(x * y for x, y in zip(r4[i], r4[j])) for i, j in ((0, 1), (0, 2), (1, 2))]
    if max(abs(d) for d in dots) <= 1e-7:
        return _fmt(list(v))
    return "[" + ", ".join(repr(round(float(x), 9) + 0.0) for x in v) + "]"


def _key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_\-]+", k) else _fmt(k)


def draft_toml(an: Anatomy, name: str, urdf_ref: str, *, strip: bool | None, rest: dict[str, float],
               ignore: list[tuple[str, str, str]], geometry: str, effort: list[str] = ()) -> str:
    """The text of a robot.toml for the anatomy ``an`` (comments say what was guessed)."""
    t: UrdfTree = an.tree
    L = [f"# Drafted by `laban robots init` from {t.path.name}: check the lines marked CHECK.",
         f"name = {_fmt(name)}",
         f"description = {_fmt(f'{t.name} ({len(t.actuated)} actuated joints), drafted by laban robots init')}",
         f"urdf = {_fmt(urdf_ref)}",
         f"rewrite = {_fmt(_rules(an))}"]
    if strip is not None:
        L.append(f"strip_meshes = {_fmt(strip)}")
    fwd, left, up = (_fmt_axis(a, an.axes_torso) for a in an.axes_torso)
    L += ["", "[frames]", f"torso = {_fmt(an.torso_frame)}  # where the arms{' and the head' if an.head else ''} attach",
          f"forward = {fwd}  # CHECK: the root's {axis_name(an.forward_world)} axis made level",
          f"left = {left}",
          f"up = {up}  # from {an.up_from}"]
    if not np.allclose(an.root_up, (0, 0, 1)):
        L.append(f"root_up = {_fmt(list(an.root_up))}  # the root frame is not z-up: gravity acts along minus this")
    L += _segments_groups(an)
    L += _joints(an, rest, effort)
    L += ["", "[collision]", f"geometry = {_fmt(geometry)}",
          'fallback = "capsule"  # links whose only shape is a mesh the geometry cannot use',
          '# start = "auto"  # auto (the default) | tolerated | checked: the start pose rule (docs/robots.md)']
    if ignore:
        L.append("ignore = [")
        L += [f"  {_fmt(list(p))}," for p in ignore]
        L.append("]")
    L += ["", "[reach]", "collision_tilt_deg = 60.0  # a colliding key pose may leave its symbols by up to this (ROB-W008)",
          ""]
    return "\n".join(L)


def _rules(an: Anatomy) -> list[str]:
    """The rewrite rules for the limbs the anatomy lacks."""
    rules = []
    if an.head is None:
        rules.append("no_head")
    elif an.head.yaw and not an.head.pitch:
        rules.append("head_yaw_only")
    elif an.head.pitch and not an.head.yaw:
        rules.append("head_pitch_only")
    if len(an.arms) == 1:
        rules.append("one_arm_midline" if an.midline else "one_arm")
    if any(a.forearm is None for a in an.arms.values()):
        rules.append("forearm_follows_upper_arm")
    return rules + ["torso_turn_to_head", "nearest_reachable"]


def _segments_groups(an: Anatomy) -> list[str]:
    """The [segments], [groups] and [torso] lines."""
    L = ["", "[segments]"]
    if an.head is not None:
        R = an.tree.poses()[an.head.frame][:3, :3]
        facing = [float(round(x, 4)) + 0.0 for x in (R.T @ an.forward_world)]
        L.append(f"head = {{ frame = {_fmt(an.head.frame)}, facing = {_fmt(facing)} }}  # CHECK: the face looks "
                 "forward at q = 0")
    for side in ("right", "left"):
        a = an.arms.get(side)
        if a is None:
            continue
        L.append(f"{side}_arm = {{ from = {_fmt(a.upper[0])}, to = {_fmt(a.upper[1])} }}  # side from {a.side_from}")
        if a.forearm is not None:
            L.append(f"{side}_forearm = {{ from = {_fmt(a.forearm[0])}, to = {_fmt(a.forearm[1])} }}")
    L += ["", "[groups]"]
    if an.head is not None:
        L.append(f"head = {_fmt(an.head.joints)}")
    for side in ("right", "left"):
        if side in an.arms:
            L.append(f"{side}_arm = {_fmt(an.arms[side].group)}")
    if an.torso_yaw:
        L += ["", "[torso]", f"yaw_joint = {_fmt(an.torso_yaw)}", f"yaw_sign = {_fmt(an.torso_yaw_sign)}"]
    return L


def _joints(an: Anatomy, rest: dict[str, float], effort: list[str] = ()) -> list[str]:
    """The [joints] and [joints.rest] lines (``effort``: comment lines on efforts to check)."""
    output = ([an.torso_yaw] if an.torso_yaw else []) + (an.head.joints if an.head else [])
    for side in ("left", "right"):
        if side in an.arms:
            output += [j for j in an.arms[side].output if j not in output]
    L = ["", "[joints]", f"output = {_fmt(output)}",
         "velocity_scale = 0.9",
         "velocity_max = 3.0  # [rad/s] gestures need no more (some URDFs carry placeholder limits)",
         "acceleration = 15.0"] + [f"# {e}" for e in effort] + [
         "", "[joints.rest]  # CHECK: measured by robots init (see its report)"]
    for j, v in rest.items():
        if abs(v) > 1e-9:
            L.append(f"{_key(j)} = {_fmt(float(v))}")
    return L


_MESH_TAG = re.compile(r"<mesh\b")


def _has_meshes(t: UrdfTree) -> bool:
    return any("mesh" in ln.shapes for ln in t.links.values())


def _geometry(t: UrdfTree, urdf: Path) -> str:
    """``hull`` when the model's collision meshes can be read for most links that use them,
    else ``urdf`` (primitives, and the fallback on mesh-only links)."""
    shaped = [ln for ln in t.links.values() if ln.shapes]
    heavy = [ln for ln in t.links.values() if ln.mass > 1e-3]
    if not _has_meshes(t):
        # primitives on most links: use them; (almost) none: capsules along the tree
        return "urdf" if len(shaped) >= 0.5 * max(len(heavy), 1) else "capsule"
    from laban.backends.capsules import link_clouds
    from laban.backends.simmodel import package_roots

    try:
        clouds = link_clouds(urdf, package_roots())
    except Exception:  # noqa: BLE001 - an unreadable mesh only means: no hulls
        return "urdf"
    users = [ln for ln in t.links.values() if "mesh" in ln.shapes]
    if len([u for u in users if u.name in clouds]) >= 0.5 * len(users):
        return "hull"
    return "urdf" if len(shaped) - len(users) >= 0.5 * max(len(heavy), 1) else "capsule"


def init_robot(urdf: str | Path, out_dir: str | Path | None = None, *, name: str | None = None,
               force: bool = False) -> InitReport:
    """Write ``DIR/robot.toml`` for the model at ``urdf`` (see the module docstring)."""
    import time

    t0 = time.perf_counter()
    urdf = Path(urdf)
    tree = read_tree(urdf)
    name = name or re.sub(r"[^A-Za-z0-9_\-]+", "_", urdf.stem).strip("_") or "robot"
    out = Path(out_dir) if out_dir is not None else Path(name)
    toml = out / "robot.toml"
    if toml.exists() and not force:
        raise LabanError(Diagnostic("ROB-E011", Severity.ERROR, f"{toml} exists: not overwritten",
                                    hint="choose another -o DIR, or pass --force"))
    an = analyse(tree)
    if not an.arms:
        raise LabanError(Diagnostic("ROB-E012", Severity.ERROR,
                                    f"{urdf}: no arm found in the kinematic tree ({len(tree.actuated)} actuated "
                                    f"joints{'; ' + an.hand if an.hand else ''})",
                                    hint="laban needs a chain of at least two revolute joints that ends in a hand; "
                                         "`laban robots inspect` prints the tree"))
    _reject_locked_arms(urdf, an)
    out.mkdir(parents=True, exist_ok=True)
    ref, erd = _urdf_ref(urdf, out)
    # any mesh, visual ones too: placo and the simulation load the URDF's text, where a relative
    # mesh path resolves nowhere (Fourier GR1T2, airo-models' UR3e); laban never draws them
    strip = None if erd else (True if _has_meshes(tree) or _MESH_TAG.search(urdf.read_text()) else None)
    geometry = _geometry(tree, urdf)
    rest = _trunk_rest(an)
    toml.write_text(draft_toml(an, name, ref, strip=strip, rest=rest, ignore=[], geometry=geometry))
    report = InitReport(toml, name)
    try:
        robot = load_robot(toml)
        rest, notes = _rest_posture(robot, an, rest)
        report.guessed += notes
        toml.write_text(draft_toml(an, name, ref, strip=strip, rest=rest, ignore=[], geometry=geometry))
        robot = load_robot(toml)
        ignore, touching = _structural_pairs(robot)
        effort, effort_checks = _effort_shortfalls(robot)
        toml.write_text(draft_toml(an, name, ref, strip=strip, rest=rest, ignore=ignore, geometry=geometry,
                                   effort=effort))
        load_robot(toml)
    except Exception:
        toml.unlink(missing_ok=True)
        raise
    report.guessed = _summary(an, geometry, ignore) + report.guessed
    report.check = _missing_meshes(urdf) + _placeholder_limits(an) + list(an.checks) + [f"{a} and {b} touch at rest ({d * 1000:.0f} mm) but not in most postures: "
                                      "left to the verifier's rest baseline" for a, b, d in touching]
    report.check += effort_checks
    axes = (f"the Laban axes: `forward` is the root's {axis_name(an.forward_world)} axis; if the robot faces "
            "elsewhere, fix [frames]")
    report.check += [axes, "the head's `facing` assumes the face looks forward at q = 0"] if an.head else [axes]
    report.guessed += an.notes
    report.seconds = time.perf_counter() - t0
    return report


def _missing_meshes(urdf: Path) -> list[str]:
    """What init says when collision meshes cannot be read (no such file, or a format laban
    does not read): without them the contact model falls back to primitives or capsules,
    silently coarser than the robot."""
    from laban.backends.capsules import read_mesh_vertices
    from laban.backends.robots.packages import mesh_uris

    uris = mesh_uris(urdf)
    missing = [u for u, p in uris.items() if p is None]
    unread = [u for u, p in uris.items() if p is not None and not len(read_mesh_vertices(p))]
    out = []
    if missing:
        pkgs = sorted({m[len("package://"):].lstrip("/").partition("/")[0] for m in missing
                       if m.startswith("package://")})
        where = (f"set ROS_PACKAGE_PATH to the folder that holds {', '.join(f'`{p}`' for p in pkgs)} "
                 "(or keep the URDF inside its package folder)" if pkgs else "check the paths, relative to the URDF")
        out.append(f"{len(missing)} collision mesh file(s) not found (e.g. `{missing[0]}`): the collision geometry "
                   f"falls back to primitives or capsules; {where}, then run init again with --force")
    if unread:
        out.append(f"{len(unread)} collision mesh file(s) could not be read (e.g. `{unread[0]}`; laban reads STL, "
                   "COLLADA, OBJ and PLY): convert them, or their links fall back to primitives or capsules")
    return out


def _locked(j) -> bool:
    return j.type != "continuous" and not j.upper - j.lower > 1e-9


def _reject_locked_arms(urdf: Path, an: Anatomy) -> None:
    """An arm whose joints the URDF gives an empty range (``lower = upper``, exporters'
    placeholder for "no limit") cannot move: say so, not that its group turns nothing."""
    for side, arm in sorted(an.arms.items()):
        locked = [jn for jn in arm.group if _locked(an.tree.joints[jn])]
        if locked and len(locked) == len(arm.group):
            j = an.tree.joints[locked[0]]
            raise LabanError(Diagnostic("ROB-E012", Severity.ERROR,
                                        f"{urdf}:{j.line}: the {side} arm cannot move: the URDF gives "
                                        f"{', '.join(locked)} an empty range (lower = upper = {j.lower:g})",
                                        hint="exporters write lower = upper = 0 for 'no limit': put the joints' "
                                             "real limits in the URDF"))


def _placeholder_limits(an: Anatomy) -> list[str]:
    """Exporters often write ``velocity="0" effort="0"``: the compiler then times those
    joints by a default speed and checks no effort for them; the user should know."""
    moving = [j for j in an.tree.joints.values() if j.actuated]
    no_vel = [j.name for j in moving if not j.velocity > 0]
    no_eff = [j.name for j in moving if not j.effort > 0]
    locked = [j.name for j in moving if _locked(j)]
    out = [f"{len(locked)} joint(s) the URDF locks (lower = upper: {', '.join(locked[:4])}"
           f"{', ...' if len(locked) > 4 else ''}): they never move; if that is an exporter's placeholder, "
           "put their real limits in the URDF"] if locked else []
    if no_vel:
        out.append(f"{len(no_vel)} joint(s) with no velocity limit in the URDF (0 or none: {', '.join(no_vel[:4])}"
                   f"{', ...' if len(no_vel) > 4 else ''}): timed at the default 2 rad/s x velocity_scale; set "
                   "[joints] velocity = { JOINT = rad/s, default = ... } to the robot's")
    if no_eff:
        out.append(f"{len(no_eff)} joint(s) with no effort limit in the URDF ({', '.join(no_eff[:4])}"
                   f"{', ...' if len(no_eff) > 4 else ''}): no torque check for them (timing, holding, verify); "
                   "set [joints] effort = { JOINT = N m } to the robot's")
    return out


def _summary(an: Anatomy, geometry: str, ignore) -> list[str]:
    out = [f"up: {list(an.root_up)} in the root frame ({an.up_from}); torso frame {an.torso_frame}"]
    for side, a in sorted(an.arms.items()):
        fo = f", forearm {a.forearm[0]} -> {a.forearm[1]}" if a.forearm else ", no forearm (rule forearm_follows_upper_arm)"
        out.append(f"{side} arm (side from {a.side_from}): upper arm {a.upper[0]} -> {a.upper[1]}{fo}; "
                   f"group {', '.join(a.group)}")
    if len(an.arms) == 1 and an.midline:
        out.append("one arm, on the midline: rule one_arm_midline (it performs the left arm's symbols as written "
                   "when free)")
    elif len(an.arms) == 1:
        out.append("one arm: rule one_arm (the present arm performs the missing arm's symbols, mirrored, when free)")
    if an.head:
        out.append(f"head: {an.head.frame}, joints {', '.join(an.head.joints)}")
    else:
        out.append("no head (rule no_head)")
    out.append(f"torso yaw: {an.torso_yaw or 'none (rule torso_turn_to_head)'}")
    out.append(f"collision geometry: {geometry}; {len(ignore)} pair(s) ignored as overlapping by construction")
    return out


def _trunk_rest(an: Anatomy) -> dict[str, float]:
    """Prismatic trunk joints (a torso lift) at mid-range, and so the prismatic joints of an
    arm's chain that its group does not move (Stretch's lift and telescoping arm: at 0 the
    wrist sits on the base); others at 0 (clamped later)."""
    held = [j.name for a in an.arms.values() for j in a.chain.joints
            if j.type == "prismatic" and j.name not in a.output]
    rest = {}
    for jn in [*an.trunk_joints, *held]:
        j = an.tree.joints[jn]
        if j.type == "prismatic":
            rest[jn] = 0.5 * (j.lower + j.upper)
    return rest


class _Contacts:
    """Contacts on the verifier's model (the shapes of robot.toml [collision])."""

    def __init__(self, robot, kin, clearance: float = 0.0):
        import mujoco

        from laban.backends.simmodel import build_model

        self.mj = mujoco
        sm = build_model(robot)
        m = sm.model
        m.opt.disableflags = int(m.opt.disableflags) & ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        if clearance > 0:  # report pairs closer than this as (negative-depth) contacts
            m.geom_margin[:] = clearance / 2
        self.m, self.d, self.sm = m, mujoco.MjData(m), sm
        self.kin_idx = np.array([kin.index[j] for j in sm.joints])
        self.clearance = clearance

    def at(self, q_kin: np.ndarray) -> dict[tuple[str, str], float]:
        mj, m, d = self.mj, self.m, self.d
        d.qpos[self.sm.qpos_adr] = q_kin[self.kin_idx]
        mj.mj_kinematics(m, d)
        mj.mj_collision(m, d)
        out: dict[tuple[str, str], float] = {}
        for c in range(d.ncon):
            depth = -float(d.contact.dist[c])
            if depth <= -self.clearance:
                continue
            g1, g2 = d.contact.geom[c]
            a, b = sorted((self.sm.geom_body[g1], self.sm.geom_body[g2]))
            out[(a, b)] = max(out.get((a, b), 0.0), depth)
        return out


def _rest_posture(robot, an: Anatomy, rest: dict[str, float]) -> tuple[dict[str, float], list[str]]:
    from laban.backends.dynamics import dynamics_for
    from laban.backends.kinematics import kinematics_for

    kin = kinematics_for(robot)
    con = _Contacts(robot, kin, clearance=REST_CLEARANCE)
    dyn = dynamics_for(robot, kin.joint_names)
    q = kin.rest.copy()
    # pairs that touch in nearly every posture overlap by construction (a shoulder's shape
    # inside the torso's, an elbow's inside the upper arm's): _structural_pairs ignores them
    # once the rest is known, and how deep they overlap says nothing of the body's clearance
    # (romeo_laas_small: every hanging candidate sank such a pair 14-19 mm deeper than at
    # q = 0, and both arms rested forward)
    structural = {p for p, share in _sampled_shares(robot, kin, con).items() if share >= STRUCTURAL_SHARE}
    base = {p: d for p, d in con.at(q).items() if p not in structural}
    notes = []
    for side in ("right", "left"):
        if f"{side}_arm" not in robot.segments:
            continue
        gi = [kin.index[j] for j in robot.groups[f"{side}_arm"]]
        chosen = _arm_rest(robot, kin, con, dyn, q, base, side, structural)
        if chosen is None:
            notes.append(f"{side} arm rest: no candidate pose is free and holdable; the zero pose is kept (CHECK)")
            continue
        q[gi] = chosen[1][gi]
        notes.append(f"{side} arm rest: {chosen[0]}")
    kin.set_q(kin.rest)
    out = dict(rest)
    for j in robot.driven_joints:
        v = float(q[kin.index[j]])
        if abs(v) > 1e-4:
            out[j] = _round_inside(v, robot.limits[j].lower, robot.limits[j].upper)
    return out, notes


def _round_inside(v: float, lo: float, hi: float) -> float:
    """``v`` to the 4 decimals robot.toml carries, still inside [lo, hi] (a joint resting at
    its limit, 0.820305 rad, must not round to 0.8203 below it)."""
    r = round(v, 4)
    if r < lo:
        r = math.ceil(lo * 1e4) / 1e4
    if r > hi:
        r = math.floor(hi * 1e4) / 1e4
    return r


def _rest_candidates(side: str) -> list[tuple[str, tuple, tuple]]:
    """(label, upper-arm direction, forearm direction) of the rest poses tried, in order."""
    s = 1.0 if side == "left" else -1.0
    return [("hanging, slightly out", (0.0, 0.25 * s, -1.0), (0.35, 0.25 * s, -1.0)),
            ("hanging out, elbow bent", (0.1, 0.5 * s, -1.0), (1.0, 0.3 * s, -0.6)),
            ("low forward", (0.45, 0.3 * s, -1.0), (1.0, 0.2 * s, -0.5)),
            ("forward", (1.0, 0.3 * s, -0.6), (1.0, 0.1 * s, 0.0)),
            ("forward, elbow up", (1.0, 0.2 * s, -0.8), (0.6, 0.0, 0.8))]


def _arm_rest(robot, kin, con: "_Contacts", dyn, q: np.ndarray, base: dict, side: str,
              structural: "set[tuple[str, str]]" = frozenset()) -> tuple[str, np.ndarray] | None:
    """(label, configuration) of the first candidate rest pose of arm ``side`` that the IK
    reaches, that keeps REST_CLEARANCE from the body (pairs in ``structural``, overlapping
    by construction, do not count) and that the arm holds; else the one with the most
    clearance when it is nearly enough; else None."""
    from laban.backends.seeds import ik_starts

    group = robot.groups[f"{side}_arm"]
    gi = [kin.index[j] for j in group]
    starts = [q] + ik_starts(kin, list(group), 6)[1:]
    mine = [k for k, i in enumerate(dyn.usable_idx) if i in gi]
    best = None
    nearest = None  # (upper-arm error, label, q): the free, holdable pose nearest a candidate
    for label, u, f in _rest_candidates(side):
        tgt = {f"{side}_arm": np.asarray(u) / np.linalg.norm(u)}
        if f"{side}_forearm" in robot.segments:
            tgt[f"{side}_forearm"] = np.asarray(f) / np.linalg.norm(f)
        for st in starts:
            seed = q.copy()
            seed[gi] = st[gi]
            qs = kin.solve(seed, tgt, iterations=80, tol=1e-7)
            kin.set_q(qs)
            err = kin.errors_deg(tgt)[f"{side}_arm"]
            if mine and float(np.max(dyn.effort_shares(qs)[mine])) > REST_EFFORT_SHARE:
                continue
            # closer than REST_CLEARANCE to a link it is not that close to at q = 0
            depth = max([dc - max(base.get(p, -REST_CLEARANCE), -REST_CLEARANCE)
                         for p, dc in con.at(qs).items() if p not in structural] + [0.0])
            if err > REST_ARM_ERROR_DEG:
                if depth <= 0.001 and (nearest is None or err < nearest[0]):
                    nearest = (err, label, qs)
                continue
            if best is None or depth < best[0]:
                best = (depth, label, qs)
            if depth <= 0.001:
                return label, qs
    if best is not None and best[0] < REST_CLEARANCE + 0.02:
        return (f"{best[1]} ({(REST_CLEARANCE - best[0]) * 1000:.0f} mm from the body: the most clearance "
                "found; CHECK)", best[2])
    if nearest is not None:
        # an arm that reaches none of the candidates (z1's upper arm never points below its
        # shoulder): the nearest it gets, free and holdable, rather than the zero pose
        return f"as near {nearest[1]} as the arm gets ({nearest[0]:.0f} deg off; CHECK)", nearest[2]
    return None


def _held_out(kin, robot, side: str) -> tuple[np.ndarray, str] | None:
    """The arm held straight out, level: forward, else forward and out, else out to its
    side (pib's arms, whose shoulders turn forward only to their limits, reach no
    straight-forward pose within 20 deg, and init said nothing of their 1 N m efforts):
    (joint vector, which pose), None when the arm reaches none."""
    s = 1.0 if side == "left" else -1.0
    for pose, d in (("forward", (1.0, 0.0, 0.0)), ("forward and out", (0.7071, 0.7071 * s, 0.0)),
                    ("out to the side", (0.0, s, 0.0))):
        tgt = {f"{side}_arm": np.array(d)}
        if f"{side}_forearm" in robot.segments:
            tgt[f"{side}_forearm"] = np.array(d)
        q = kin.solve(kin.rest.copy(), tgt, iterations=80, tol=1e-7)
        kin.set_q(q)
        if kin.errors_deg(tgt)[f"{side}_arm"] <= 20.0:
            return q, pose
    return None


def _effort_shortfalls(robot) -> tuple[list[str], list[str]]:
    """Arm joints whose URDF effort cannot hold the arm straight out forward against
    gravity (the pose of the library's pointing gestures): (commented robot.toml lines
    with the torque it needs, report lines to check). A real robot that holds that pose
    has help the URDF does not model (a spring counterbalance, a gearbox's holding
    torque): a person who knows sets ``[joints] effort``; nothing is guessed here."""
    from laban.backends.dynamics import dynamics_for
    from laban.backends.kinematics import kinematics_for

    kin = kinematics_for(robot)
    dyn = dynamics_for(robot, kin.joint_names)
    lines: list[str] = []
    checks: list[str] = []
    needs: dict[str, float] = {}
    for side in ("right", "left"):
        if f"{side}_arm" not in robot.segments:
            continue
        found = _held_out(kin, robot, side)
        if found is None:
            continue
        q, pose = found
        share = dyn.effort_shares(q)
        g = dyn.gravity(q)
        group = set(robot.groups[f"{side}_arm"])
        for k, i in enumerate(dyn.usable_idx):
            j = kin.joint_names[i]
            if j in group and share[k] > 1.0:
                need, have = abs(float(g[i])), float(dyn.effort[i])
                needs[j] = round(need * 1.25, 1)
                checks.append(f"{j}: holding the {side} arm straight {pose} needs {need:.3g} N m against gravity, "
                              f"the URDF's effort limit is {have:.3g} N m: if the robot holds it (a spring "
                              "counterbalance the URDF does not model), set [joints] effort (a commented line "
                              "is in robot.toml); else verify fails those gestures for effort")
    kin.set_q(kin.rest)
    if needs:
        lines = ["CHECK: the URDF's efforts cannot hold the arm straight out (see the init report); if the robot "
                 "can (a counterbalance), say what it holds:",
                 "effort = { " + ", ".join(f"{_key(j)} = {v}" for j, v in needs.items()) + " }  # [N m], 1.25 x the "
                 "gravity torque of that pose"]
    return lines, checks


def _structural_pairs(robot) -> tuple[list[tuple[str, str, str]], list[tuple[str, str, float]]]:
    """(ignored: pairs touching at rest and in >= STRUCTURAL_SHARE of sampled postures,
    touching at rest only)."""
    from laban.backends.kinematics import kinematics_for

    kin = kinematics_for(robot)
    con = _Contacts(robot, kin)
    at_rest = {p: d for p, d in con.at(kin.rest).items() if d > 0.001}
    if not at_rest:
        return [], []
    shares = _sampled_shares(robot, kin, con)
    ignore, touching = [], []
    for p, d in sorted(at_rest.items()):
        share = shares.get(p, 0.0)
        if share >= STRUCTURAL_SHARE:
            ignore.append((p[0], p[1], f"overlap by construction: touch at rest ({d * 1000:.0f} mm) and in "
                                       f"{share:.0%} of {N_SAMPLES} sampled postures (robots init)"))
        else:
            touching.append((p[0], p[1], d))
    return ignore, touching


def _sampled_shares(robot, kin, con: "_Contacts") -> dict[tuple[str, str], float]:
    """Each pair that touches (depth > 0) in any of N_SAMPLES postures drawn uniformly within
    the driven joints' limits (seeded): the share of them it touches in. Every driven joint
    is drawn, so the answer does not depend on the rest of the arms."""
    rng = np.random.default_rng(0)
    idx = [kin.index[j] for j in robot.driven_joints]
    lo, hi = kin.lower[idx], kin.upper[idx]
    count: dict[tuple[str, str], int] = {}
    for _ in range(N_SAMPLES):
        q = kin.rest.copy()
        q[idx] = rng.uniform(lo, hi)
        for p, d in con.at(q).items():
            if d > 0.0:
                count[p] = count.get(p, 0) + 1
    return {p: c / N_SAMPLES for p, c in count.items()}
