"""Key poses and the verifier on robots laban does not bundle (issue 12): the head tilted
out of a collision, a still joint held against its dry friction, and reasons that blame
the robot only for what is the robot's."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from laban.backends.robots import get_robot
from laban.backends.robots.description import example_robot_data_dir

ROOT = Path(__file__).resolve().parents[1]
ERD_SEEDS = ROOT / "tests" / "fixtures" / "backends" / "erd_seeds"


def _erd(rel: str) -> Path:
    p = example_robot_data_dir() / rel
    if not p.is_file():
        pytest.skip(f"example-robot-data has no {rel}")
    return p


def test_tiago_head_looking_down_clears_its_torso_column(tmp_path, monkeypatch, shared_pieces):
    """TIAGo's `think_d_low_l` looks `forward low`: head_2_link went 10-22 mm into
    torso_fixed_column_link while its collision mesh was read turned 90 deg (a Y_UP COLLADA
    file drawn Z-up), and the key-pose tilt had to tilt the head (ROB-W008). Read as drawn,
    the head clears the column: the pose stays on its symbol and the gesture verifies (the
    head tilt itself: tests/test_backends_keyposes.py)."""
    from laban.backends.compile import compile_score
    from laban.backends.contact import contact_model_for
    from laban.backends.robots.init import init_robot
    from laban.backends.verify import verify_gesture
    from laban.compiler.pipeline import load_score

    cache = tmp_path / "cache"
    if ERD_SEEDS.is_dir():
        shutil.copytree(ERD_SEEDS, cache / "seeds")
    shared_pieces(cache)
    monkeypatch.setenv("LABAN_CACHE_DIR", str(cache))
    robot = get_robot(init_robot(_erd("tiago_description/robots/tiago.urdf"), tmp_path / "tiago").path)
    t = compile_score(load_score("think_d_low_l"), robot)
    assert not [d for d in t.diagnostics if d.code == "ROB-W008" and d.extra.get("column") == "head"]
    cm = contact_model_for(robot, t.joints)
    worst = max((dict(cm.contacts(np.asarray(q))).get(("head_2_link", "torso_fixed_column_link"), 0.0)
                 for q in t.positions), default=0.0)
    assert worst < 0.004, worst
    r = verify_gesture("think_d_low_l", robot)
    assert r.passed, [d.message for d in r.diagnostics if d.severity.value == "error"][:3]


def test_a_still_joint_is_held_against_its_dry_friction(tmp_path):
    """z1's wrist roll (joint6: no group moves it, 1 N m of URDF friction) on a loop of
    18 N m/rad: the arm's swing pushed it off and the friction kept it there, 3.0-3.1 deg
    from its still command (kp x error below the friction: the PD loop's dead band).
    Its kp is now at least friction / 0.5 deg; the same swing keeps it within 1 deg."""
    from laban.backends.robots.init import init_robot
    from laban.backends.simmodel import MAX_OMEGA_DT, ControllerConfig, build_model
    from laban.backends.trajectory import Trajectory
    from laban.backends.playback import simulate

    robot = get_robot(init_robot(_erd("z1_description/urdf/z1.urdf"), tmp_path / "z1").path)
    ts = np.arange(0.0, 1.0 + 1e-9, 0.02)
    s = ts / 1.0
    mj, dmj = 10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4
    joints = list(robot.joints)
    q0 = np.zeros(len(joints))
    q0[joints.index("joint1")], q0[joints.index("joint2")], q0[joints.index("joint3")] = 1.571, 1.571, -2.88
    P, V = np.repeat(q0[None], len(ts), 0), np.zeros((len(ts), len(joints)))
    for j, amp in (("joint1", 0.9), ("joint2", -1.3)):  # `interesting`'s swing, the elbow folded
        P[:, joints.index(j)] += amp * mj
        V[:, joints.index(j)] = amp * dmj
    traj = Trajectory(robot.name, "swing", joints, ts.tolist(), P.tolist(), V.tolist())
    errs = {}
    for name, cfg in (("now", ControllerConfig()), ("before", ControllerConfig(friction_deadband_rad=1e9))):
        sm = build_model(robot, cfg)
        k = sm.joints.index("joint6")
        friction = float(sm.model.dof_frictionloss[sm.dof_adr[k]])
        if name == "now":
            inertia = sm.kv[k] ** 2 / (4 * sm.kp[k])  # kv = 2 sqrt(kp I)
            assert sm.kp[k] >= min(friction / cfg.friction_deadband_rad,
                                   inertia * (MAX_OMEGA_DT / cfg.timestep) ** 2) * (1 - 1e-9)
        res = simulate(sm, traj)
        errs[name] = float(np.degrees(np.abs(res.q[:, k] - res.q_ref[:, k]).max()))
    assert friction == pytest.approx(1.0)
    assert errs["now"] < 1.0 and errs["before"] > 2.0, errs


def test_simulated_overshoot_is_limits_only_past_the_same_limit():
    """A simulated joint past its *upper* limit is `limits` (a commanded motion beyond
    it) only when the reference passes that upper limit; the splines' 1e-6 rad dip under
    the *lower* one is not that (PR2 `goodbye`: a saturated shoulder fell past its upper
    limit and the failure was blamed on laban's limits)."""
    from types import SimpleNamespace

    from laban.backends.simmodel import sim_model_for
    from laban.backends.verify.reasons import _commanded_over
    from laban.lang.errors import Diagnostic, Severity

    robot = get_robot("pepper")
    sm = sim_model_for(robot)
    j = "LShoulderPitch"
    i = sm.joints.index(j)
    lim = robot.limits[j]
    n = 50
    times = np.arange(1, n + 1) * 0.004
    q = np.zeros((n, len(sm.joints)))
    q_ref = np.zeros_like(q)
    q_ref[:, i] = np.linspace(lim.lower - 1.2e-6, lim.upper, n)  # touches both limits, passes neither
    q[:, i] = q_ref[:, i]
    q[40:, i] = lim.upper + 0.02  # the simulated joint past the upper limit
    sim = SimpleNamespace(times=times, q=q, q_ref=q_ref, qd=np.zeros_like(q), qd_ref=np.zeros_like(q))
    ev = SimpleNamespace(sm=sm, sim=sim)
    d = Diagnostic("VER-E102", Severity.ERROR, "x", extra={"joint": j, "source": "simulated"})
    assert not _commanded_over(ev, d, i, j, float(times[40]))
    q_ref[45:, i] = lim.upper + 0.01  # now the reference itself passes the upper limit
    assert _commanded_over(ev, d, i, j, float(times[40]))
    # a velocity overshoot: the reference beyond the limit with the other sign does not count
    sim.qd[40:, i] = lim.velocity * 1.2
    sim.qd_ref[:, i] = -lim.velocity * 1.1
    v = Diagnostic("VER-E103", Severity.ERROR, "x", extra={"joint": j, "source": "simulated"})
    assert not _commanded_over(ev, v, i, j, float(times[40]))
    sim.qd_ref[44, i] = lim.velocity * 1.1
    assert _commanded_over(ev, v, i, j, float(times[40]))


def test_a_contact_only_on_laban_hulls_is_not_the_body(tmp_path, monkeypatch):
    """tiago_dual's `robot_d` raises the left arm `left high`: one convex hull of
    torso_lift_link's meshes held arm_left_3_link 154 mm inside it (129 mm before the
    Y_UP fix of the arm meshes), while the meshes themselves are 130 mm apart (verify called
    it `body`, a robot property). The convex pieces (init's `geometry = "hull"`,
    backends/pieces.py) leave at most two gaps' worth of it (a piece may keep GAP, 15 mm, of
    space the meshes leave free, and the arm's own hull as much again: 11 mm measured on an
    Intel Xeon, 21 mm on an AMD EPYC with the same pieces); the mesh check still sees the gap
    where a piece keeps some, and `shape` is laban's, not the robot's."""
    import laban.backends.simmodel as simmodel
    from laban.backends.contact import ContactModel, contact_model_for
    from laban.backends.pieces import GAP
    from laban.backends.robots.init import init_robot
    from laban.backends.verify.meshes import mesh_depth
    from laban.backends.verify.reasons import ROBOT_PROPERTY

    robot = get_robot(init_robot(_erd("tiago_description/robots/tiago_dual.urdf"), tmp_path / "td").path)
    pose = {"arm_left_1_joint": -0.1387, "arm_left_2_joint": -0.7366, "arm_left_3_joint": 0.1165,
            "arm_left_4_joint": 0.895, "arm_left_5_joint": 0.2015}  # robot_d's key pose at 3.30 s
    values = {**{j: robot.rest.get(j, 0.0) for j in robot.joints}, **pose}
    names = list(robot.joints)
    q = np.array([values[j] for j in names])
    pieces = dict(contact_model_for(robot, names).contacts(q))
    pair = ("arm_left_3_link", "torso_lift_link")
    assert pieces.get(pair, 0.0) < 2 * GAP, pieces
    monkeypatch.setattr(simmodel, "piece_links", lambda robot, links=None: {})  # one hull per link
    hulls = dict(ContactModel(robot, names, sm=simmodel.build_model(robot)).contacts(q))
    assert hulls.get(pair, 0.0) > 0.1, hulls
    assert mesh_depth(robot, values, pair) < -0.1  # the meshes: more than 100 mm apart
    # where the meshes do touch, they say so: the arm folded into its own shoulder link
    assert mesh_depth(robot, values, ("arm_left_3_link", "arm_left_2_link")) > -0.01
    assert ROBOT_PROPERTY["shape"] is False and ROBOT_PROPERTY["body"] is True


def test_baxter_elbow_is_clear_of_the_torso_pieces(tmp_path, monkeypatch, shared_pieces):
    """Baxter's `please4` (both forearms `forward low`): the left upper elbow was 18 mm in
    laban's one hull of the torso meshes, 90 mm from the meshes (`shape`, laban's). With the
    torso in convex pieces (init's `geometry = "hull"`, backends/pieces.py) no reason names
    the torso; the forearms crossing, which the meshes confirm, in a pose the compiler
    could not free (ROB-W005, tilts up to 60 deg) are `reach`: the run fails for a
    property of the robot."""
    from laban.backends.robots.init import init_robot
    from laban.backends.verify import verify_gesture
    from laban.backends.verify.report import ROBOT_PROPERTY as ROBOTS

    cache = tmp_path / "cache"
    if ERD_SEEDS.is_dir():
        shutil.copytree(ERD_SEEDS, cache / "seeds")
    shared_pieces(cache)
    monkeypatch.setenv("LABAN_CACHE_DIR", str(cache))
    robot = get_robot(init_robot(_erd("baxter_description/urdf/baxter.urdf"), tmp_path / "baxter").path)
    r = verify_gesture("please4", robot)
    cats = {(x.category, x.links) for x in r.reasons}
    assert not any("torso" in (links or ()) for _c, links in cats), cats
    assert any(c == "reach" and "right_lower_forearm" in (links or ()) for c, links in cats), cats
    assert r.failure_kind == ROBOTS


def _erd_or_skip(rel: str) -> Path:
    """``rel`` in example-robot-data; the test is skipped when the package or the model is absent."""
    from laban.lang.errors import LabanError

    try:
        return _erd(rel)
    except LabanError:
        pytest.skip("example-robot-data is not installed")


def test_romeo_laas_small_rests_hanging_and_holds_what_its_urdf_holds(tmp_path, monkeypatch):
    """LAAS's Romeo (33 DOF), as `robots init` drafts it. Two laban faults made it 6/92:
    (1) MuJoCo gave its massless collision-shape links (a 0.22 m cylinder and a 65 mm
    sphere on each wrist, a pill on the head, ...) the mass of their shapes: 165 kg of
    robot where the URDF says 40.8, hands of 2.7 kg on 0.6 N m wrists, and `effort` blamed
    on the robot. (2) Init's rest check counted pairs that overlap by construction (the
    elbow's capsule inside the upper arm's, the shoulder's inside the torso's) sinking
    deeper: every hanging candidate failed and the right arm rested forward, elbow up.
    Now both arms hang, and `beat` (which failed for `effort` with 4.7 s of a saturated
    wrist) verifies."""
    import pinocchio as pin

    from laban.backends.robots.init import init_robot
    from laban.backends.simmodel import sim_model_for
    from laban.backends.verify import verify_gesture

    urdf = _erd_or_skip("romeo_description/urdf/romeo_laas_small.urdf")
    cache = tmp_path / "cache"
    if ERD_SEEDS.is_dir():
        shutil.copytree(ERD_SEEDS, cache / "seeds")
    monkeypatch.setenv("LABAN_CACHE_DIR", str(cache))
    rep = init_robot(urdf, tmp_path / "robot")
    assert "right arm rest: hanging out, elbow bent" in rep.guessed, rep.guessed
    assert "left arm rest: hanging out, elbow bent" in rep.guessed, rep.guessed
    robot = get_robot(rep.path)
    sm = sim_model_for(robot)
    urdf_mass = sum(i.mass for i in pin.buildModelFromXML(robot.urdf_text()).inertias)
    assert abs(float(sm.model.body_subtreemass[0]) - urdf_mass) < 0.01, (sm.model.body_subtreemass[0], urdf_mass)
    r = verify_gesture("beat", robot)
    assert r.passed, [d.message for d in r.diagnostics][:3]
