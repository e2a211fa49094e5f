"""`laban robots` and `laban compile` (in-process, plus one fresh process)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from laban.cli import main

ROOT = Path(__file__).resolve().parents[1]
WAVE = ROOT / "tests" / "fixtures" / "backends" / "golden" / "wave.lab"


def test_robots(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    for name in ("pepper", "nao", "gesturebot", "romeo", "talos", "icub", "g1"):
        assert name in out
    assert main(["robots", "pepper"]) == 0
    assert "17" in capsys.readouterr().out
    assert main(["robots", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {d["name"]: d["dof"] for d in data}["nao"] == 25


def test_robots_unknown(capsys):
    assert main(["robots", "marvin"]) == 2
    assert "bundled robots" in capsys.readouterr().err


def test_compile_file_json_to_output(tmp_path, capsys):
    out = tmp_path / "wave.json"
    assert main(["compile", str(WAVE), "--robot", "pepper", "-o", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["robot"] == "pepper" and d["gesture"] == "wave"
    err = capsys.readouterr().err
    assert "fidelity" in err  # the summary goes to stderr when -o is given


@pytest.mark.parametrize("fmt", ["csv", "naoqi"])
def test_compile_formats(fmt, capsys):
    assert main(["compile", str(WAVE), "-r", "nao", "--format", fmt, "--rate", "25", "-q"]) == 0
    out = capsys.readouterr().out
    if fmt == "csv":
        assert out.splitlines()[0].startswith("time,HeadYaw")
    else:
        assert set(json.loads(out)) >= {"names", "angleLists", "timeLists"}


def test_compile_library_gesture_by_name(capsys):
    assert main(["compile", "hello4", "--robot", "nao", "--summary", "-q"]) == 0
    out = capsys.readouterr().out
    assert "hello4 on nao" in out and "fidelity" in out


def test_compile_user_robot_path(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("LABAN_CACHE_DIR", str(tmp_path))
    toml = ROOT / "tests" / "fixtures" / "backends" / "yawbot" / "robot.toml"
    assert main(["compile", str(WAVE), "--robot", str(toml), "--summary"]) == 0
    cap = capsys.readouterr()
    assert "wave on yawbot" in cap.out
    assert "ROB-N001" in cap.err and "wave.lab:" in cap.err  # diagnostics point at the score


@pytest.mark.parametrize("argv,code", [
    (["compile", str(WAVE), "--robot", "robbie"], 2),
    (["compile", "no_such_gesture_xyz"], 2),
    (["compile", str(WAVE), "--rate", "0"], 2),
    (["compile", str(WAVE), "--format", "xml"], 2),
])
def test_compile_errors(argv, code, capsys):
    try:
        rc = main(argv)
    except SystemExit as e:  # argparse usage errors
        rc = e.code
    assert rc == code
    assert "Traceback" not in capsys.readouterr().err


def test_compile_syntax_error_points_at_source(tmp_path, capsys):
    bad = tmp_path / "bad.lab"
    bad.write_text("score x {\n  pose 500 { left_arm: sideways }\n}\n")
    assert main(["compile", str(bad)]) == 2
    assert "bad.lab:2" in capsys.readouterr().err


def test_fresh_process_compile():
    r = subprocess.run([sys.executable, "-m", "laban.cli", "compile", "hello4", "--robot", "pepper", "--summary", "-q"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "hello4 on pepper" in r.stdout
