"""Every bundled gesture x every bundled robot: no trajectory leaves the joint limits;
the compiled library is the snapshot taken before the backend was restructured; Pepper
meets the fidelity targets of issue 4 over the whole library; golden outputs.

Each robot's library is compiled once per session (``compiled``), for the limits test,
the snapshot comparison and the fidelity targets alike."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from laban.backends.compile import compile_gesture, compile_score
from laban.backends.robots import get_robot, list_robots
from laban.backends.trajectory import check_limits

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "fixtures" / "backends" / "golden"
SNAPSHOT = ROOT / "tests" / "fixtures" / "backends" / "compiled"
# The robots whose compiled library is compared with the snapshot on every run (the
# whole set: `python benchmarks/snapshot_library.py --compare tests/fixtures/backends/compiled`).
SNAPSHOT_ROBOTS = ("pepper", "nao", "gesturebot")


def _snapshot_tool():
    spec = importlib.util.spec_from_file_location("snapshot_library", ROOT / "benchmarks" / "snapshot_library.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def library_scores():
    from laban.compiler.pipeline import load_score
    from laban.stdlib_gestures import library

    return [load_score(n) for n in library().names()]


@pytest.fixture(scope="module")
def compiled(library_scores):
    """robot -> the library compiled for it (compiled on first use, once)."""
    done: dict[str, list] = {}

    def get(robot: str) -> list:
        if robot not in done:
            r = get_robot(robot)
            done[robot] = [compile_score(s, r) for s in library_scores]  # raises if the compiler's own gate fails
        return done[robot]

    return get


@pytest.mark.parametrize("robot", list_robots())
def test_every_gesture_within_limits(robot, compiled):
    r = get_robot(robot)
    for t in compiled(robot):
        assert check_limits(t, r) == [], t.gesture
        assert t.keyframes and t.times[-1] >= t.keyframes[-1].time - 1e-9


# [rad, s] The same compiler on another CPU is not the same bits: OpenBLAS, Eigen and numpy
# pick their SIMD kernels by the CPU, so sums round differently (the snapshot, taken on an
# Intel Xeon, and an AMD EPYC differ by at most 1.9e-11 over the library on Pepper and NAO).
# A change of the compiler's output is 1e-6 rad and more; on one machine the bits hold
# (`benchmarks/snapshot_library.py --compare`, tolerance 0 by default).
CPU_TOL = 1e-9


@pytest.mark.parametrize("robot", SNAPSHOT_ROBOTS)
def test_compiled_library_is_the_snapshot(robot, compiled, library_scores):
    """The same samples (within ``CPU_TOL``) and the same diagnostics at the same places as
    before the change. A missing or unreadable snapshot fails; a gesture of the snapshot
    missing from the library fails; a gesture added since has no snapshot to match."""
    tool = _snapshot_tool()
    ref = np.load(SNAPSHOT / f"{robot}.npz")  # FileNotFoundError / BadZipFile: fails
    got: dict[str, np.ndarray] = {}
    for s, t in zip(library_scores, compiled(robot)):
        got.update(tool.trajectory_view(s.name, t))
    assert len(ref.files) >= 4 * len(tool.FIELDS) and len(ref.files) % len(tool.FIELDS) == 0, ref.files
    diffs = tool.differences(ref, got, tol=CPU_TOL)
    assert not diffs, f"{len(diffs)} arrays differ from the snapshot, e.g. " + "; ".join(diffs[:5])


def test_pepper_fidelity_targets(compiled):
    """Issue 4: every reachable symbol within 1 deg of Pepper's floor, mean <= 6 deg,
    unreachable symbols always reported."""
    errs, unreachable, unreported = [], 0, []
    for t in compiled("pepper"):
        warned = {(d.span.line, d.span.col) for d in t.diagnostics if d.code == "ROB-W001" and d.span}
        for e in t.fidelity["per_symbol"]:
            if e["status"] == "ok" and e["error_deg"] is not None:
                errs.append(e["error_deg"])
                assert e["error_deg"] <= e["floor_deg"] + 1.0, (t.gesture, e)
            elif e["status"] == "unreachable" and e["column"] in ("right_arm", "left_arm", "head"):
                unreachable += 1
                if (e["line"], e["col"]) not in warned:
                    unreported.append((t.gesture, e["line"], e["col"]))
    assert len(errs) > 500
    assert sum(errs) / len(errs) <= 6.0
    assert unreachable > 0  # the check below is not vacuous: the library has symbols Pepper cannot reach
    assert unreported == []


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


def golden_files() -> dict[Path, str]:
    """Every golden file of this module and its content now (tests/update_goldens.py writes them)."""
    return {GOLDEN / f"{g}.{r}.json": json.dumps(_golden_view(compile_gesture(GOLDEN / f"{g}.lab", r)), indent=1) + "\n"
            for g, r in CASES}


@pytest.mark.parametrize("gesture,robot", CASES)
def test_golden(gesture, robot):
    t = compile_gesture(GOLDEN / f"{gesture}.lab", robot)
    got = _golden_view(t)
    path = GOLDEN / f"{gesture}.{robot}.json"
    assert path.exists(), f"missing golden {path.name}: write it with `python tests/update_goldens.py`"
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
