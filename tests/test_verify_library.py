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


def test_every_failure_is_named_and_located(pepper_reports):
    for r in pepper_reports:
        if r.passed:
            continue
        errs = [d for d in r.diagnostics if d.severity is Severity.ERROR]
        assert errs, r.gesture
        for d in errs:
            assert d.code.startswith("VER-E") and d.extra.get("robot") == "pepper"
            assert d.span is not None and d.span.file.endswith(".lab"), (r.gesture, d.message)


def test_every_failure_has_a_computed_reason(pepper_reports):
    from laban.backends.verify.reasons import CATEGORIES

    for r in pepper_reports:
        errs = [d for d in r.diagnostics if d.severity is Severity.ERROR]
        assert len(r.reasons) == len(errs), r.gesture
        assert all(d.extra.get("reason") in CATEGORIES for d in errs), r.gesture
        assert (r.failure_kind is None) == r.passed and r.failure_kind in (None, "robot property", "laban")
