"""One contact model: the compiler's checks (paths, key poses) and the verifier ask the
same shapes the same question through backends/contact.py, and get the same answer."""

from __future__ import annotations

import numpy as np
import pytest

from laban.backends.contact import DEPTH_TOL, contact_model_for, excess, penetrations
from laban.backends.kinematics import kinematics_for
from laban.backends.paths import path_checker_for
from laban.backends.robots import get_robot
from laban.backends.simmodel import sim_model_for


@pytest.fixture(scope="module")
def pepper():
    r = get_robot("pepper")
    return r, kinematics_for(r)


def _into_the_body(kin, cm):
    """The first of a seeded series of random arm configurations whose links touch beyond
    the rest pose's contact (crossed arms, a hand in the belly)."""
    rng = np.random.default_rng(0)
    lo, hi = np.asarray(kin.lower), np.asarray(kin.upper)
    base = cm.base(kin.rest)
    for _ in range(500):
        q = kin.rest.copy()
        arms = [kin.index[j] for j in kin.robot.groups["right_arm"] + kin.robot.groups["left_arm"]]
        q[arms] = lo[arms] + (hi[arms] - lo[arms]) * rng.random(len(arms))
        if cm.beyond(q, base):
            return q
    raise AssertionError("no touching configuration found")


def test_compiler_and_verifier_see_the_same_contacts(pepper):
    import mujoco

    robot, kin = pepper
    cm = contact_model_for(robot, kin.joint_names)
    q = _into_the_body(kin, cm)
    mine = sorted(cm.contacts(q))
    assert mine, "the test pose must touch"
    sm = sim_model_for(robot)  # the verifier's model, queried the verifier's way
    m = sm.model
    flags = int(m.opt.disableflags)
    m.opt.disableflags = flags & ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    try:
        theirs = sorted(penetrations(m, mujoco.MjData(m), sm.qpos_adr, sm.geom_body,
                                     q[[kin.index[j] for j in sm.joints]]))
    finally:
        m.opt.disableflags = flags
    assert mine == theirs
    # the path checker (compiler) answers through the same model
    assert sorted(path_checker_for(robot, kin).contacts(q)) == mine


def test_beyond_the_baseline(pepper):
    robot, kin = pepper
    cm = contact_model_for(robot, kin.joint_names)
    q = _into_the_body(kin, cm)
    contacts = cm.contacts(q)
    base = cm.base(kin.rest)
    got = {p for p, _ in cm.beyond(q, base)}
    want = {p for p, dc in contacts if dc - DEPTH_TOL - base.get(p, 0.0) > 0}
    assert got == want and got
    # a pose's own contacts are its baseline: nothing beyond them
    assert cm.beyond(q, cm.base(q)) == []
    assert excess(0.01, ("a", "b"), {("a", "b"): 0.004}, 0.004) == pytest.approx(0.002)
    # group filter: only contacts that an arm group's joints move
    for pair, _ in cm.beyond(q, base, group="right_arm"):
        assert "right_arm" in cm.body_groups[pair[0]] | cm.body_groups[pair[1]]
