"""The issue-5 quality targets on the whole bundled library, on Pepper (about 10 s).

Speed targets are in benchmarks/bench_verify.py; this checks what the runs find."""

from __future__ import annotations

import pytest

from laban.backends.verify import verify_many
from laban.lang.errors import Severity
from laban.stdlib_gestures import library


@pytest.fixture(scope="module")
def pepper_reports():
    return verify_many(library().names(), ["pepper"])


@pytest.fixture(scope="module")
def weak_pepper_reports():
    """Two library gestures on a test-local Pepper whose shoulders hold 0.3 N m: they fail
    (the library passes on Pepper, so the failure checks below would otherwise see none)."""
    from laban.backends.compile import compile_score, load_score
    from laban.backends.robots import get_robot
    from laban.backends.simmodel import build_model
    from laban.backends.verify import verify_trajectory

    rob = get_robot("pepper")
    sm = build_model(rob)
    for j in ("LShoulderPitch", "RShoulderPitch"):
        sm.effort[sm.joints.index(j)] = 0.3
        sm.model.jnt_actfrcrange[sm.model.joint(j).id] = [-0.3, 0.3]
    out = []
    for name in ("many", "please4"):
        score = load_score(name)
        out.append(verify_trajectory(compile_score(score, rob), rob, score=score, model=sm))
    assert not any(r.passed for r in out)
    return out


def test_every_gesture_runs(pepper_reports):
    assert len(pepper_reports) == len(library().names())
    assert all(r.sim for r in pepper_reports)  # none rejected by the compiler


def test_legibility_on_pepper_over_reachable_symbols(pepper_reports):
    matched = sum(r.legibility["matched"] for r in pepper_reports)
    reachable = sum(r.legibility["reachable"] for r in pepper_reports)
    assert reachable > 500
    assert matched / reachable >= 0.95


def test_tracking_within_one_degree_unless_a_motor_saturates(pepper_reports):
    for r in pepper_reports:
        codes = {d.code for d in r.diagnostics if d.severity is Severity.ERROR}
        if "VER-E104" in codes:
            continue  # the torque limit, not the controller: reported as such
        assert r.tracking["rms_deg"] <= 1.0, (r.gesture, r.tracking)


def test_every_failure_is_named_and_located(pepper_reports, weak_pepper_reports):
    failed = [r for r in pepper_reports + weak_pepper_reports if not r.passed]
    assert len(failed) >= len(weak_pepper_reports)
    for r in failed:
        errs = [d for d in r.diagnostics if d.severity is Severity.ERROR]
        assert errs, r.gesture
        for d in errs:
            assert d.code.startswith("VER-E") and d.extra.get("robot") == "pepper"
            assert d.span is not None and d.span.file.endswith(".lab"), (r.gesture, d.message)


def test_every_failure_has_a_computed_reason(pepper_reports, weak_pepper_reports):
    from laban.backends.verify.reasons import CATEGORIES

    for r in pepper_reports + weak_pepper_reports:
        errs = [d for d in r.diagnostics if d.severity is Severity.ERROR]
        assert len(r.reasons) == len(errs), r.gesture
        assert all(d.extra.get("reason") in CATEGORIES for d in errs), r.gesture
        assert (r.failure_kind is None) == r.passed and r.failure_kind in (None, "robot property", "laban")
