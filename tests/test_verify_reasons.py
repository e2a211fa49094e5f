"""Failure reasons of `laban verify` (backends/verify/reasons.py), computed from evidence on
deliberately bad trajectories in real MuJoCo: a key pose in the body is `body`, a move
through the body between free key poses is `path`, an effort limit below the pose's
gravity torque is `effort`, and so on; the report, its JSON and the summary table carry them."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from laban.backends.robots import get_robot
from laban.backends.trajectory import Keyframe, Trajectory
from laban.backends.verify import verify_trajectory
from laban.backends.simmodel import build_model
from laban.backends.verify.report import summary_table
from laban.lang.errors import Diagnostic, Severity
from laban.lang.spans import Span

PEPPER = get_robot("pepper")
SYMBOL = {"column": "left_arm", "value": "forward low", "line": 7, "col": 5}
FOLD = {"LShoulderPitch": 1.2, "LShoulderRoll": 0.01, "LElbowYaw": 0.0, "LElbowRoll": -1.5}  # forearm in the chest


def _min_jerk(q0, q1, t0, t1, times):
    s = np.clip((times - t0) / (t1 - t0), 0.0, 1.0)[:, None]
    p = q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)
    v = np.where((times >= t0) & (times <= t1), 1.0, 0.0)[:, None] * (q1 - q0) * (30 * s**2 - 60 * s**3 + 30 * s**4) / (t1 - t0)
    return p, v


def _pose(robot, target: dict[str, float]) -> np.ndarray:
    q = np.array([robot.rest.get(j, 0.0) for j in robot.joints])
    for j, v in target.items():
        q[list(robot.joints).index(j)] = v
    return q


def _trajectory(robot, waypoints: list[tuple[float, dict]], key_times: list[float], *, end: float,
                rate: float = 50.0, symbol: dict = SYMBOL) -> Trajectory:
    """Minimum jerk through ``waypoints`` (time, joint targets) from rest; key frames
    (with SYMBOL) only at ``key_times``: the samples in between are what the test makes them."""
    times = np.arange(int(round(end * rate)) + 1) / rate
    q_prev, t_prev = _pose(robot, {}), 0.0
    P = np.repeat(q_prev[None, :], len(times), 0)
    V = np.zeros_like(P)
    for t, target in waypoints:
        q = _pose(robot, target)
        p, v = _min_jerk(q_prev, q, t_prev, t, times)
        sel = times >= t_prev
        P[sel], V[sel] = p[sel], v[sel]
        q_prev, t_prev = q, t
    kfs = [Keyframe(0.0, tuple(P[0]), ())]
    for t in key_times:
        k = int(round(t * rate))
        kfs.append(Keyframe(float(times[k]), tuple(P[k]), (symbol,)))
    return Trajectory(robot.name, "test", list(robot.joints), times.tolist(), P.tolist(), V.tolist(), kfs, [], {}, rate)


def _errors(rep):
    return [d for d in rep.diagnostics if d.severity is Severity.ERROR]


def _body_report():
    # the fold's upper arm hangs (place low): only the collision fails
    traj = _trajectory(PEPPER, [(1.0, FOLD)], [1.0], end=1.5, symbol={**SYMBOL, "value": "place low"})
    return verify_trajectory(traj, PEPPER, file="t.lab")


def _path_report():
    # rest -> (forearm through the chest) -> forward low; key frames only at the two free ends
    traj = _trajectory(PEPPER, [(1.0, FOLD), (2.0, {"LShoulderPitch": 0.785})], [2.0], end=2.5)
    return verify_trajectory(traj, PEPPER, file="t.lab")


def test_a_key_pose_in_the_body_is_a_body_reason():
    rep = _body_report()
    col = [d for d in _errors(rep) if d.code == "VER-E105" and d.extra["links"] == "LForeArm/torso"]
    assert col and col[0].extra["reason"] == "body"
    assert "body: the key pose at 1.00 s (left_arm: place low, line 7) puts LForeArm into torso on pepper" \
        in col[0].message
    r = next(r for r in rep.reasons if r.links == ("LForeArm", "torso"))
    assert r.category == "body" and r.robot_property and r.time == pytest.approx(1.0)
    assert {r.category for r in rep.reasons} == {"body"}
    assert rep.failure_kind == "robot property"


def test_a_key_pose_the_compiler_could_not_free_is_out_of_reach():
    """The same pose, reported by the compiler as one it could not free (ROB-W005 at its
    symbol; Pepper's description lets it tilt poses 60 deg off their symbols): no pose
    near the written one clears the body, the robot's reach; without the tilt allowed
    (collision_tilt_deg = 0) it stays the body's."""
    import dataclasses

    traj = _trajectory(PEPPER, [(1.0, FOLD)], [1.0], end=1.5, symbol={**SYMBOL, "value": "place low"})
    w005 = Diagnostic("ROB-W005", Severity.WARNING, "self-collision in the key pose at 1.00 s on pepper: "
                      "LForeArm touches torso", Span("t.lab", 7, 5, 7, 6))
    traj = dataclasses.replace(traj, diagnostics=[w005])
    rep = verify_trajectory(traj, PEPPER, file="t.lab")
    r = next(r for r in rep.reasons if r.links == ("LForeArm", "torso"))
    assert r.category == "reach" and r.robot_property
    assert ("the key pose at 1.00 s (left_arm: place low, line 7) puts LForeArm into torso" in r.message
            and "no pose within 60 deg of its symbols that clears the body (ROB-W005 at line 7)" in r.message)
    assert rep.failure_kind == "robot property"
    stiff = dataclasses.replace(PEPPER, collision_tilt_deg=0.0)
    assert {r.category for r in verify_trajectory(traj, stiff, file="t.lab").reasons} == {"body"}


def test_a_move_through_the_body_between_free_key_poses_is_a_path_reason():
    rep = _path_report()
    col = [d for d in _errors(rep) if d.code == "VER-E105" and d.extra["links"] == "LForeArm/torso"]
    assert col and col[0].extra["reason"] == "path"
    r = next(r for r in rep.reasons if r.links == ("LForeArm", "torso"))
    assert r.category == "path" and not r.robot_property
    assert ("the move from the key pose at 0.00 s to the key pose at 2.00 s (left_arm: forward low, line 7) sweeps "
            "LForeArm through torso") in r.message
    assert "both key poses are free" in r.message
    assert 0.2 < r.time < 1.8
    assert rep.failure_kind == "laban"


def _left_arm_forward():
    """Pepper's simulation model, LShoulderPitch's index in it, a trajectory holding the left
    arm forward and horizontal, MuJoCo's data in that pose, and the gravity torque [N m] at
    that shoulder there."""
    import mujoco

    sm = build_model(PEPPER)
    i = sm.joints.index("LShoulderPitch")
    traj = _trajectory(PEPPER, [(1.0, {"LShoulderPitch": 0.0})], [1.0], end=2.0,
                       symbol={**SYMBOL, "value": "forward middle"})  # arm forward, horizontal
    d = mujoco.MjData(sm.model)
    d.qpos[sm.qpos_adr] = np.asarray(traj.keyframes[-1].positions)[[PEPPER.joints.index(j) for j in sm.joints]]
    mujoco.mj_forward(sm.model, d)
    return sm, i, traj, d, abs(float(d.qfrc_gravcomp[sm.dof_adr[i]]))


def test_an_effort_limit_below_the_pose_gravity_torque_is_an_effort_reason():
    # a test-local model: LShoulderPitch's effort below what holding the arm forward needs
    sm, i, traj, d, g = _left_arm_forward()
    assert g > 0.5  # the arm's weight at the shoulder [N m]
    low = 0.6 * g
    sm.effort[i] = low
    sm.model.jnt_actfrcrange[sm.model.joint("LShoulderPitch").id] = [-low, low]
    rep = verify_trajectory(traj, PEPPER, model=sm)
    errs = [d for d in _errors(rep) if d.extra.get("joint") == "LShoulderPitch"]
    assert {d.code for d in errs} >= {"VER-E104"}
    assert all(d.extra["reason"] == "effort" for d in errs)
    r = next(r for r in rep.reasons if r.code == "VER-E104")
    assert r.robot_property and r.joint == "LShoulderPitch"
    need = float(re.search(r"holding this pose needs ([0-9.]+) N m at LShoulderPitch", r.message).group(1))
    assert g - 0.01 <= need <= 1.1 * g  # the worst commanded sample: about the horizontal arm
    assert f"its URDF effort limit is {low:.3g} N m" in r.message
    # the robot's as its URDF describes it, and what says otherwise (laban cannot know a spring)
    assert "counterbalance" in r.message and "[joints] effort = { LShoulderPitch = ... }" in r.message
    # the consequences (tracking, the sagging arm re-notated as another direction) follow the same reason
    assert {r.category for r in rep.reasons} == {"effort"} and rep.failure_kind == "robot property"
    # the untouched model: the same trajectory passes (the reason is the lowered limit)
    assert verify_trajectory(traj, PEPPER).passed
    # a limit robot.toml set is named as robot.toml's, with no advice to set it
    told = dataclasses.replace(PEPPER, effort={"LShoulderPitch": low})
    rep = verify_trajectory(traj, told, model=build_model(told))
    r = next(r for r in rep.reasons if r.code == "VER-E104")
    assert r.category == "effort" and f"robot.toml's [joints] effort gives it is {low:.3g} N m" in r.message
    assert "counterbalance" not in r.message


def test_a_shortfall_only_the_simulations_masses_have_is_laban_not_the_robot():
    """The verifier's MuJoCo model made heavier than the URDF (what MuJoCo's mass from
    collision shapes did to romeo_laas_small's massless links): the arm saturates holding
    the pose, but by the URDF's own masses (pinocchio, the compiler's dynamics) it holds it,
    so the reason is laban's model, never "the robot as its URDF describes it"."""
    import mujoco

    sm, i, traj, d, g = _left_arm_forward()
    eff = float(sm.effort[i])
    assert g < 0.9 * eff  # the URDF's arm holds the pose
    m = sm.model  # the arm's bodies 3x heavier in the simulation only
    arm = [b for b in range(m.nbody) if any(m.body(a).name == "LShoulder" for a in _ancestors(m, b))]
    assert arm
    m.body_mass[arm] *= 3.0
    mujoco.mj_forward(m, d)
    assert abs(float(d.qfrc_gravcomp[sm.dof_adr[i]])) > eff  # the simulation's arm cannot
    rep = verify_trajectory(traj, PEPPER, model=sm)
    rs = [r for r in rep.reasons if r.joint == "LShoulderPitch"]
    assert rs and all(r.category == "tracking" and not r.robot_property for r in rs), [str(r) for r in rep.reasons]
    assert any("disagrees with its URDF" in r.message for r in rs)
    assert not any("the robot as its URDF describes it cannot hold it" in r.message for r in rep.reasons)


def _ancestors(m, b: int) -> list[int]:
    out = [b]
    while b:
        b = int(m.body_parentid[b])
        out.append(b)
    return out


def test_saturation_while_accelerating_is_tracking_not_effort():
    # a position step: feedback saturates ShoulderRoll, but holding the pose needs less than its effort
    traj = _trajectory(PEPPER, [(0.04, {"LShoulderRoll": 0.9})], [0.04], end=1.0)
    traj.velocities = [[0.0] * len(traj.joints) for _ in traj.times]
    rep = verify_trajectory(traj, PEPPER)
    r = next(r for r in rep.reasons if r.code == "VER-E104")
    assert r.category == "tracking" and not r.robot_property
    assert "while accelerating" in r.message and "LShoulderRoll" in r.message
    assert rep.failure_kind == "laban"


def test_commanded_limits_and_illegible_key_poses_are_laban_reasons():
    lim = PEPPER.limits["LShoulderRoll"]
    rep = verify_trajectory(_trajectory(PEPPER, [(1.0, {"LShoulderRoll": lim.upper + 0.2})], [1.0], end=1.5), PEPPER)
    r = next(r for r in rep.reasons if r.code == "VER-E102")
    assert r.category == "limits" and not r.robot_property and "laban compile" in r.message
    # the score says forward low, the key pose itself points up: the compiler's pose, not the robot
    up = _trajectory(PEPPER, [(1.0, {"LShoulderPitch": -1.2})], [1.0], end=1.5)
    rep = verify_trajectory(up, PEPPER, file="t.lab")
    r = next(r for r in rep.reasons if r.code == "VER-E106")
    assert r.category == "legibility" and not r.robot_property
    # ... unless the compiler said the symbol is out of this robot's reach (ROB-W001)
    up.diagnostics = [Diagnostic("ROB-W001", Severity.WARNING, "left_arm `forward low` is out of reach",
                                 Span("t.lab", 7, 5, 7, 6), extra={"column": "left_arm"})]
    rep = verify_trajectory(up, PEPPER, file="t.lab")
    r = next(r for r in rep.reasons if r.code == "VER-E106")
    assert r.category == "reach" and r.robot_property
    # ... or that it tilted the key pose off its direction to keep the body free (ROB-W008)
    up.diagnostics = [Diagnostic("ROB-W008", Severity.WARNING, "left_arm 40.0 deg off its direction in the key pose "
                                 "to avoid a self-collision on pepper", Span("t.lab", 7, 5, 7, 6),
                                 extra={"column": "left_arm", "extra_deg": 40.0})]
    rep = verify_trajectory(up, PEPPER, file="t.lab")
    r = next(r for r in rep.reasons if r.code == "VER-E106")
    assert r.category == "body" and r.robot_property and "ROB-W008" in r.message


def test_json_reasons_and_the_summary_footer_counts():
    body, path = _body_report(), _path_report()
    js = body.to_json()
    assert "reasons" in js and js["failure_kind"] == "robot property"
    (r,) = [r for r in js["reasons"] if r.get("links") == ["LForeArm", "torso"]]
    assert r["category"] == "body" and r["robot_property"] is True and r["code"] == "VER-E105"
    assert r["message"].startswith("body: the key pose at 1.00 s") and r["time"] == pytest.approx(1.0)
    assert any(d.get("reason") == "body" for d in js["diagnostics"])
    assert path.to_json()["failure_kind"] == "laban"
    ok = verify_trajectory(_trajectory(PEPPER, [(1.0, {"LShoulderPitch": 0.785})], [1.0], end=1.5), PEPPER)
    assert ok.passed and ok.to_json()["reasons"] == [] and ok.failure_kind is None
    table = summary_table([body, path, ok], width=200)
    rows = table.splitlines()
    assert "body: VER-E105" in rows[1] and "path: VER-E105" in rows[2]
    assert rows[-1] == "3 runs: 1 passed, 2 failed (1 robot property: body 1; 1 laban: path 1)"


def test_the_summary_table_shows_blocked_symbols():
    """A symbol the compiler performed off its direction (fidelity `blocked`) is not in
    the match rate: the table counts it per run and in its footer."""
    from laban.backends.verify import verify_gesture

    rep = verify_gesture("help4", "g1")  # G1's left arm cannot cross its chest (`right middle`)
    assert rep.passed
    n = sum(1 for e in rep.legibility["per_symbol"] if e.get("status") == "blocked")
    assert n >= 1
    table = summary_table([rep], width=200).splitlines()
    assert table[0].split()[:6] == ["gesture", "robot", "result", "rms", "match", "blocked"]
    assert table[1].split()[5] == str(n)
    assert f"; {n} symbols blocked by the body or an actuator's effort" in table[-1]
