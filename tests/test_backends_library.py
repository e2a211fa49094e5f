"""Every bundled gesture x every bundled robot: no trajectory leaves the joint limits;
Pepper meets the fidelity targets of issue 4 over the whole library; golden outputs."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from laban.backends.compile import compile_gesture, compile_score
from laban.backends.robots import get_robot, list_robots
from laban.backends.trajectory import check_limits

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "fixtures" / "backends" / "golden"
UPDATE = os.environ.get("LABAN_UPDATE_GOLDEN") == "1"


@pytest.fixture(scope="module")
def library_scores():
    from laban.compiler.pipeline import load_score
    from laban.stdlib_gestures import library

    return [load_score(n) for n in library().names()]


@pytest.mark.parametrize("robot", list_robots())
def test_every_gesture_within_limits(robot, library_scores):
    r = get_robot(robot)
    for s in library_scores:
        t = compile_score(s, r)  # raises if the compiler's own gate fails
        assert check_limits(t, r) == [], s.name
        assert t.keyframes and t.times[-1] >= t.keyframes[-1].time - 1e-9


def test_pepper_fidelity_targets(library_scores):
    """Issue 4: every reachable symbol within 1 deg of Pepper's floor, mean <= 6 deg,
    unreachable symbols always reported."""
    r = get_robot("pepper")
    errs, unreachable_reported = [], True
    for s in library_scores:
        t = compile_score(s, r)
        warned = {(d.span.line, d.span.col) for d in t.diagnostics if d.code == "ROB-W001" and d.span}
        for e in t.fidelity["per_symbol"]:
            if e["status"] == "ok" and e["error_deg"] is not None:
                errs.append(e["error_deg"])
                assert e["error_deg"] <= e["floor_deg"] + 1.0, (s.name, e)
            elif e["status"] == "unreachable" and e["column"] in ("right_arm", "left_arm", "head"):
                unreachable_reported &= (e["line"], e["col"]) in warned
    assert len(errs) > 500
    assert sum(errs) / len(errs) <= 6.0
    assert unreachable_reported


# -- goldens -----------------------------------------------------------------------------------


def _golden_view(t) -> dict:
    return {
        "robot": t.robot,
        "gesture": t.gesture,
        "joints": t.joints,
        "duration": round(t.duration, 3),
        "keyframes": [{"time": round(k.time, 3), "positions": [round(p, 3) for p in k.positions],
                       "symbols": sorted(f"{s['column']}={s['value']}@{s['line']}:{s['col']}" for s in k.symbols)}
                      for k in t.keyframes],
        "diagnostics": [f"{d.code}@{d.span.line}:{d.span.col}" if d.span else d.code for d in t.diagnostics],
        "fidelity": {k: t.fidelity[k] for k in ("reachable", "unreachable", "dropped", "within_floor")},
    }


CASES = [("wave", "pepper"), ("wave", "gesturebot"), ("cross_turn", "pepper"), ("cross_turn", "talos")]


@pytest.mark.parametrize("gesture,robot", CASES)
def test_golden(gesture, robot):
    t = compile_gesture(GOLDEN / f"{gesture}.lab", robot)
    got = _golden_view(t)
    path = GOLDEN / f"{gesture}.{robot}.json"
    if UPDATE or not path.exists():
        path.write_text(json.dumps(got, indent=1) + "\n")
    want = json.loads(path.read_text())
    assert got["diagnostics"] == want["diagnostics"]
    assert got["fidelity"] == want["fidelity"]
    assert got["joints"] == want["joints"]
    assert got["duration"] == pytest.approx(want["duration"], abs=2e-3)
    assert len(got["keyframes"]) == len(want["keyframes"])
    for g, w in zip(got["keyframes"], want["keyframes"]):
        assert g["time"] == pytest.approx(w["time"], abs=2e-3)
        assert g["symbols"] == w["symbols"]
        assert g["positions"] == pytest.approx(w["positions"], abs=5e-3)  # IK tolerance [rad]
