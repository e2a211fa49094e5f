"""Torque-aware timing (backends/dynamics.py): gravity and inertia on the robot's URDF, the
acceleration a move may use, and its effect on a Talos gesture the verifier used to flag
as saturated while accelerating."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from laban.backends.compile import compile_gesture
from laban.backends.dynamics import SAFETY, Dynamics, TorqueAwareAccel, dynamics_for
from laban.backends.kinematics import kinematics_for
from laban.backends.motion import PEAK_ACC, Move, plan_timing
from laban.backends.robots import get_robot


@pytest.fixture(scope="module")
def talos():
    r = get_robot("talos")
    kin = kinematics_for(r)
    return r, kin, dynamics_for(r, kin.joint_names)


def _pose(kin, **vals) -> np.ndarray:
    q = kin.rest.copy()
    for j, v in vals.items():
        q[kin.index[j]] = v
    return q


def test_gravity_matches_a_hand_computation(talos):
    """The elbow's gravity torque is the moment of the forearm's (subtree's) weight about the
    elbow axis: r x (m g) . axis, with the subtree's mass and centre of mass."""
    r, kin, dyn = talos
    q = _pose(kin, arm_left_1_joint=0.3, arm_left_2_joint=0.6, arm_left_4_joint=-1.2, torso_1_joint=0.4)
    g = dyn.gravity(q)
    m, d = dyn.model, dyn.model.createData()
    qf = dyn._full(q)
    pin.centerOfMass(m, d, qf, True)  # per-joint subtree com (in the joint frame) and mass
    pin.forwardKinematics(m, d, qf)
    for j in ("arm_left_4_joint", "arm_left_2_joint", "arm_left_1_joint"):
        jid = m.getJointId(j)
        oMi = d.oMi[jid]
        axis = oMi.rotation @ _axis(m, jid)
        weight = d.mass[jid] * np.array([0.0, 0.0, -9.81])
        moment = np.cross(oMi.rotation @ d.com[jid], weight) @ axis
        hold = -moment  # the actuator holds against gravity's moment
        assert abs(g[kin.index[j]] - hold) < 1e-6 * max(1.0, abs(hold)), j
    assert abs(g[kin.index["arm_left_2_joint"]]) > 1.0  # a real load, not a trivial zero
    assert abs(g[kin.index["torso_1_joint"]]) < 1e-9  # yaw about the vertical: no gravity torque


def _axis(m, jid) -> np.ndarray:
    """Unit axis of a revolute joint in its own frame (pinocchio's RX/RY/RZ or unaligned)."""
    jm = m.joints[jid]
    name = jm.shortname()
    if name.startswith("JointModelR") and name[-1] in "XYZ":
        return np.eye(3)["XYZ".index(name[-1])]
    return np.asarray(jm.extract().axis, float)


def test_gravity_and_inertia_match_the_verifiers_mujoco_model(talos):
    """The retimer's gravity and inertia (pinocchio) are what the verifier's MuJoCo model
    simulates (its own gravity, its own mass matrix with the armature it adds)."""
    import mujoco

    from laban.backends.simmodel import sim_model_for

    r, kin, dyn = talos
    sm = sim_model_for(r)
    q = _pose(kin, arm_right_1_joint=-0.5, arm_right_2_joint=-0.8, arm_right_4_joint=-1.0, torso_1_joint=-0.3)
    d = mujoco.MjData(sm.model)
    d.qpos[sm.qpos_adr] = [q[kin.index[j]] for j in sm.joints]
    mujoco.mj_forward(sm.model, d)
    f = np.zeros(sm.model.nv)
    mujoco.mj_rne(sm.model, d, 0, f)
    M = np.zeros((sm.model.nv, sm.model.nv))
    mujoco.mj_fullM(sm.model, d, M)
    g, Mp = dyn.gravity(q), dyn.inertia(q)
    for k, j in enumerate(sm.joints):
        i = kin.index[j]
        assert abs(g[i] - f[sm.dof_adr[k]]) < 0.02 * abs(f[sm.dof_adr[k]]) + 0.05, j
        Mj = M[sm.dof_adr[k], sm.dof_adr[k]]
        assert abs(Mp[i, i] - Mj) < 0.03 * Mj + 1e-3, j
    assert dyn.armature == pytest.approx(float(sm.model.dof_armature[sm.dof_adr[0]]), rel=0.01)


def test_torque_limited_joint_gets_a_lower_acceleration(talos):
    """Torso yaw carrying both arms held out: 78 N m cannot give 2.8+ kg m^2 the
    description's 15 rad/s^2 with the safety share; the limit is the torque's, and the
    inertial torque at the planned duration stays inside SAFETY x (effort - gravity)."""
    r, kin, dyn = talos
    held = _pose(kin, arm_left_2_joint=1.4, arm_right_2_joint=-1.4)
    base = np.array([r.limits[j].acceleration for j in kin.joint_names])
    acc = TorqueAwareAccel(dyn, base, lambda t: held)
    i = kin.index["torso_1_joint"]
    q0 = held[[i]]
    m = Move("torso", np.array([i]), 0.0, 0.5, q0, q0 + 0.9)
    a = acc(m)
    assert a[i] < base[i]
    lim = acc.limit(m)
    assert lim is not None and kin.joint_names[lim.joint] == "torso_1_joint"
    M = dyn.inertia(held)[i, i]
    assert a[i] == pytest.approx(SAFETY * (lim.effort - lim.gravity) / M, rel=0.05)
    # A small head move is not torque-limited: the description's limit stays.
    h = kin.index["head_2_joint"]
    mh = Move("head", np.array([h]), 0.0, 0.5, held[[h]], held[[h]] + 0.2)
    assert acc(mh)[h] == base[h] and acc.limit(mh) is None
    # The retimer uses it: the move is stretched to the torque's duration.
    plan_timing([m], 0.5, np.full(len(base), 100.0), acc)
    T = m.w1 - m.w0
    peak = M * PEAK_ACC * 0.9 / T**2
    assert peak <= SAFETY * (lim.effort - lim.gravity) * 1.001
    assert m.limit_joint == i


def test_flat_array_amax_still_works():
    """An array ``amax`` (the pre-torque interface, still used by callers that have no
    robot) times a move exactly as before."""
    m = Move("head", np.array([0]), 0.0, 0.1, np.array([0.0]), np.array([1.0]))
    plan_timing([m], 0.1, np.array([100.0]), np.array([10.0]))
    assert m.w1 - m.w0 == pytest.approx(np.sqrt(PEAK_ACC / (10.0 * 0.995)), rel=1e-6)


def test_talos_torso_turn_is_slowed_for_torque_and_tracks():
    """`test` turns the torso 50 deg in 0.5 s. Its arms start held level forward, which
    TALOS' shoulders cannot hold: they are lowered (keyposes.py, ROB-W008); the turn is
    then slowed for the torque the torso yaw has (ROB-W002 names a torso joint's torque)
    and the verifier finds no actuator saturated while accelerating. (Before the arms were
    lowered it was torso_2_joint, the pitch that does not move but holds the trunk with 71
    of its 78 N m, that limited the turn.)"""
    from laban.backends.verify import verify_gesture

    r = get_robot("talos")
    traj = compile_gesture("test", r)
    w2 = [d for d in traj.diagnostics if d.code == "ROB-W002"]
    assert w2 and w2[0].extra["joint"].startswith("torso_") and "torque" in w2[0].message
    rep = verify_gesture("test", r)
    assert not [x for x in rep.reasons if x.category == "tracking"], [str(x) for x in rep.reasons]


def test_phases_batch_is_gravity_and_motion_phase_by_phase():
    """The torque model's batch over its phases: the same floats as one call per phase."""
    from laban.backends.dynamics import _PHASE_DDS, _PHASE_DS
    from laban.backends.geometry import cross3

    robot = get_robot("pepper")
    kin = kinematics_for(robot)
    dyn = dynamics_for(robot, kin.joint_names)
    rng = np.random.default_rng(3)
    idx = np.array([kin.index[j] for j in robot.groups["right_arm"]])
    dq = rng.uniform(-1.0, 1.0, len(idx))
    bodies = np.clip(kin.rest + rng.normal(0.0, 0.3, (9, len(kin.rest))), kin.lower, kin.upper)
    G, H = dyn.phases_gravity_and_motion(bodies, idx, _PHASE_DS[:, None] * dq, _PHASE_DDS[:, None] * dq)
    for p in range(9):
        g, h = dyn.gravity_and_motion(bodies[p].copy(), idx, _PHASE_DS[p] * dq, _PHASE_DDS[p] * dq)
        assert np.array_equal(G[p], g) and np.array_equal(H[p], h)
    for a, b in rng.normal(size=(200, 2, 3)):
        assert np.array_equal(cross3(a, b), np.cross(a, b))


def test_prepared_batch_is_one_move_at_a_time():
    """TorqueAwareAccel.prepare (the retimer asks for a timeline's moves at once) gives every
    move the same limits and torque limit, to the bit, as asking move after move: moves of
    each arm and the head, a still one, a repeated one, bodies varying along the score."""
    robot = get_robot("pepper")
    kin = kinematics_for(robot)
    dyn = dynamics_for(robot, kin.joint_names)
    base = np.array([robot.limits[j].acceleration for j in kin.joint_names])
    rng = np.random.default_rng(5)
    grid = np.clip(kin.rest + rng.normal(0.0, 0.4, (40, len(kin.rest))), kin.lower, kin.upper)

    def body_at(t):
        return grid[min(int(t * 10), 39)]

    moves = []
    for k in range(24):
        g = ("left_arm", "right_arm", "head")[k % 3]
        idx = np.array([kin.index[j] for j in robot.groups[g]])
        q0 = np.clip(kin.rest[idx] + rng.normal(0.0, 0.5, len(idx)), kin.lower[idx], kin.upper[idx])
        q1 = q0.copy() if k == 5 else np.clip(q0 + rng.normal(0.0, 1.2, len(idx)), kin.lower[idx], kin.upper[idx])
        t0 = float(rng.uniform(0.0, 3.0))
        moves.append(Move(g, idx, t0, t0 + float(rng.uniform(0.1, 0.9)), q0, q1))
    moves.append(Move(moves[3].group, moves[3].idx, moves[3].t0, moves[3].t1, moves[3].q0.copy(), moves[3].q1.copy()))
    dyn.torque_memo.clear()
    one = TorqueAwareAccel(dyn, base, body_at)
    ref = [(one(m).tobytes(), one.limit(m) and vars_of(one.limit(m))) for m in moves]
    dyn.torque_memo.clear()
    batch = TorqueAwareAccel(dyn, base, body_at)
    batch.prepare(moves)
    got = [(batch(m).tobytes(), batch.limit(m) and vars_of(batch.limit(m))) for m in moves]
    assert got == ref and sum(r[1] is not None for r in ref) >= 3


def vars_of(lim):
    return (lim.joint, lim.duration, lim.effort, lim.gravity)


def _reference_answer(acc, dyn, idx, dq, B):
    """The torque model of one move as it was written on arrays (numpy's np.where under
    errstate for the damped 1 / T, the scattered ds * dq, np.minimum for the limits): what
    TorqueAwareAccel's Python-float and masked forms must give to the bit."""
    from laban.backends.dynamics import _PHASE_DDS, _PHASE_DS, _scatter

    G = np.empty((len(B), len(dyn.joint_names)))
    H = np.empty_like(G)
    for p in range(len(B)):
        G[p], H[p] = dyn.gravity_and_motion(B[p].copy(), idx, _PHASE_DS[p] * dq, _PHASE_DDS[p] * dq)
    cols = dyn.usable_idx
    eff = dyn.effort[cols]
    Gu, Hu = G[:, cols], H[:, cols]
    room = acc.safety * (eff - dyn.friction[cols] - np.sign(Hu) * Gu)
    aH = np.abs(Hu)
    hopeless = (eff - np.abs(Gu) <= acc.hold_floor * eff) | (room <= 0)
    aH[hopeless] = 0.0
    t2 = aH / np.maximum(room, 1e-12)
    bV = np.abs(_PHASE_DS[:, None] * _scatter(dq, idx, cols)) * dyn.damping[cols]
    bV[hopeless] = 0.0
    over = (bV > 0) & (bV > (room / acc.safety - room) * np.sqrt(t2))
    if over.any():
        a, b, r = aH[over], bV[over], room[over]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.where(a > 1e-12, (np.sqrt(b * b + 4 * a * r) - b) / (2 * a), r / b)
        t2[over] = np.maximum(t2[over], 1.0 / x ** 2)
    T2 = float(t2.max())
    if T2 <= 1e-12:
        return acc.base, False
    adq, base = np.abs(dq), acc.base[idx]
    out = acc.base.copy()
    out[idx] = lowered = np.where(adq > 1e-12, np.minimum(base, PEAK_ACC * adq / T2), base)
    return out, bool((lowered < base).any())


@pytest.mark.parametrize("name", ["pepper", "talos"])
def test_the_torque_model_is_its_array_form(name):
    """TorqueAwareAccel's answers (Python floats for the limits, the damped branch computed
    only where chosen, ds * dq read from the phases' velocity rows) equal the array form
    they replace, to the bit: random moves of every arm and the head, damped or not
    (a heavy damping makes the damped branch fire; a zero one leaves it out)."""
    from laban.backends.dynamics import _PHASE_S, _PHASE_U

    robot = get_robot(name)
    kin = kinematics_for(robot)
    dyn = dynamics_for(robot, kin.joint_names)
    base = np.array([robot.limits[j].acceleration for j in kin.joint_names])
    rng = np.random.default_rng(11)
    grid = np.clip(kin.rest + rng.normal(0.0, 0.4, (40, len(kin.rest))), kin.lower, kin.upper)
    saved = dyn.damping
    try:
        lowered = 0
        for scale in (1.0, 0.0, 50.0):
            dyn.damping = saved * scale
            dyn.torque_memo.clear()
            acc = TorqueAwareAccel(dyn, base, lambda t: grid[min(int(t * 10), 39)])
            for k in range(30):
                g = ("left_arm", "right_arm", "head")[k % 3]
                idx = np.array([kin.index[j] for j in robot.groups[g]])
                q0 = np.clip(kin.rest[idx] + rng.normal(0.0, 0.5, len(idx)), kin.lower[idx], kin.upper[idx])
                q1 = np.clip(q0 + rng.normal(0.0, 1.2, len(idx)), kin.lower[idx], kin.upper[idx])
                if k % 7 == 0:
                    q1[0] = q0[0]  # a joint of the move that stays
                t0 = float(rng.uniform(0.0, 3.0))
                m = Move(g, idx, t0, t0 + float(rng.uniform(0.1, 0.9)), q0, q1)
                B = np.array([grid[min(int(t * 10), 39)] for t in (t0 + _PHASE_U * (m.t1 - m.t0))])
                B[:, idx] = q0 + _PHASE_S[:, None] * (q1 - q0)
                ref, low = _reference_answer(acc, dyn, idx, q1 - q0, B)
                assert acc(m).tobytes() == ref.tobytes() and (acc.limit(m) is not None) == low
                lowered += low
        assert lowered >= 10
    finally:
        dyn.damping = saved
        dyn.torque_memo.clear()
