"""``verify_gesture``: compile, simulate, check. One verb over the stages::

    load score -> compile (backends.compile) -> MuJoCo model (cached per robot)
      -> playback (documented controller) -> checks (tracking, limits, force,
      self-collision, legibility) -> VerifyReport
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable, Iterable

from laban.backends.robots import Robot, get_robot
from laban.backends.trajectory import Trajectory
from laban.backends.verify import checks, reasons
from laban.backends.verify.checks import DEFAULT_TOLERANCES, Timeline, Tolerances
from laban.backends.simmodel import DEFAULT_CONTROLLER, ControllerConfig, SimModel, sim_model_for
from laban.backends.playback import simulate
from laban.backends.verify.report import VerifyReport
from laban.lang.errors import Diagnostic, LabanError, Severity

__all__ = ["verify_gesture", "verify_trajectory", "verify_many"]


def verify_trajectory(traj: Trajectory, robot: "str | Path | Robot", *, score: Any = None, file: str | None = None,
                      controller: ControllerConfig = DEFAULT_CONTROLLER,
                      tolerances: Tolerances = DEFAULT_TOLERANCES, model: SimModel | None = None) -> VerifyReport:
    """Simulate ``traj`` on ``robot`` and run every check. ``score`` (the flat IR score
    it was compiled from) only improves the spans of diagnostics. ``model``: a SimModel
    of ``robot`` to use instead of the cached one (tests change its effort limits)."""
    rob = model.robot if model is not None else get_robot(robot)
    t0 = time.perf_counter()
    sm = model if model is not None else sim_model_for(rob, controller)
    t_model = time.perf_counter() - t0
    tl = Timeline.of(traj, rob, score, file)
    sim = simulate(sm, traj)
    tracking, f_trk, d_trk = checks.check_tracking(sm, sim, tl, tolerances)
    f_lim, d_lim = checks.check_limits_sim(sm, traj, sim, tl, tolerances)
    f_frc, d_frc = checks.check_force(sm, sim, tl, tolerances)
    f_col, d_col = checks.check_collisions(sm, sim, tl, tolerances)
    legibility, d_leg = checks.check_legibility(sm, traj, sim, tl, tolerances)
    diags = d_trk + d_lim + d_frc + d_col + d_leg
    diags.sort(key=lambda d: (d.severity is not Severity.ERROR, d.extra.get("time", 0.0)))
    why, diags = reasons.classify(sm, traj, sim, tl, tolerances, diags)
    return VerifyReport(
        robot=rob.name, gesture=traj.gesture, tracking=tracking, limit_violations=f_lim + f_frc,
        collisions=f_col, legibility=legibility, diagnostics=diags,
        sim={"duration_s": round(float(sim.times[-1]), 4) if len(sim.times) else 0.0,
             "wall_s": round(sim.wall, 5), "realtime_factor": round(sim.realtime_factor, 1),
             "timestep_s": sm.timestep, "model_build_s": round(t_model, 4),
             "total_s": round(time.perf_counter() - t0, 4), "collision_geometry": sm.geometry},
        file=tl.file, reasons=why,
    )


def verify_gesture(source: Any, robot: "str | Path | Robot" = "pepper", *, seed: int = 0, rate: float | None = None,
                   controller: ControllerConfig = DEFAULT_CONTROLLER,
                   tolerances: Tolerances = DEFAULT_TOLERANCES) -> VerifyReport:
    """Compile ``source`` (a Score, a .lab path, .lab text or a library gesture name) for
    ``robot`` and verify it. A gesture the compiler rejects for this robot raises its
    LabanError."""
    from laban.backends.compile import DEFAULT_RATE, compile_score, load_score

    rob = get_robot(robot)
    score = load_score(source, seed=seed)
    traj = compile_score(score, rob, rate=rate or DEFAULT_RATE)
    rep = verify_trajectory(traj, rob, score=score, controller=controller, tolerances=tolerances)
    return rep


def verify_many(names: Iterable[str], robots: Iterable[str], *, progress: Callable[[int, int, str], None] | None = None,
                **kw: Any) -> list[VerifyReport]:
    """Every gesture on every robot; a gesture the compiler rejects becomes a failed
    report carrying the compiler's diagnostics (a named reason, never hidden)."""
    names, robots = list(names), list(robots)
    out: list[VerifyReport] = []
    total = len(names) * len(robots)
    i = 0
    for r in robots:
        for n in names:
            if progress:
                progress(i, total, f"{n} on {r}")
            try:
                out.append(verify_gesture(n, r, **kw))
            except LabanError as e:
                out.append(_failed(n, r, e.diagnostics))
            i += 1
    if progress:
        progress(total, total, "")
    return out


def _failed(gesture: str, robot: str, diags: list[Diagnostic]) -> VerifyReport:
    ds = [d if d.severity is Severity.ERROR else Diagnostic(d.code, Severity.ERROR, d.message, d.span, d.hint, d.extra)
          for d in diags] or [Diagnostic("VER-E000", Severity.ERROR, f"{gesture} could not be compiled for {robot}")]
    why, ds = reasons.compile_reasons(ds)
    return VerifyReport(robot=robot, gesture=gesture, tracking={"rms_deg": None, "max_deg": None}, limit_violations=[],
                        collisions=[], legibility={"match_rate": None, "distance_rad": None}, diagnostics=ds,
                        reasons=why)
