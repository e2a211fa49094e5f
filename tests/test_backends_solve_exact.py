"""The solve stage's faster forms give the floats of the forms they replaced.

The key-pose check's ``collision`` / ``overload`` / ``badness_of`` are running maxima on
Python floats: each is compared here with the numpy expression it replaced, on random
configurations of robots with contact shapes and effort-limited joints."""

from __future__ import annotations

import numpy as np
import pytest

from laban.backends.contact import excess
from laban.backends.dynamics import HOLD_SHARE, M_PER_SHARE
from laban.backends.kinematics import kinematics_for
from laban.backends.robots import get_robot


@pytest.mark.parametrize("robot", ["pepper", "talos"])
def test_pose_check_maxima_are_the_numpy_forms(robot):
    from laban.backends.keyposes import _PoseCheck

    rob = get_robot(robot)
    kin = kinematics_for(rob)
    check = _PoseCheck(rob, kin, kin.rest)
    rng = np.random.default_rng(11)
    groups = [g for g in ("right_arm", "left_arm", "head") if rob.groups.get(g)]
    seen_contact = seen_load = 0
    for _ in range(40):
        q = rng.uniform(kin.lower, kin.upper)
        pairs = check.pc.contacts(q) if check.pc is not None else []
        sh = check.dyn.effort_shares(q) if len(check.usable) else np.zeros(0)
        for group in [None, *groups]:
            cm = check.pc.contact if check.pc is not None else None
            want_c = max([excess(dc, p, check.base, check.tol) for p, dc in pairs
                          if cm is not None and cm.moves_with(p, group)] + [0.0])
            d = sh - HOLD_SHARE
            if group is not None:
                d = d[np.array([check.joint_group[i] == group for i in check.usable], dtype=bool)]
            want_o = max(float(np.max(d, initial=0.0)), 0.0) if len(check.usable) else 0.0
            assert check.collision(q, group) == want_c
            assert check.overload(q, group) == want_o
            want_b = max(want_c / M_PER_SHARE, want_o)
            assert check.badness(q, group) == want_b
            if group is not None:
                assert check.badness_of(q, group) == (want_b, check.badness(q))
            seen_contact += want_c > 0
            seen_load += want_o > 0
    assert seen_contact  # random poses do collide: the contact branch is exercised
    assert robot != "talos" or seen_load  # TALOS's weak shoulders: the effort branch too
    kin.set_q(kin.rest)
