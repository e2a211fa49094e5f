"""Every golden test can fail: with its golden deleted or corrupted (in a temporary copy),
each one fails; with the copy untouched, it passes (so the failure is the golden's).

The golden tests are run here as plain functions against their module, its golden folder
pointed at the copy."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent


def _module(name: str):
    spec = importlib.util.spec_from_file_location(f"_goldens_{name}", HERE / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _fails(fn, *args) -> bool:
    try:
        fn(*args)
    except (AssertionError, OSError, ValueError):
        return True
    return False


def _corrupt(path: Path) -> None:
    text = path.read_text()
    i = next(i for i, c in enumerate(text) if c.isalnum())  # the first letter or digit changes
    path.write_text(text[:i] + ("x" if text[i] != "x" else "y") + text[i + 1:])


def test_ir_golden(tmp_path, monkeypatch):
    mod = _module("test_lang_ir_golden")
    monkeypatch.setattr(mod, "DIR", shutil.copytree(mod.DIR, tmp_path / "ir"))
    name = mod.CASES[0]
    assert not _fails(mod.test_ir_golden, name)
    _corrupt(mod.DIR / f"{name}.ir.txt")
    assert _fails(mod.test_ir_golden, name)
    (mod.DIR / f"{name}.ir.txt").unlink()
    assert _fails(mod.test_ir_golden, name)


def test_every_ir_and_fmt_golden_has_its_input():
    """A deleted input would drop its case from the glob: the orphaned output says so."""
    mod = _module("test_lang_ir_golden")
    assert {p.name[: -len(".ir.txt")] for p in mod.DIR.glob("*.ir.txt")} == set(mod.CASES)
    fmt = _module("test_lang_fmt_lint")
    assert len(fmt.FMT_CASES) >= 3
    assert {p.name[: -len(".out.lab")] for p in (fmt.FIX / "fmt").glob("*.out.lab")} == set(fmt.FMT_CASES)


def test_fmt_and_lint_goldens(tmp_path, monkeypatch):
    mod = _module("test_lang_fmt_lint")
    monkeypatch.setattr(mod, "FIX", shutil.copytree(mod.FIX, tmp_path / "lang"))
    name = mod.FMT_CASES[0]
    assert not _fails(mod.test_fmt_golden, name) and not _fails(mod.test_lint_golden)
    out = mod.FIX / "fmt" / f"{name}.out.lab"
    _corrupt(out)
    assert _fails(mod.test_fmt_golden, name)
    out.unlink()
    assert _fails(mod.test_fmt_golden, name)
    expected = mod.FIX / "lint" / "rules.expected"
    expected.write_text("\n".join(expected.read_text().split()[1:]) + "\n")  # one finding less
    assert _fails(mod.test_lint_golden)
    expected.unlink()
    assert _fails(mod.test_lint_golden)


def test_malformed_table(tmp_path, monkeypatch):
    mod = _module("test_lang_diagnostics")
    table = tmp_path / "malformed.txt"
    table.write_text(mod.TABLE.read_text())
    monkeypatch.setattr(mod, "TABLE", table)
    name, text, expected = mod._cases()[0]
    assert not _fails(mod.test_malformed_input, name, text, expected)
    lines = table.read_text().splitlines()
    first_expect = lines.index("--- expect") + 1
    lines[first_expect] = lines[first_expect].replace("case.lab:", "case.lab:9", 1)
    table.write_text("\n".join(lines) + "\n")
    assert _fails(mod.test_malformed_input, *mod._cases()[0])
    table.unlink()
    assert _fails(mod._cases)


def test_backend_golden(tmp_path, monkeypatch):
    mod = _module("test_backends_library")
    monkeypatch.setattr(mod, "GOLDEN", shutil.copytree(mod.GOLDEN, tmp_path / "golden"))
    gesture, robot = mod.CASES[0]
    assert not _fails(mod.test_golden, gesture, robot)
    path = mod.GOLDEN / f"{gesture}.{robot}.json"
    path.write_text(path.read_text().replace('"ROB-', '"ROB-X', 1) if '"ROB-' in path.read_text()
                    else path.read_text().replace('"duration": ', '"duration": 1', 1))
    assert _fails(mod.test_golden, gesture, robot)
    path.unlink()
    assert _fails(mod.test_golden, gesture, robot)


def test_compiled_library_snapshot(tmp_path, monkeypatch):
    """On four small gestures (the whole library is the suite's own test): the snapshot
    restricted to them passes, and still passes with one sample one ulp off (another CPU's
    rounding); one sample changed by 1e-7 rad (a tenth of what the compiler must keep), or
    the file missing, fails."""
    from laban.backends.compile import compile_score
    from laban.backends.robots import get_robot
    from laban.compiler.pipeline import load_score

    mod = _module("test_backends_library")
    tool = mod._snapshot_tool()
    robot = mod.SNAPSHOT_ROBOTS[-1]
    ref = np.load(mod.SNAPSHOT / f"{robot}.npz")
    names = sorted({k.split("/")[0] for k in ref.files})[:4]
    scores = [load_score(n) for n in names]
    r = get_robot(robot)
    trajs = [compile_score(s, r) for s in scores]
    sub = {k: ref[k] for k in ref.files if k.split("/")[0] in names}
    assert len(sub) == 4 * len(tool.FIELDS), sorted(sub)
    snap = tmp_path / "compiled"
    snap.mkdir()
    monkeypatch.setattr(mod, "SNAPSHOT", snap)
    np.savez(snap / f"{robot}.npz", **sub)
    run = (mod.test_compiled_library_is_the_snapshot, robot, lambda _robot: trajs, scores)
    assert not _fails(*run)
    key = next(k for k in sorted(sub) if k.endswith("/positions"))
    bad = dict(sub)
    bad[key] = sub[key].copy()
    mid = len(bad[key].flat) // 2
    bad[key].flat[mid] = np.nextafter(bad[key].flat[mid], np.inf)
    np.savez(snap / f"{robot}.npz", **bad)
    assert not _fails(*run)
    bad[key].flat[mid] = sub[key].flat[mid] + 1e-7
    np.savez(snap / f"{robot}.npz", **bad)
    assert _fails(*run)
    (snap / f"{robot}.npz").unlink()
    assert _fails(*run)


def test_notation_golden(tmp_path, monkeypatch):
    mod = _module("test_notation_notate")
    if not mod.CAPTURES:
        pytest.skip("../shared/reference kinect captures not present")
    golden = mod.GOLDEN[0]
    copy = tmp_path / golden.name
    copy.write_text(golden.read_text())
    assert not _fails(mod.test_golden_notation_of_shared_capture, copy)
    _corrupt(copy)
    assert _fails(mod.test_golden_notation_of_shared_capture, copy)
    copy.unlink()
    assert _fails(mod.test_golden_notation_of_shared_capture, copy)
