"""Compiled output against the snapshot of main taken before the compile-speed work
(tests/fixtures/backends/compiled/, written by benchmarks/snapshot_library.py): the same
joints, times, positions within 1e-6 rad, and the same diagnostics at the same places.
A sample of the library (every 9th gesture, the staged and torque-limited ones among
them) on the robots with primitive collision shapes; `snapshot_library.py --compare`
checks every gesture on every robot."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from laban.backends.compile import compile_score
from laban.backends.robots import get_robot
from laban.compiler.pipeline import load_score
from laban.stdlib_gestures import library

SNAPSHOT = Path(__file__).parent / "fixtures" / "backends" / "compiled"
NAMES = library().names()[::9]


@pytest.fixture(scope="module", params=["pepper", "nao"])
def reference(request):
    path = SNAPSHOT / f"{request.param}.npz"
    assert path.exists(), f"snapshot missing: {path} (benchmarks/snapshot_library.py writes it)"
    return get_robot(request.param), np.load(path)


@pytest.mark.parametrize("name", NAMES)
def test_compiled_gesture_matches_the_snapshot(reference, name):
    robot, ref = reference
    t = compile_score(load_score(name), robot)
    assert list(t.joints) == list(ref[f"{name}/joints"])
    times, pos = np.asarray(t.times), np.asarray(t.positions)
    assert times.shape == ref[f"{name}/times"].shape
    assert np.max(np.abs(times - ref[f"{name}/times"]), initial=0.0) <= 1e-6
    assert np.max(np.abs(pos - ref[f"{name}/positions"]), initial=0.0) <= 1e-6
    diags = [f"{d.code}@{d.span.line}:{d.span.col}" if d.span else d.code for d in t.diagnostics]
    assert diags == list(ref[f"{name}/diagnostics"])
