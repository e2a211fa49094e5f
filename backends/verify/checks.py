"""The checks of ``laban verify``: pure functions of (model, trajectory, simulation).

Each returns findings and diagnostics; a diagnostic points at the score symbol whose
motion was under way when the finding happened (``Timeline.cause``), with the robot and
the time in its message.

Codes (permanent):

=========  =======  ==============================================================
VER-E101   error    tracking error over tolerance (RMS or max of a joint)
VER-E102   error    joint position limit exceeded (commanded or simulated)
VER-E103   error    joint velocity limit exceeded (commanded or simulated)
VER-E104   error    actuator force saturated and the joint lost track while saturated
VER-W104   warning  actuator force saturated briefly, tracking stayed within tolerance
VER-E105   error    self-collision between non-adjacent links
VER-E106   error    a reachable symbol re-notates as another direction
VER-N106   note     an unreachable/rewritten symbol re-notates as another direction
=========  =======  ==============================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterable

import numpy as np

from laban.backends.contact import COLLISION_DT, CONTACT_TOL, beyond_baseline, body_joints, penetrations, raise_baseline
from laban.backends.geometry import rot_z
from laban.backends.rewrite import split_turn
from laban.backends.robots import Robot
from laban.backends.trajectory import Trajectory, check_limits
from laban.backends.simmodel import SimModel
from laban.backends.playback import SimResult
from laban.backends.verify.report import Finding
from laban.compiler.ir import GROUP_COLUMNS
from laban.lang.directions import Direction, geodesic_angle, nearest_direction
from laban.lang.errors import Diagnostic, Severity
from laban.lang.spans import Span

__all__ = ["Tolerances", "Timeline", "check_tracking", "check_limits_sim", "check_force", "check_collisions",
           "collision_baseline", "check_legibility", "DEFAULT_TOLERANCES"]


@dataclass(frozen=True)
class Tolerances:
    """Pass/fail thresholds. Angles [deg], velocity as a fraction over the limit,
    ``collision_depth`` [m] of penetration ignored (primitive shapes approximate the
    real links to about a centimetre), ``collision_dt`` [s] between checks."""

    tracking_rms_deg: float = 1.0
    tracking_max_deg: float = 3.0
    position_deg: float = 0.5
    velocity_frac: float = 0.10
    saturation_error_deg: float = 2.0
    collision_depth: float = CONTACT_TOL
    collision_dt: float = COLLISION_DT
    turn_deg: float = 22.5


DEFAULT_TOLERANCES = Tolerances()


# -- time -> symbol --------------------------------------------------------------------------


@dataclass
class Timeline:
    """The trajectory's key frames as (time, column, symbol) events, to find the symbol
    whose motion was under way at a time. ``spans`` maps (line, col) to the full span
    when the score is known."""

    robot: Robot
    events: list[tuple[float, str, dict]]
    file: str | None = None
    spans: dict[tuple[int, int], Span] = field(default_factory=dict)

    @classmethod
    def of(cls, traj: Trajectory, robot: Robot, score: Any = None, file: str | None = None) -> "Timeline":
        ev = [(k.time, s["column"], s) for k in traj.keyframes for s in k.symbols]
        spans: dict[tuple[int, int], Span] = {}
        if score is not None:
            for syms in score.columns.values():
                for s in syms:
                    if s.span is not None:
                        spans.setdefault((s.span.line, s.span.col), s.span)
                        file = file or s.span.file
        return cls(robot, sorted(ev, key=lambda e: e[0]), file, spans)

    def span(self, sym: dict | None) -> Span | None:
        if not sym or sym.get("line") is None:
            return None
        key = (sym["line"], sym["col"])
        return self.spans.get(key) or Span(self.file or "<trajectory>", key[0], key[1], key[0], key[1] + 1)

    def columns_of_joint(self, joint: str | None) -> tuple[str, ...] | None:
        if joint is None:
            return None
        for g, js in self.robot.groups.items():
            if joint in js:
                cols = GROUP_COLUMNS.get(g, (g,))
                if g == "head" and self.robot.has_rule("torso_turn_to_head"):
                    cols = cols + ("torso",)
                return cols
        return None

    def cause(self, t: float, columns: Iterable[str] | None = None) -> dict | None:
        """The symbol (of ``columns``, or any) arriving first at or after ``t``; else the
        last one before ``t``."""
        cols = set(columns) if columns is not None else None
        evs = [e for e in self.events if cols is None or e[1] in cols]
        if not evs and cols is not None:
            evs = self.events
        for te, _, s in evs:
            if te >= t - 1e-6:
                return s
        return evs[-1][2] if evs else None


def _diag(code: str, sev: Severity, msg: str, tl: Timeline, t: float, columns=None, **extra) -> Diagnostic:
    sym = tl.cause(t, columns)
    where = f" ({sym['column']}: {sym['value']})" if sym else ""
    extra = {"robot": tl.robot.name, "time": round(t, 4), **extra}
    return Diagnostic(code, sev, f"{tl.robot.name} at t={t:.2f} s{where}: {msg}", tl.span(sym), extra=extra)


# -- tracking ----------------------------------------------------------------------------------


def check_tracking(sm: SimModel, sim: SimResult, tl: Timeline, tol: Tolerances) -> tuple[dict, list[Finding], list[Diagnostic]]:
    err = np.degrees(np.abs(sim.q - sim.q_ref))
    rms = np.sqrt(np.mean(err ** 2, axis=0)) if len(err) else np.zeros(len(sm.joints))
    mx = err.max(axis=0) if len(err) else np.zeros(len(sm.joints))
    per = {j: {"rms_deg": round(float(rms[i]), 4), "max_deg": round(float(mx[i]), 4)} for i, j in enumerate(sm.joints)}
    out = {"rms_deg": round(float(rms.max()), 4) if len(rms) else 0.0,
           "max_deg": round(float(mx.max()), 4) if len(mx) else 0.0,
           "mean_rms_deg": round(float(rms.mean()), 4) if len(rms) else 0.0,
           "per_joint": per}
    findings, diags = [], []
    for i, j in enumerate(sm.joints):
        if rms[i] > tol.tracking_rms_deg or mx[i] > tol.tracking_max_deg:
            k = int(np.argmax(err[:, i]))
            t = float(sim.times[k])
            msg = (f"{j} tracking error RMS {rms[i]:.2f} deg, max {mx[i]:.2f} deg "
                   f"(tolerance {tol.tracking_rms_deg:g} / {tol.tracking_max_deg:g} deg)")
            findings.append(Finding("tracking", t, msg, joint=j, value=float(mx[i]), limit=tol.tracking_max_deg))
            diags.append(_diag("VER-E101", Severity.ERROR, msg, tl, t, tl.columns_of_joint(j), joint=j))
    return out, findings, diags


# -- limits ------------------------------------------------------------------------------------


def check_limits_sim(sm: SimModel, traj: Trajectory, sim: SimResult, tl: Timeline,
                     tol: Tolerances) -> tuple[list[Finding], list[Diagnostic]]:
    """Commanded trajectory: exactly the compiler's gate (``check_limits``). Simulated
    motion: position within ``position_deg``, velocity within ``velocity_frac``."""
    robot = sm.robot
    findings, diags = [], []
    reported: set[tuple[str, str, str]] = set()

    def add(kind: str, src: str, joint: str, t: float, value: float, limit: float) -> None:
        if (kind, src, joint) in reported:
            return  # the first time per joint and kind: the rest are the same move
        reported.add((kind, src, joint))
        unit = "rad" if kind == "position" else "rad/s"
        msg = f"{src} {joint} {kind} {value:.3f} {unit} beyond its limit {limit:.3f} {unit}"
        findings.append(Finding(kind, t, msg, joint=joint, value=value, limit=limit))
        code = "VER-E102" if kind == "position" else "VER-E103"
        diags.append(_diag(code, Severity.ERROR, msg, tl, t, tl.columns_of_joint(joint), joint=joint, source=src))

    for v in check_limits(traj, robot, max_report=200):
        if v.kind in ("position", "velocity"):
            add(v.kind, "commanded", v.joint, v.time, v.value, v.limit)
        else:
            findings.append(Finding(v.kind, v.time, str(v)))
            diags.append(Diagnostic("VER-E102", Severity.ERROR, f"{robot.name}: malformed trajectory: {v}"))
    lo = np.array([robot.limits[j].lower for j in sm.joints])
    hi = np.array([robot.limits[j].upper for j in sm.joints])
    vmax = np.array([robot.limits[j].velocity for j in sm.joints])
    ptol = math.radians(tol.position_deg)
    bad_p = (sim.q < lo - ptol) | (sim.q > hi + ptol)
    bad_v = np.abs(sim.qd) > vmax * (1 + tol.velocity_frac)
    for i, j in enumerate(sm.joints):
        if bad_p[:, i].any():
            k = int(np.argmax(bad_p[:, i]))
            val = float(sim.q[k, i])
            add("position", "simulated", j, float(sim.times[k]), val, float(lo[i] if val < lo[i] else hi[i]))
        if bad_v[:, i].any():
            k = int(np.argmax(bad_v[:, i]))
            add("velocity", "simulated", j, float(sim.times[k]), float(sim.qd[k, i]), float(vmax[i]))
    return findings, diags


def check_force(sm: SimModel, sim: SimResult, tl: Timeline, tol: Tolerances) -> tuple[list[Finding], list[Diagnostic]]:
    """Saturation = the actuator (feedback + gravity compensation) at the URDF effort.
    MuJoCo clips the force there, so the consequence shows as tracking error: it is an
    error when the joint is more than ``saturation_error_deg`` off while saturated."""
    findings, diags = [], []
    eff = sm.effort
    sat = np.abs(sim.tau) >= eff * (1 - 1e-6)
    err = np.degrees(np.abs(sim.q - sim.q_ref))
    dt = sm.timestep
    for i, j in enumerate(sm.joints):
        if not math.isfinite(eff[i]) or not sat[:, i].any():
            continue
        idx = np.nonzero(sat[:, i])[0]
        k = int(idx[np.argmax(err[idx, i])])
        worst = float(err[k, i])
        dur = len(idx) * dt
        t = float(sim.times[idx[0]] if worst <= tol.saturation_error_deg else sim.times[k])
        lost = worst > tol.saturation_error_deg
        msg = (f"{j} actuator saturated at its effort limit {eff[i]:.3g} N m for {dur:.2f} s "
               f"(tracking error up to {worst:.2f} deg while saturated)")
        findings.append(Finding("force", t, msg, joint=j, value=float(np.abs(sim.tau[:, i]).max()), limit=float(eff[i])))
        diags.append(_diag("VER-E104" if lost else "VER-W104", Severity.ERROR if lost else Severity.WARNING,
                           msg, tl, t, tl.columns_of_joint(j), joint=j, saturated_s=round(dur, 3)))
        if not lost:
            findings.pop()  # a warning, not a limit violation
    return findings, diags


# -- self-collision ------------------------------------------------------------------------------


def collision_baseline(sm: SimModel, d, q0: np.ndarray) -> dict[tuple[str, str], float]:
    """Penetration [m] per body pair already present at the rest pose or at the gesture's
    start pose ``q0``: it belongs to the shapes (convex hulls fill the concavity under a
    shoulder, fitted capsules are round), so only contact deeper than that counts.
    ``d`` is scratch MjData; contacts must be enabled on ``sm.model``."""
    return raise_baseline(dict(sm.rest_depth), penetrations(sm.model, d, sm.qpos_adr, sm.geom_body, q0))


def check_collisions(sm: SimModel, sim: SimResult, tl: Timeline, tol: Tolerances) -> tuple[list[Finding], list[Diagnostic]]:
    """Contacts between non-adjacent links on the simulated motion, every ``collision_dt``."""
    import mujoco

    m = sm.model
    d = mujoco.MjData(m)
    step = max(1, int(round(tol.collision_dt / sm.timestep)))
    flags = int(m.opt.disableflags)
    m.opt.disableflags = flags & ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    try:
        base = collision_baseline(sm, d, sim.q_ref[0])
        hits = _contacts(sm, m, d, sim, step, tol, base)
    finally:
        m.opt.disableflags = flags
    first, worst = hits
    findings, diags = [], []
    for pair, (t, _) in sorted(first.items(), key=lambda kv: kv[1][0]):
        depth = worst[pair]
        msg = f"self-collision between {pair[0]} and {pair[1]} (penetration up to {depth * 1000:.0f} mm)"
        findings.append(Finding("collision", t, msg, links=pair, value=depth))
        joints = body_joints(m, m.body(pair[0]).id) + body_joints(m, m.body(pair[1]).id)
        cols: set[str] = set()
        for j in joints:
            cols |= set(tl.columns_of_joint(j) or ())
        diags.append(_diag("VER-E105", Severity.ERROR, msg, tl, t, cols or None, links=f"{pair[0]}/{pair[1]}"))
    return findings, diags


def _contacts(sm, m, d, sim, step, tol, base):
    """Per pair deeper than the tolerance beyond its baseline: (first time, depth) and the
    worst depth (:func:`~laban.backends.contact.beyond_baseline`, the start pose rule's
    measure too)."""
    ks = np.arange(0, len(sim.times), step)

    def query(q: np.ndarray, min_depth: float) -> list:
        return penetrations(m, d, sm.qpos_adr, sm.geom_body, q, min_depth)

    hits = beyond_baseline(query, sim.q[ks], base, tol.collision_depth)
    first = {pair: (float(sim.times[ks[k]]), dc) for pair, (k, dc, _) in hits.items()}
    worst = {pair: w for pair, (_, _, w) in hits.items()}
    return first, worst


# -- legibility -----------------------------------------------------------------------------------


def _head_turn_deg(robot: Robot, turn: float) -> float:
    """Degrees of a torso turn the head performs (the compiler's torso_turn_to_head rule)."""
    return split_turn(robot, turn).head_deg


def _parse_turn(text: str) -> float | None:
    parts = text.split()
    if not parts or parts[0] != "turn":
        return None
    if len(parts) == 2:
        return float(parts[1])
    return float(parts[2]) * (1 if parts[1] == "left" else -1)


class _Legibility:
    """What :func:`check_legibility` counts, symbol by symbol."""

    def __init__(self) -> None:
        self.per: list[dict] = []
        self.diags: list[Diagnostic] = []
        self.n_reach = self.n_match = 0  # symbols the robot can reach, and those performed as written
        self.n_all = self.n_all_match = 0  # every direction symbol, and those performed as written
        self.D = self.D_reach = 0.0  # [rad] geodesic distances: every segment at every key frame; reachable symbols

    def summary(self) -> dict:
        return {"match_rate": round(self.n_match / self.n_reach, 4) if self.n_reach else None,
                "matched": self.n_match, "reachable": self.n_reach,
                "match_rate_all": round(self.n_all_match / self.n_all, 4) if self.n_all else None,
                "symbols": len(self.per),
                "distance_rad": round(self.D, 4),
                "distance_reachable_rad": round(self.D_reach, 4),
                "per_symbol": self.per}


def check_legibility(sm: SimModel, traj: Trajectory, sim: SimResult, tl: Timeline,
                     tol: Tolerances) -> tuple[dict, list[Diagnostic]]:
    """Re-notate the simulated motion at each key frame: each arriving symbol's segment
    direction (forward kinematics of the simulated joints, the compiler's segment frames)
    quantized to the 27 directions, compared with the score. Torso turns: the simulated
    torso yaw within ``turn_deg`` of the score (robots with a torso yaw joint).

    The match rate counts the symbols the robot can reach (the compiler's fidelity status
    ``ok``); D sums, over key frames and segments with a direction, the geodesic angle
    [rad] between the score's direction and the re-notated one."""
    from laban.backends.kinematics import kinematics_for

    robot = sm.robot
    kin = kinematics_for(robot)
    kin_idx = np.array([kin.index[j] for j in sm.joints])
    status = {}
    for e in (traj.fidelity or {}).get("per_symbol", []):
        # a symbol another column performs (one_arm) is in the key frame under that column
        col = e.get("performed_by") or e["column"]
        status[(col, e.get("line"), e.get("col"), round(float(e["time"]), 3))] = e.get("status", "ok")
    current: dict[str, Direction] = {}
    turn = 0.0
    out = _Legibility()
    yaw_i = sm.joints.index(robot.torso_yaw_joint) if robot.torso_yaw_joint in sm.joints else None
    for kf in traj.keyframes:
        for s in kf.symbols:
            if s["column"] == "torso":
                tv = _parse_turn(str(s["value"]))
                if tv is not None:
                    turn = tv
        measured = _renotate(kin, kin_idx, sim.q_at(kf.time), _head_turn_deg(robot, turn))
        for s in kf.symbols:
            if s["column"] == "torso":
                if yaw_i is not None:
                    _score_turn(out, robot, sim.q_at(kf.time)[yaw_i], kf.time, s, tol)
            else:
                _score_direction(out, robot, measured, status, kf.time, s, tl)
        for s in kf.symbols:
            try:
                dv = Direction.parse(str(s["value"]))
            except Exception:
                continue
            if dv.is_defined:
                current[s["column"]] = dv
        # D: every segment with a current direction at this key frame.
        for col, want in current.items():
            if col in measured:
                out.D += float(geodesic_angle(want.vector(), measured[col].vector()))
    kin.set_q(kin.rest)
    return out.summary(), out.diags


def _renotate(kin: Any, kin_idx: np.ndarray, q_sim: np.ndarray, head_rot: float) -> dict[str, Direction]:
    """Each segment's direction at the simulated joints ``q_sim`` (the others at rest);
    the head read in the body's frame turned by ``head_rot`` [deg]."""
    q = kin.rest.copy()
    q[kin_idx] = q_sim
    kin.set_q(q)
    measured: dict[str, Direction] = {}
    for col in kin.segments:
        v = kin.segment_vector(col)
        if col == "head" and abs(head_rot) > 1e-9:
            v = rot_z(v, -head_rot)  # read the head in the turned body's frame
        measured[col] = nearest_direction(tuple(v))
    return measured


def _score_turn(out: _Legibility, robot: Robot, yaw: float, t: float, s: dict, tol: Tolerances) -> None:
    """A torso turn symbol against the simulated torso yaw ``yaw`` [rad] (plus what the
    head performs of the turn)."""
    tv = _parse_turn(str(s["value"]))
    if tv is None:
        return
    got = math.degrees(robot.torso_yaw_sign * yaw) + _head_turn_deg(robot, tv)
    reach = abs(_head_turn_deg(robot, tv)) < 1e-9 or robot.has_rule("torso_turn_to_head")
    ok = abs(got - tv) <= tol.turn_deg
    out.per.append({"column": "torso", "score": s["value"], "performed": f"turn {got:+.0f}", "time": round(t, 4),
                    "line": s.get("line"), "col": s.get("col"), "match": ok, "reachable": reach, "angle_rad": 0.0})
    if reach:
        out.n_reach += 1
        out.n_match += ok


def _score_direction(out: _Legibility, robot: Robot, measured: dict[str, Direction], status: dict, t: float,
                     s: dict, tl: Timeline) -> None:
    """A limb or head symbol against its re-notated direction; VER-E106 when a reachable
    one is performed as another direction (VER-N106 for one the compiler could not reach)."""
    col = s["column"]
    try:
        want = Direction.parse(str(s["value"]))
    except Exception:
        return
    if not want.is_defined or col not in measured:
        return
    got_d = measured[col]
    ang = float(geodesic_angle(want.vector(), got_d.vector()))
    st = status.get((col, s.get("line"), s.get("col"), round(t, 3)), "ok")
    reach = st == "ok"
    ok = got_d == want
    out.per.append({"column": col, "score": str(want), "performed": str(got_d), "time": round(t, 4),
                    "line": s.get("line"), "col": s.get("col"), "match": ok, "reachable": reach,
                    "status": st, "angle_rad": round(ang, 4)})
    out.n_all += 1
    out.n_all_match += ok
    if reach:
        out.n_reach += 1
        out.n_match += ok
        out.D_reach += ang
    if not ok:
        msg = (f"{col} `{want}` is performed as `{got_d}` ({math.degrees(ang):.0f} deg away)"
               + ("" if reach else f" (symbol {st} on this robot)"))
        sev, code = (Severity.ERROR, "VER-E106") if reach else (Severity.NOTE, "VER-N106")
        out.diags.append(Diagnostic(code, sev, f"{robot.name} at t={t:.2f} s: {msg}", tl.span(s),
                                    extra={"robot": robot.name, "time": round(t, 4), "column": col}))
