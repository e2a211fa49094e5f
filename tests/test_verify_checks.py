"""laban verify: real MuJoCo on small cases. Each check must be able to fail: a trajectory
over a limit, into the body, too fast, off its score is caught, and the diagnostic points
at the symbol with the robot and the time."""

from __future__ import annotations

import math

import numpy as np
import pytest

from laban.backends.compile import compile_gesture
from laban.backends.robots import get_robot
from laban.backends.trajectory import Keyframe, Trajectory
from laban.backends.verify import verify_gesture, verify_trajectory
from laban.backends.simmodel import build_model, sim_model_for
from laban.lang.errors import Severity
from laban.lang.spans import Span

PEPPER = get_robot("pepper")
SYMBOL = {"column": "left_arm", "value": "forward low", "line": 7, "col": 5}


def _codes(rep) -> set[str]:
    return {d.code for d in rep.diagnostics if d.severity is Severity.ERROR}


def _min_jerk(q0: np.ndarray, q1: np.ndarray, t0: float, t1: float, times: np.ndarray):
    s = np.clip((times - t0) / (t1 - t0), 0.0, 1.0)[:, None]
    p = q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)
    v = (q1 - q0) * (30 * s**2 - 60 * s**3 + 30 * s**4) / (t1 - t0)
    return p, v


def _trajectory(robot, target: dict[str, float], *, move: float = 1.0, hold: float = 0.5, rate: float = 50.0,
                start: dict[str, float] | None = None, symbol=SYMBOL) -> Trajectory:
    """Rest -> ``target`` (minimum jerk over ``move`` s), then hold: one key frame."""
    joints = list(robot.joints)
    q0 = np.array([(start or {}).get(j, robot.rest.get(j, 0.0)) for j in joints])
    q1 = q0.copy()
    for j, v in target.items():
        q1[joints.index(j)] = v
    n = int(round((move + hold) * rate)) + 1
    times = np.arange(n) / rate
    P, V = _min_jerk(q0, q1, 0.0, move, times)
    kfs = [Keyframe(0.0, tuple(q0), ()), Keyframe(move, tuple(q1), (symbol,))]
    return Trajectory(robot.name, "test", joints, times.tolist(), P.tolist(), V.tolist(), kfs, [], {}, rate)


@pytest.fixture(scope="module")
def hello():
    return verify_gesture("hello", "pepper")


def test_hello_passes_with_the_issue_json(hello):
    js = hello.to_json()
    assert list(js) == ["robot", "gesture", "passed", "tracking", "limit_violations", "collisions", "legibility",
                        "diagnostics", "reasons", "failure_kind"]
    assert js["reasons"] == [] and js["failure_kind"] is None
    assert set(js["tracking"]) == {"rms_deg", "max_deg"} and set(js["legibility"]) == {"match_rate", "distance_rad"}
    assert js["passed"] and js["robot"] == "pepper" and js["gesture"] == "hello"
    assert js["tracking"]["rms_deg"] <= 1.0
    assert js["legibility"]["match_rate"] == 1.0 and js["legibility"]["distance_rad"] == 0.0
    assert not js["limit_violations"] and not js["collisions"]


def test_a_safe_move_passes_every_check():
    traj = _trajectory(PEPPER, {"LShoulderPitch": 0.785})  # left arm forward low
    rep = verify_trajectory(traj, PEPPER, file="t.lab")
    assert rep.passed, [d.message for d in rep.diagnostics]


def test_over_a_position_limit_is_caught():
    lim = PEPPER.limits["LShoulderRoll"]
    traj = _trajectory(PEPPER, {"LShoulderRoll": lim.upper + 0.2})
    rep = verify_trajectory(traj, PEPPER, file="t.lab")
    assert "VER-E102" in _codes(rep)
    v = [f for f in rep.limit_violations if f.kind == "position" and f.joint == "LShoulderRoll"]
    assert v and v[0].limit == pytest.approx(lim.upper)
    d = next(d for d in rep.diagnostics if d.code == "VER-E102")
    assert d.span == Span("t.lab", 7, 5, 7, 6) and "pepper" in d.message and "t=" in d.message


def test_too_fast_is_caught_by_the_velocity_limit_and_tracking():
    # the whole arm swing in 0.12 s: far over ShoulderPitch's velocity limit
    traj = _trajectory(PEPPER, {"LShoulderPitch": -1.2}, move=0.12)
    rep = verify_trajectory(traj, PEPPER, file="t.lab")
    codes = _codes(rep)
    assert "VER-E103" in codes  # commanded (and simulated) velocity
    assert "VER-E101" in codes  # the controller cannot follow
    assert any(f.kind == "velocity" and f.joint == "LShoulderPitch" for f in rep.limit_violations)


def test_a_step_saturates_the_actuator():
    # a position step (no velocity): feedback asks far more than the URDF effort
    traj = _trajectory(PEPPER, {"LShoulderRoll": 1.2}, move=0.04)
    traj.velocities = [[0.0] * len(traj.joints) for _ in traj.times]  # a step, no feed-forward
    rep = verify_trajectory(traj, PEPPER)
    assert "VER-E104" in _codes(rep)
    f = next(f for f in rep.limit_violations if f.kind == "force")
    assert f.joint == "LShoulderRoll" and f.limit == pytest.approx(2.666)


def test_into_the_body_is_caught_with_time_and_links():
    # forearm folded into the chest
    traj = _trajectory(PEPPER, {"LShoulderPitch": 1.2, "LShoulderRoll": 0.01, "LElbowYaw": 0.0, "LElbowRoll": -1.5})
    rep = verify_trajectory(traj, PEPPER, file="t.lab")
    assert "VER-E105" in _codes(rep)
    links = {tuple(c.links) for c in rep.collisions}
    assert ("LForeArm", "torso") in links
    t = min(c.time for c in rep.collisions)
    assert 0.2 < t < 1.0  # during the move, not at the start
    d = next(d for d in rep.diagnostics if d.code == "VER-E105")
    assert d.span.line == 7 and d.extra["robot"] == "pepper"


def test_motion_that_does_not_show_the_score_is_illegible():
    # the score says left arm forward low; the arm goes up instead
    traj = _trajectory(PEPPER, {"LShoulderPitch": -1.2})
    rep = verify_trajectory(traj, PEPPER, file="t.lab")
    assert "VER-E106" in _codes(rep)
    assert rep.legibility["match_rate"] == 0.0
    assert rep.legibility["distance_rad"] > math.radians(60)
    (entry,) = [e for e in rep.legibility["per_symbol"] if e["column"] == "left_arm"]
    assert entry["score"] == "forward low" and entry["performed"] != "forward low"


def test_tracking_tolerance_is_a_parameter(hello):
    from laban.backends.verify.checks import Tolerances

    rep = verify_gesture("hello", "pepper", tolerances=Tolerances(tracking_rms_deg=0.01))
    assert "VER-E101" in _codes(rep)
    d = next(d for d in rep.diagnostics if d.code == "VER-E101")
    assert d.span is not None and d.span.file.endswith("hello.lab")


@pytest.mark.parametrize("name", ["pepper", "nao", "gesturebot", "talos", "g1", "icub", "romeo"])
def test_every_robot_builds_a_model_at_rest_without_new_contacts(name):
    import mujoco

    robot = get_robot(name)
    sm = sim_model_for(robot)
    m = sm.model
    assert m.nu == len(sm.joints) == len([j for j in robot.joints if j not in robot.mimic])
    assert m.neq == 0 and m.nq == len(sm.joints)  # everything else frozen
    assert m.ngeom > 0
    assert np.all(sm.kp > 0) and np.all(sm.kv > 0)
    # the project models keep their primitives; example-robot-data ones get hulls of their meshes
    assert sm.geometry == ("urdf" if name in ("pepper", "nao", "gesturebot") else "mesh hulls")
    d = mujoco.MjData(m)
    d.qpos[sm.qpos_adr] = [robot.rest.get(j, 0.0) for j in sm.joints]
    flags = m.opt.disableflags
    m.opt.disableflags = 0
    try:
        mujoco.mj_forward(m, d)
        for c in d.contact[: d.ncon]:  # touching at rest: only as deep as recorded
            pair = tuple(sorted((sm.geom_body[c.geom1], sm.geom_body[c.geom2])))
            assert -c.dist <= sm.rest_depth[pair] + 1e-9
    finally:
        m.opt.disableflags = flags


def test_model_build_is_deterministic_and_cached():
    a = sim_model_for(PEPPER)
    assert sim_model_for(PEPPER) is a
    b = build_model(PEPPER)
    assert np.allclose(a.kp, b.kp) and a.excluded_pairs == b.excluded_pairs


def test_gravity_compensation_holds_the_arm_still():
    traj = _trajectory(PEPPER, {}, move=0.5, hold=1.0)  # hold the rest pose
    rep = verify_trajectory(traj, PEPPER)
    assert rep.tracking["max_deg"] < 0.05


def test_without_feedforward_tracking_is_worse():
    from laban.backends.simmodel import ControllerConfig

    base = verify_gesture("hello", "pepper").tracking["rms_deg"]
    noff = verify_gesture("hello", "pepper", controller=ControllerConfig(velocity_feedforward=False)).tracking["rms_deg"]
    assert noff > 2 * base
