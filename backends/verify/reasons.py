"""Why a verification failed: a *computed* reason for every error of a report.

The target of ``laban verify`` (issue 5) is that every bundled gesture passes on every
bundled robot, or fails for a named reason that is a real property of that robot. A
finding alone (a collision, a tracking error) does not say which: the same contact can
come from the score's pose on that body or from the compiler's motion between poses.
:func:`classify` looks at the evidence and names the reason; nothing is declared per
gesture or per robot.

==========  ==============  =================================================================
category    robot property  evidence
==========  ==============  =================================================================
body        yes             VER-E105: a key pose (``traj.keyframes``) inside the collision's
                            time window whose *commanded* configuration (the key frame's
                            positions) has that contact deeper than the verifier's threshold
                            (``Tolerances.collision_depth`` + the pair's rest / start-pose
                            penetration, ``checks.collision_baseline``): the score's pose
                            itself puts these links into each other on this robot.
path        no              VER-E105: the *commanded* motion has the contact, but the key
                            poses around it are free: the compiler's move between them
                            sweeps through the body.
effort      yes             VER-E104 / VER-E101 / simulated VER-E102/E103 / VER-E106 on a
                            joint (or, for the consequences, a joint of the same group) whose
                            static gravity torque at some commanded sample (``mj_rne`` with
                            zero velocity and acceleration on the verifier's model) exceeds
                            its URDF effort (``SimModel.effort``), and does so by the URDF's
                            own masses too (pinocchio, the compiler's dynamics): the robot
                            cannot hold the pose. (Where only the simulation's model needs
                            more, its masses are wrong: ``tracking``, laban's.) A VER-E105
                            where the commanded motion is free, the simulated one is not and
                            a joint above the links is saturated (with such a shortfall)
                            around that time: the arm sagged.
tracking    no              the commanded motion is fine but the simulated robot did not
                            follow it: controller lag, or saturation while *accelerating*
                            (holding the pose needs less than the effort: a slower motion
                            would track, the compiler's timing asked too much).
limits      no              a *commanded* VER-E102/E103: ``check_limits`` is the compiler's
                            gate, so such a trajectory did not come from ``laban compile``
                            (or the gate has a bug).
reach       yes             VER-E106 on a symbol the compiler reported out of this robot's
                            reach (ROB-W001 on the same symbol); or what would be ``body``
                            (or ``shape``) in a key pose the compiler could not free
                            (ROB-W005 at its symbol, on a robot whose description lets it
                            tilt poses off their symbols, ``[reach] collision_tilt_deg``)
                            where the links' own meshes collide: no pose of the arm near the
                            written one clears its body (an arm that cannot reach around it).
legibility  no              VER-E106 where the compiler's own key pose (commanded positions,
                            re-notated the same way) already shows another direction.
compile     no              the compiler rejected the gesture for this robot (its codes).
shape       no              what would be ``body``, on a model whose shapes are laban's hulls
                            of its meshes, where the link's own meshes (``meshes.py``) do not
                            collide in that key pose: laban's approximation, not the body
                            (``body`` after all when another link pair of the same two limbs
                            collides in that pose and its meshes confirm it: the pose fails
                            on the body whatever the hull of one link does).
==========  ==============  =================================================================

``path``, ``tracking``, ``limits``, ``legibility`` and ``compile`` are limits of laban to
fix, not properties of the robot. Only errors get a reason; the classification runs for
failing findings only (a passing run costs nothing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Iterable

import numpy as np

from laban.backends.trajectory import Trajectory
from laban.backends.verify.checks import Timeline, Tolerances, check_legibility, collision_baseline
from laban.backends.contact import DEPTH_TOL, body_joints, penetrations, raise_baseline
from laban.backends.simmodel import SimModel
from laban.backends.playback import SimResult
from laban.lang.errors import Diagnostic, Severity

__all__ = ["Reason", "CATEGORIES", "ROBOT_PROPERTY", "classify", "compile_reasons"]

ROBOT_PROPERTY: dict[str, bool] = {"body": True, "effort": True, "reach": True, "path": False, "tracking": False,
                                   "limits": False, "legibility": False, "compile": False, "shape": False}
CATEGORIES = tuple(ROBOT_PROPERTY)
_SAT_BEFORE = 0.1  # [s] a sag starts before the contact it causes
MODEL_GAP = 0.02  # a gravity torque the URDF's masses put this share below the simulation's is a model gap
_PAD_STEPS = 2  # collision_dt steps of slack between the simulated window and a key frame


@dataclass(frozen=True)
class Reason:
    """Why one error diagnostic (``code``) failed. ``message`` is the sentence without the
    category; ``str(reason)`` is ``"<category>: <message>"``."""

    category: str
    message: str
    code: str
    time: float | None = None
    joint: str | None = None
    links: tuple[str, str] | None = None

    @property
    def robot_property(self) -> bool:
        return ROBOT_PROPERTY[self.category]

    def __str__(self) -> str:
        return f"{self.category}: {self.message}"

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"category": self.category, "robot_property": self.robot_property,
                               "message": str(self), "code": self.code,
                               "time": None if self.time is None else round(self.time, 4)}
        if self.joint is not None:
            out["joint"] = self.joint
        if self.links is not None:
            out["links"] = list(self.links)
        return out


def _annotate(d: Diagnostic, r: Reason) -> Diagnostic:
    return replace(d, message=f"{d.message}; {r}", extra={**d.extra, "reason": r.category})


def compile_reasons(diags: Iterable[Diagnostic]) -> tuple[list[Reason], list[Diagnostic]]:
    """A gesture the compiler rejected: one ``compile`` reason per error."""
    reasons, out = [], []
    for d in diags:
        if d.severity is Severity.ERROR:
            r = Reason("compile", f"the compiler rejected it ({d.code})", d.code)
            reasons.append(r)
            d = _annotate(d, r)
        out.append(d)
    return reasons, out


# -- evidence ---------------------------------------------------------------------------------


class _Evidence:
    """Lazily computed facts about one run, shared by the rules below."""

    def __init__(self, sm: SimModel, traj: Trajectory, sim: SimResult, tl: Timeline, tol: Tolerances):
        self.sm, self.traj, self.sim, self.tl, self.tol = sm, traj, sim, tl, tol
        pos = {j: i for i, j in enumerate(traj.joints)}
        self.cols = np.array([pos[j] for j in sm.joints], int)
        self._grav: np.ndarray | None = None
        self._scan: dict | None = None
        self._cmd_leg: set | None = None
        self._limbs: dict[str, str] = {}
        self._kf_hits: dict[int, dict] = {}
        self._around: dict[int, tuple | None] = {}
        self.sat = np.abs(sim.tau) >= sm.effort * (1 - 1e-6)
        self.model_gap: dict[int, tuple[float, float, float]] = {}  # see shortfall

    # gravity ---------------------------------------------------------------------------------
    def gravity(self) -> np.ndarray:
        """|static gravity torque| [N m] (commanded samples x driven joints)."""
        if self._grav is None:
            import mujoco

            m = self.sm.model
            d = mujoco.MjData(m)
            P = np.asarray(self.traj.positions, float)[:, self.cols]
            out = np.zeros((len(P), len(self.sm.joints)))
            f = np.zeros(m.nv)
            d.qvel[:] = 0.0
            for k, q in enumerate(P):
                d.qpos[self.sm.qpos_adr] = q
                mujoco.mj_kinematics(m, d)
                mujoco.mj_comPos(m, d)
                mujoco.mj_comVel(m, d)
                mujoco.mj_rne(m, d, 0, f)  # zero velocity and acceleration: gravity alone
                out[k] = np.abs(f[self.sm.dof_adr])
            self._grav = out
        return self._grav

    def shortfall(self, i: int) -> tuple[float, float] | None:
        """(gravity torque [N m], time [s]) of joint ``i``'s worst commanded sample when it
        exceeds the joint's effort, on the verifier's model *and* on the URDF as the
        compiler reads it (pinocchio); else None. Where the two disagree (``model_gap``) the
        pose is one the URDF's robot holds: the simulation's model is wrong, not the robot."""
        eff = float(self.sm.effort[i])
        if not math.isfinite(eff):
            return None
        g = self.gravity()[:, i]
        k = int(np.argmax(g))
        if g[k] <= eff:
            return None
        gu = self.urdf_gravity(k, i)
        if gu <= eff and g[k] - gu > MODEL_GAP * g[k]:
            self.model_gap[i] = (float(g[k]), gu, float(self.traj.times[k]))
            return None
        return float(g[k]), float(self.traj.times[k])

    def urdf_gravity(self, k: int, i: int) -> float:
        """|static gravity torque| [N m] at driven joint ``i`` in commanded sample ``k`` by the
        URDF as pinocchio reads it (the compiler's dynamics, ``backends/dynamics.py``)."""
        from laban.backends.dynamics import dynamics_for
        from laban.backends.kinematics import kinematics_for

        kin = kinematics_for(self.sm.robot)
        if self.sm.joints[i] not in kin.index:
            return math.inf  # nothing to compare: the simulation's number stands
        dyn = dynamics_for(self.sm.robot, kin.joint_names)
        q = kin.rest.copy()
        for c, j in enumerate(self.traj.joints):
            if j in kin.index:
                q[kin.index[j]] = float(self.traj.positions[k][c])
        return abs(float(dyn.gravity(q)[kin.index[self.sm.joints[i]]]))

    def saturated(self, i: int, t0: float = -math.inf, t1: float = math.inf) -> bool:
        sel = (self.sim.times >= t0) & (self.sim.times <= t1)
        return bool(self.sat[sel, i].any())

    def effort_sentence(self, i: int) -> str:
        """The shortfall of joint ``i``, and whose number the limit is: the URDF's (a robot
        whose arm has help the URDF does not model, a spring counterbalance, holds more:
        robot.toml's ``[joints] effort`` says so; laban cannot know it) or robot.toml's."""
        g, t = self.shortfall(i)
        j = self.sm.joints[i]
        need = f"holding this pose needs {_nm(g)} N m at {j} (t={t:.2f} s)"
        if j in self.sm.robot.effort:
            return f"{need}, the effort robot.toml's [joints] effort gives it is {_nm(self.sm.effort[i])} N m"
        return (f"{need}, its URDF effort limit is {_nm(self.sm.effort[i])} N m: the robot as its URDF describes "
                f"it cannot hold it (if the real one does, with a spring counterbalance the URDF does not model, "
                f"set [joints] effort = {{ {j} = ... }} in robot.toml)")

    def group_joints(self, joints: Iterable[str]) -> list[int]:
        """Indices of ``joints``, of every driven joint in the same robot group and of the
        driven joints that carry them (a wrist no group moves falls with the arm it is on:
        pib's wrist_left, 1 N m, whipped past its velocity limit when the shoulder above it
        could not hold the arm, and was called `tracking`)."""
        names = set(joints)
        for js in self.sm.robot.groups.values():
            if names & set(js):
                names |= set(js)
        names |= {self.sm.joints[k] for j in list(names) if j in self.sm.joints
                  for k in self._carriers(self.sm.joints.index(j))}
        return [i for i, j in enumerate(self.sm.joints) if j in names]

    def _carriers(self, i: int) -> list[int]:
        """Driven joints on the bodies above driven joint ``i``'s body (nearest first)."""
        m = self.sm.model
        by_body: dict[int, list[int]] = {}
        for k, j in enumerate(self.sm.joints):
            by_body.setdefault(int(m.joint(j).bodyid[0]), []).append(k)
        out: list[int] = []
        b = int(m.body_parentid[int(m.joint(self.sm.joints[i]).bodyid[0])])
        while b > 0:
            out += by_body.get(b, [])
            b = int(m.body_parentid[b])
        return out

    def dynamic_cause(self, idx: list[int], t0: float, t1: float, what: str) -> Reason | None:
        """Saturation of one of ``idx`` in [t0, t1]: effort when it has a static
        shortfall, else a tracking reason (saturated while accelerating)."""
        sat = [i for i in idx if self.saturated(i, t0, t1)]
        for i in sat:
            if self.shortfall(i) is not None:
                return Reason("effort", f"{what}: {self.effort_sentence(i)}", "", joint=self.sm.joints[i])
        gap = [i for i in sat if i in self.model_gap]
        if gap:
            i = gap[0]
            g, gu, t = self.model_gap[i]
            return Reason("tracking", f"{what}: {self.sm.joints[i]} saturated at its effort limit "
                          f"({_nm(self.sm.effort[i])} N m); holding the pose at t={t:.2f} s needs {_nm(g)} N m on "
                          f"the simulation's model but {_nm(gu)} N m by the URDF's masses: laban's MuJoCo model "
                          "of the robot disagrees with its URDF (a laban bug, not the robot)", "",
                          joint=self.sm.joints[i])
        if sat:
            i = sat[0]
            g = float(self.gravity()[:, i].max())
            eff = float(self.sm.effort[i])
            slower = ("only a much slower motion would track" if g > 0.9 * eff else "a slower motion would track")
            return Reason("tracking", f"{what}: {self.sm.joints[i]} saturated at its effort limit "
                          f"({_nm(eff)} N m) while accelerating; holding the pose needs only "
                          f"{_nm(g)} N m ({100 * g / eff:.0f} %), so {slower}", "", joint=self.sm.joints[i])
        return None

    # collisions ------------------------------------------------------------------------------
    def collision_scan(self) -> dict:
        """Per body pair, the max penetration [m] on the simulated and on the commanded
        motion every ``collision_dt``, and the baseline of ``check_collisions``."""
        if self._scan is None:
            import mujoco

            sm, sim, tol = self.sm, self.sim, self.tol
            m = sm.model
            d = mujoco.MjData(m)
            step = max(1, int(round(tol.collision_dt / sm.timestep)))
            ks = np.arange(0, len(sim.times), step)
            flags = int(m.opt.disableflags)
            m.opt.disableflags = flags & ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
            try:
                base = collision_baseline(sm, d, sim.q_ref[0])
                sim_d = _pair_depths(sm, d, sim.q[ks])
                cmd_d = _pair_depths(sm, d, sim.q_ref[ks])
                kf_q = [np.asarray(k.positions, float)[self.cols] for k in self.traj.keyframes]
                kf_d = _pair_depths(sm, d, np.array(kf_q)) if kf_q else []
            finally:
                m.opt.disableflags = flags
            self._scan = {"times": sim.times[ks], "base": base, "sim": sim_d, "cmd": cmd_d, "kf": kf_d}
        return self._scan

    def limb(self, link: str) -> str:
        """The robot group (left_arm, head, ...) of the nearest driven joint above
        ``link``; ``"base"`` for links no driven joint moves."""
        if link not in self._limbs:
            m = self.sm.model
            group = {j: g for g, js in self.sm.robot.groups.items() for j in js}
            self._limbs[link] = next((group[j] for j in body_joints(m, m.body(link).id) if j in group), "base")
        return self._limbs[link]

    def limb_pair(self, pair: tuple[str, str]) -> tuple[str, str]:
        a, b = self.limb(pair[0]), self.limb(pair[1])
        return (a, b) if a <= b else (b, a)

    def keypose_collisions(self, k: int) -> dict[tuple[str, str], tuple[tuple[str, str], float]]:
        """Limb pair -> (deepest link pair, depth [m]) of the contacts over the threshold
        in key frame ``k``'s commanded configuration (distal link first)."""
        if k not in self._kf_hits:
            scan = self.collision_scan()
            out: dict = {}
            for pair, depth in scan["kf"][k].items():
                if depth <= self.tol.collision_depth + scan["base"].get(pair, 0.0):
                    continue
                key = self.limb_pair(pair)
                if key not in out or depth > out[key][1]:
                    out[key] = (self.distal_first(pair), depth)
            self._kf_hits[k] = out
        return self._kf_hits[k]

    def mesh_verdict(self, k: int, pair: tuple[str, str]) -> tuple[float, float] | None:
        """(mesh depth, allowed) [m] when key frame ``k``'s contact of ``pair`` exists only
        on laban's hulls: the links' own meshes penetrate no deeper than the threshold
        (plus their depth at the gesture's start); None when they do (or cannot tell)."""
        if "mesh" not in self.sm.geometry:
            return None
        from laban.backends.verify.meshes import mesh_depth

        robot = self.sm.robot
        kf = self.traj.keyframes[k]
        start = dict(zip(self.traj.joints, self.traj.positions[0]))
        at = dict(zip(self.traj.joints, kf.positions))
        rest = {j: robot.rest.get(j, 0.0) for j in robot.joints}
        d = mesh_depth(robot, {**rest, **at}, pair)
        if d is None:
            return None
        d0 = mesh_depth(robot, {**rest, **start}, pair) or 0.0
        allowed = self.tol.collision_depth + max(d0, 0.0)
        return (d, allowed) if d <= allowed else None

    def unfreed(self, k: int) -> tuple[Diagnostic, tuple[str, str], float] | None:
        """(the compiler's ROB-W005, a link pair, its depth [m]) when key frame ``k`` is a
        pose the compiler could not free although the description let it tilt poses off
        their symbols, and its deepest contact that the links' own meshes confirm (not
        only laban's hulls) is that pair; else None."""
        if k not in self._around:
            self._around[k] = None
            kf = self.traj.keyframes[k]
            spots = {(s.get("line"), s.get("col")) for s in kf.symbols}
            w = next((x for x in self.traj.diagnostics if x.code == "ROB-W005" and x.span is not None
                      and (x.span.line, x.span.col) in spots), None)
            if w is not None and self.sm.robot.collision_tilt_deg > 0:
                hits = sorted(self.keypose_collisions(k).values(), key=lambda h: -h[1])
                real = next((h for h in hits if self.mesh_verdict(k, tuple(sorted(h[0]))) is None), None)
                if real is not None:
                    self._around[k] = (w, real[0], real[1])
        return self._around[k]

    def mesh_confirmed(self, k: int, limbs: tuple[str, str], but: tuple[str, str]) -> tuple[tuple[str, str], float] | None:
        """(link pair, depth [m]) of the deepest contact other than ``but`` between the two
        limbs ``limbs`` (:meth:`limb_pair`) in key frame ``k``'s commanded configuration,
        over the threshold, that the links' own meshes confirm (deeper than the threshold
        plus their depth at the start); None when there is none (or the meshes cannot tell)."""
        if "mesh" not in self.sm.geometry:
            return None
        from laban.backends.verify.meshes import mesh_depth

        scan = self.collision_scan()
        robot = self.sm.robot
        rest = {j: robot.rest.get(j, 0.0) for j in robot.joints}
        start = {**rest, **dict(zip(self.traj.joints, self.traj.positions[0]))}
        at = {**rest, **dict(zip(self.traj.joints, self.traj.keyframes[k].positions))}
        for p2, depth in sorted(scan["kf"][k].items(), key=lambda kv: -kv[1]):
            if p2 == but or depth <= self.tol.collision_depth + scan["base"].get(p2, 0.0) \
                    or self.limb_pair(p2) != limbs:
                continue
            d = mesh_depth(robot, at, p2)
            if d is not None and d > self.tol.collision_depth + max(mesh_depth(robot, start, p2) or 0.0, 0.0):
                return self.distal_first(p2), depth
        return None

    def distal_first(self, pair: tuple[str, str]) -> tuple[str, str]:
        m = self.sm.model
        a, b = pair
        return (b, a) if len(body_joints(m, m.body(b).id)) > len(body_joints(m, m.body(a).id)) else (a, b)

    # legibility ------------------------------------------------------------------------------
    def commanded_illegible(self) -> set[tuple[float, str]]:
        """(time, column) of the symbols whose *commanded* key pose re-notates as another
        direction (check_legibility on the reference motion)."""
        if self._cmd_leg is None:
            sim = self.sim
            ref = SimResult(sim.times, sim.q_ref, sim.qd_ref, sim.q_ref, sim.qd_ref, sim.tau, 0.0)
            _, diags = check_legibility(self.sm, self.traj, ref, self.tl, self.tol)
            self._cmd_leg = {(d.extra.get("time"), d.extra.get("column")) for d in diags if d.code in ("VER-E106", "VER-N106")}
        return self._cmd_leg


def _nm(x: float) -> str:
    return f"{x:.3g}"  # 52.3, 22.3 (not 22 of 22), 1.61


def _pair_depths(sm: SimModel, d, Q: np.ndarray) -> list[dict[tuple[str, str], float]]:
    """For each configuration, the deepest penetration [m] of every touching body pair."""
    return [raise_baseline({}, penetrations(sm.model, d, sm.qpos_adr, sm.geom_body, q)) for q in Q]


def _intervals(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end] index runs where ``mask`` is true."""
    out, start = [], None
    for k, v in enumerate(mask):
        if v and start is None:
            start = k
        elif not v and start is not None:
            out.append((start, k - 1))
            start = None
    if start is not None:
        out.append((start, len(mask) - 1))
    return out


def _kf_label(kf, tl: Timeline, cols: set[str]) -> str:
    syms = [s for s in kf.symbols if s["column"] in cols] or list(kf.symbols)
    if not syms:
        return f"the key pose at {kf.time:.2f} s"
    s = syms[0]
    line = f", line {s['line']}" if s.get("line") is not None else ""
    return f"the key pose at {kf.time:.2f} s ({s['column']}: {s['value']}{line})"


# -- rules ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Contact:
    """One VER-E105's evidence: the pair (sorted and distal link first), its threshold
    [m], the depth series on the scan's times (simulated, commanded) and per key frame,
    the columns its links' joints drive."""

    pair: tuple[str, str]
    a: str
    b: str
    thr: float
    T: np.ndarray
    ds: np.ndarray
    dc: np.ndarray
    dk: list[float]
    cols: set[str]
    above: list[str]


def _contact(ev: _Evidence, d: Diagnostic) -> _Contact:
    a, b = str(d.extra.get("links", "/")).split("/", 1)
    pair = (a, b) if a <= b else (b, a)
    scan = ev.collision_scan()
    m = ev.sm.model
    above = body_joints(m, m.body(a).id) + body_joints(m, m.body(b).id)
    cols: set[str] = set()
    for j in above:
        cols |= set(ev.tl.columns_of_joint(j) or ())
    a, b = ev.distal_first(pair)  # "puts r_wrist into torso"
    return _Contact(pair, a, b, ev.tol.collision_depth + scan["base"].get(pair, 0.0), scan["times"],
                    np.array([row.get(pair, 0.0) for row in scan["sim"]]),
                    np.array([row.get(pair, 0.0) for row in scan["cmd"]]),
                    [row.get(pair, 0.0) for row in scan["kf"]], cols, above)


def _collision(ev: _Evidence, d: Diagnostic) -> Reason:
    c = _contact(ev, d)
    T = c.T
    pad = _PAD_STEPS * ev.tol.collision_dt + 1e-6
    cmd_runs = _intervals(c.dc > c.thr)
    reasons: list[Reason] = []
    for s0, s1 in _intervals(c.ds > c.thr) or [(int(np.argmin(np.abs(T - d.extra.get("time", 0.0)))),) * 2]:
        ta, tb = float(T[s0]), float(T[s1])
        runs = [(float(T[c0]), float(T[c1]), float(c.dc[c0:c1 + 1].max())) for c0, c1 in cmd_runs
                if T[c0] <= tb + pad and T[c1] >= ta - pad]
        lo = min([ta] + [r[0] for r in runs]) - pad
        hi = max([tb] + [r[1] for r in runs]) + pad
        hit = [k for k, kf in enumerate(ev.traj.keyframes) if lo <= kf.time <= hi and c.dk[k] > c.thr]
        if hit:
            reasons.append(_pose_collides(ev, d, c, max(hit, key=lambda k: c.dk[k])))
        elif runs:
            reasons.append(_path_collides(ev, d, c, max(runs, key=lambda r: r[2])))
        else:
            reasons.append(_sim_collides(ev, d, c, s0, s1))
    # A laban limitation in any window must not hide behind a robot property elsewhere.
    laban = [r for r in reasons if not r.robot_property]
    r = (laban or reasons)[0]
    if len(reasons) > 1:
        others = sorted({x.category for x in reasons} - {r.category})
        if others:
            r = replace(r, message=f"{r.message} (also {', '.join(others)} at other times)")
    return r


def _shape(ev: _Evidence, d: Diagnostic, k: int, pair: tuple[str, str], depth: float, cols: set[str]) -> Reason | None:
    """``shape`` instead of ``body`` when only laban's hulls collide in key frame ``k``."""
    v = ev.mesh_verdict(k, pair)
    if v is None:
        return None
    kf = ev.traj.keyframes[k]
    a, b = ev.distal_first(pair)
    meshes = f"{-v[0] * 1000:.0f} mm apart" if v[0] < 0 else f"{v[0] * 1000:.0f} mm into each other"
    body = ev.mesh_confirmed(k, ev.limb_pair(pair), tuple(sorted(pair)))
    if body is not None:
        # the same two limbs collide in this pose where the meshes agree: the pose fails on
        # the body whatever laban's hull of this one link does (PR2 `sorry2`: a finger 60 mm
        # into the base, the meshes too; its fingertip 46 mm into the hull, 6 mm in the meshes)
        (a2, b2), d2 = body
        return Reason("body", f"{_kf_label(kf, ev.tl, cols)} puts {a2} into {b2} on {ev.sm.robot.name} (the pose "
                      f"itself collides: {d2 * 1000:.0f} mm, the links' own meshes too); {a} is {depth * 1000:.0f} mm "
                      f"into laban's convex hull of {b} there (its meshes {meshes})", d.code, kf.time,
                      links=tuple(sorted(pair)))
    return Reason("shape", f"{_kf_label(kf, ev.tl, cols)} puts {a} {depth * 1000:.0f} mm into laban's convex hull "
                  f"of {b} on {ev.sm.robot.name}, but the links' own meshes are {meshes} ({v[1] * 1000:.0f} mm "
                  "allowed): the hull fills a space the meshes leave free (laban's shapes, not the body)",
                  d.code, kf.time, links=tuple(sorted(pair)))


def _out_of_reach(ev: _Evidence, d: Diagnostic, k: int, pair: tuple[str, str], depth: float,
                  cols: set[str]) -> Reason | None:
    """``reach`` for a contact in key frame ``k`` when that pose is one the compiler could
    not free (:meth:`_Evidence.unfreed`): the written pose is out of the arm's reach
    around its own body, whatever laban's shapes add to it."""
    found = ev.unfreed(k)
    if found is None:
        return None
    w, real, real_depth = found
    kf = ev.traj.keyframes[k]
    robot = ev.sm.robot
    a, b = ev.distal_first(pair)
    ra, rb = ev.distal_first(tuple(sorted(real)))
    if tuple(sorted(real)) == tuple(sorted(pair)) or ev.mesh_verdict(k, tuple(sorted(pair))) is None:
        what = f"puts {a} into {b} ({depth * 1000:.0f} mm)"
    else:  # this pair only on laban's hulls; the pose collides for real elsewhere
        what = (f"puts {ra} into {rb} ({real_depth * 1000:.0f} mm; {a} is {depth * 1000:.0f} mm into laban's hull "
                f"of {b} in it too)")
    return Reason("reach", f"{_kf_label(kf, ev.tl, cols)} {what} on {robot.name}, and the compiler found no pose "
                  f"within {robot.collision_tilt_deg:.0f} deg of its symbols that clears the body (ROB-W005 at line "
                  f"{w.span.line}): the written pose is out of {robot.name}'s reach around its own body",
                  d.code, kf.time, links=tuple(sorted(pair)))


def _pose_collides(ev: _Evidence, d: Diagnostic, c: _Contact, k: int) -> Reason:
    kf = ev.traj.keyframes[k]
    reach = _out_of_reach(ev, d, k, c.pair, c.dk[k], c.cols)
    if reach is not None:
        return reach
    shape = _shape(ev, d, k, c.pair, c.dk[k], c.cols)
    if shape is not None:
        return shape
    return Reason("body", f"{_kf_label(kf, ev.tl, c.cols)} puts {c.a} into {c.b} on {ev.sm.robot.name} "
                  f"(the pose itself collides: {c.dk[k] * 1000:.0f} mm, {c.thr * 1000:.0f} mm allowed)",
                  d.code, kf.time, links=c.pair)


def _path_collides(ev: _Evidence, d: Diagnostic, c: _Contact, run: tuple[float, float, float]) -> Reason:
    """The commanded motion has the contact and the key poses in the window are free."""
    c0, c1, depth = run
    kfs = ev.traj.keyframes
    before = [k for k, kf in enumerate(kfs) if kf.time <= c0 + 1e-9][-1:]
    after = [k for k, kf in enumerate(kfs) if kf.time >= c1 - 1e-9][:1]
    src = f"{_kf_label(kfs[before[0]], ev.tl, c.cols)}" if before else "the start"
    dst = f"{_kf_label(kfs[after[0]], ev.tl, c.cols)}" if after else "the end"
    # The move's end (or start) pose has these two limbs in each other: this contact
    # on the way is part of that pose's collision, not of the path.
    limbs = ev.limb_pair(c.pair)
    end = next(((k, ev.keypose_collisions(k)[limbs]) for k in after + before
                if limbs in ev.keypose_collisions(k)), None)
    if end is not None:
        k, (p2, d2) = end
        reach = _out_of_reach(ev, d, k, tuple(sorted(p2)), d2, c.cols)
        if reach is not None:
            return replace(reach, message=f"{reach.message}; {c.a} and {c.b} touch on the way "
                           f"({depth * 1000:.0f} mm at {c0:.2f}-{c1:.2f} s)", time=c0, links=c.pair)
        shape = _shape(ev, d, k, tuple(sorted(p2)), d2, c.cols)
        if shape is not None:
            return replace(shape, time=c0, links=c.pair)
        return Reason("body", f"{_kf_label(kfs[k], ev.tl, c.cols)} puts {p2[0]} into {p2[1]} on {ev.sm.robot.name} "
                      f"(the pose itself collides: {d2 * 1000:.0f} mm); {c.a} and {c.b} touch on the way "
                      f"({depth * 1000:.0f} mm at {c0:.2f}-{c1:.2f} s)", d.code, kfs[k].time, links=c.pair)
    lines = {s.get("line") for k in before + after for s in kfs[k].symbols} - {None}
    said = next((w for w in ev.traj.diagnostics if w.code == "ROB-W007" and w.span is not None
                 and w.span.line in lines and "sweeps" in w.message), None)
    known = (f"; the compiler said so at line {said.span.line} (ROB-W007: it found no staging of the move that is "
             "free of it)" if said is not None else
             "; the compiler's path check did not report it (its sampling or its staging missed it)")
    return Reason("path", f"the move from {src} to {dst} sweeps {c.a} through {c.b} "
                  f"({depth * 1000:.0f} mm at {c0:.2f}-{c1:.2f} s); both key poses are free of it{known}",
                  d.code, c0, links=c.pair)


def _sim_collides(ev: _Evidence, d: Diagnostic, c: _Contact, s0: int, s1: int) -> Reason:
    """Only the simulated motion has the contact: a sag (effort) or the controller."""
    ta, tb = float(c.T[s0]), float(c.T[s1])
    kfs = ev.traj.keyframes
    before = [k for k, kf in enumerate(kfs) if kf.time <= ta + 1e-9][-1:]
    after = [k for k, kf in enumerate(kfs) if kf.time >= tb - 1e-9][:1]
    limbs = ev.limb_pair(c.pair)
    end = next(((k, ev.keypose_collisions(k)[limbs]) for k in after + before
                if limbs in ev.keypose_collisions(k)), None)
    if end is not None:  # the pose next to it puts the same two limbs into each other
        k, (p2, d2) = end
        reach = _out_of_reach(ev, d, k, tuple(sorted(p2)), d2, c.cols)
        if reach is not None:
            return replace(reach, message=f"{reach.message}; {c.a} and {c.b} touch beside it in the simulation "
                           f"({c.ds[s0:s1 + 1].max() * 1000:.0f} mm at {ta:.2f}-{tb:.2f} s)", time=ta, links=c.pair)
        shape = _shape(ev, d, k, tuple(sorted(p2)), d2, c.cols)
        if shape is not None:
            return replace(shape, time=ta, links=c.pair)
        return Reason("body", f"{_kf_label(kfs[k], ev.tl, c.cols)} puts {p2[0]} into {p2[1]} on {ev.sm.robot.name} "
                      f"(the pose itself collides: {d2 * 1000:.0f} mm); {c.a} and {c.b} touch beside it in the "
                      f"simulation ({c.ds[s0:s1 + 1].max() * 1000:.0f} mm at {ta:.2f}-{tb:.2f} s)", d.code, kfs[k].time,
                      links=c.pair)
    idx = [ev.sm.joints.index(j) for j in c.above if j in ev.sm.joints]
    what = f"the commanded motion keeps {c.a} and {c.b} apart, the simulated one brings them together"
    r = ev.dynamic_cause(idx, ta - _SAT_BEFORE, tb, what)
    cmd = float(c.dc[s0:s1 + 1].max())
    allowed = c.thr - ev.tol.collision_depth + DEPTH_TOL  # what the compiler lets through
    if r is None and cmd > allowed + 1e-6:
        # the commanded move is already deeper than the compiler accepts: tracking only
        # adds the last millimetres (PR2 `sleepy`: 10 mm commanded, 4 allowed, 11 simulated)
        kfs = ev.traj.keyframes
        src = _kf_label(kfs[before[0]], ev.tl, c.cols) if before else "the start"
        dst = _kf_label(kfs[after[0]], ev.tl, c.cols) if after else "the end"
        r = Reason("path", f"the move from {src} to {dst} brings {c.a} {cmd * 1000:.0f} mm into {c.b} as commanded "
                   f"(the compiler allows {allowed * 1000:.0f} mm), the simulation "
                   f"{c.ds[s0:s1 + 1].max() * 1000:.0f} mm: the compiler's move, not the controller", "")
    if r is None:
        r = Reason("tracking", f"{what} ({c.ds[s0:s1 + 1].max() * 1000:.0f} mm; commanded at most "
                   f"{c.dc[s0:s1 + 1].max() * 1000:.0f} mm): the controller lagged", "")
    return replace(r, code=d.code, time=ta, links=c.pair)


def _joint_error(ev: _Evidence, d: Diagnostic) -> Reason:
    """VER-E101 / VER-E104 on one joint."""
    j = d.extra.get("joint")
    t = float(d.extra.get("time", 0.0))
    if j not in ev.sm.joints:
        return Reason("tracking", f"{j} did not follow its commanded motion", d.code, t, joint=j)
    i = ev.sm.joints.index(j)
    if ev.shortfall(i) is not None:
        return Reason("effort", ev.effort_sentence(i), d.code, t, joint=j)
    for k in ev.group_joints([j]):
        if k != i and ev.shortfall(k) is not None and ev.saturated(k):
            return Reason("effort", f"{j} follows {ev.sm.joints[k]}, which cannot hold the pose: "
                          f"{ev.effort_sentence(k)}", d.code, t, joint=ev.sm.joints[k])
    r = ev.dynamic_cause([i], -math.inf, math.inf, f"{j} lost track")
    if r is not None:
        return replace(r, code=d.code, time=t)
    g = float(ev.gravity()[:, i].max())
    eff = ev.sm.effort[i]
    lim = f", holding the pose needs {_nm(g)} of its {_nm(eff)} N m" if math.isfinite(eff) else ""
    return Reason("tracking", f"{j} lagged behind its commanded motion without saturating{lim}: the controller "
                  "(or the motion's speed) is the limit, not the robot", d.code, t, joint=j)


REF_TOL_RAD = 1e-4  # [rad] the interpolated reference may pass a limit by this without being "beyond" it


def _commanded_over(ev: _Evidence, d: Diagnostic, i: int, j: str, t: float) -> bool:
    """The commanded reference goes past the limit the simulated joint passed, on the
    same side (upper or lower; the same sign of velocity), by more than the splines'
    rounding (REF_TOL_RAD; the samples themselves passed the compiler's gate). A
    reference that touches the *lower* limit says nothing about an arm falling past
    its *upper* one (PR2 `goodbye`: the spline dips 1.2e-6 rad under
    l_shoulder_lift_joint's lower limit, the shoulder, saturated, overshoots its upper)."""
    lim = ev.sm.robot.limits[j]
    k = int(np.clip(np.searchsorted(ev.sim.times, t), 0, len(ev.sim.times) - 1))
    if d.code == "VER-E102":
        q = ev.sim.q_ref[:, i]
        if ev.sim.q[k, i] > lim.upper:
            return bool((q > lim.upper + REF_TOL_RAD).any())
        return bool((q < lim.lower - REF_TOL_RAD).any())
    sign = 1.0 if ev.sim.qd[k, i] >= 0 else -1.0
    return bool((sign * ev.sim.qd_ref[:, i] > lim.velocity * (1 + 1e-6) + REF_TOL_RAD).any())


def _limits(ev: _Evidence, d: Diagnostic) -> Reason:
    j = d.extra.get("joint")
    t = float(d.extra.get("time", 0.0))
    if d.extra.get("source") != "simulated" or j not in ev.sm.joints:
        return Reason("limits", f"the commanded trajectory is beyond {j or 'its'} limit: the compiler's gate "
                      "(check_limits) never lets that out, so it did not come from `laban compile` (or the gate "
                      "has a bug)", d.code, t, joint=j)
    i = ev.sm.joints.index(j)
    commanded_over = _commanded_over(ev, d, i, j, t)
    if commanded_over:
        return Reason("limits", f"the simulated {j} follows a commanded motion beyond its limit: the compiler's gate "
                      "(check_limits) never lets that out, so it did not come from `laban compile` (or the gate "
                      "has a bug)", d.code, t, joint=j)
    r = ev.dynamic_cause(ev.group_joints([j]), t - 0.5, t, f"the simulated {j} overshot its limit")
    if r is not None:
        return replace(r, code=d.code, time=t)
    return Reason("tracking", f"the simulated {j} overshot its limit while the commanded one stays inside: "
                  "the controller overshoots", d.code, t, joint=j)


def _legibility(ev: _Evidence, d: Diagnostic, unreachable: set[tuple[str, int, int]]) -> Reason:
    col = d.extra.get("column")
    t = d.extra.get("time")
    key = (col, d.span.line if d.span else None, d.span.col if d.span else None)
    if key in unreachable:
        return Reason("reach", f"the compiler reported {col} here out of {ev.sm.robot.name}'s reach (ROB-W001)",
                      d.code, t)
    if (t, col) in ev.commanded_illegible():
        tilted = _tilted(ev.traj, col, key)
        if tilted is not None:  # the written direction collides or overloads on this robot: the compiler said so
            cat = "body" if "self-collision" in tilted.message else "effort"
            return Reason(cat, f"the compiler tilted {col} off its direction here (ROB-W008: {tilted.message}): "
                          f"as written, the pose {'puts the arm into the body' if cat == 'body' else 'needs more than the URDF effort'} "
                          f"on {ev.sm.robot.name}", d.code, t)
        return Reason("legibility", f"the compiler's own key pose at {t:.2f} s already shows {col} as another "
                      "direction (its IK solution, not the robot's reach)", d.code, t)
    joints = [j for j in ev.sm.joints if col in (ev.tl.columns_of_joint(j) or ())]
    what = f"the commanded key pose shows {col} as written, the simulated one does not"
    r = ev.dynamic_cause(ev.group_joints(joints), -math.inf, float(t), what)
    if r is not None:
        return replace(r, code=d.code, time=t)
    return Reason("tracking", f"{what}: the controller did not reach it", d.code, t)


def _tilted(traj: Trajectory, col: str, key: tuple) -> Diagnostic | None:
    """The compiler's ROB-W008 on symbol ``key`` (column, line, col) of column ``col``:
    its key pose left the written direction to keep the body free or the arm holdable."""
    for w in traj.diagnostics:
        if w.code == "ROB-W008" and w.extra.get("column") == col and w.span is not None \
                and (col, w.span.line, w.span.col) == key:
            return w
    return None


def _unreachable_symbols(traj: Trajectory) -> set[tuple[str, int, int]]:
    out = set()
    for d in traj.diagnostics:
        if d.code == "ROB-W001" and d.span is not None:
            out.add((d.extra.get("column"), d.span.line, d.span.col))
    return out


def classify(sm: SimModel, traj: Trajectory, sim: SimResult, tl: Timeline, tol: Tolerances,
             diags: list[Diagnostic]) -> tuple[list[Reason], list[Diagnostic]]:
    """A reason for every error of ``diags`` (see the module docstring). Returns the
    reasons (in the order of the errors) and the diagnostics with each error's message
    extended by its reason and ``extra["reason"]`` set; codes are unchanged."""
    if not any(d.severity is Severity.ERROR for d in diags):
        return [], diags
    ev = _Evidence(sm, traj, sim, tl, tol)
    unreachable = _unreachable_symbols(traj)
    reasons: list[Reason] = []
    out: list[Diagnostic] = []
    for d in diags:
        if d.severity is not Severity.ERROR:
            out.append(d)
            continue
        if d.code == "VER-E105":
            r = _collision(ev, d)
        elif d.code in ("VER-E101", "VER-E104"):
            r = _joint_error(ev, d)
        elif d.code in ("VER-E102", "VER-E103"):
            r = _limits(ev, d)
        elif d.code == "VER-E106":
            r = _legibility(ev, d, unreachable)
        else:
            r = Reason("compile", f"{d.code} is not a verification finding", d.code, d.extra.get("time"))
        reasons.append(r)
        out.append(_annotate(d, r))
    return reasons, out
