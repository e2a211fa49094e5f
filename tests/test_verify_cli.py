"""`laban verify` and `laban render-motion` end to end (real MuJoCo, offscreen EGL)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from laban.cli import main

LAB = """score reach {
  timing ms
  start { left_arm: place low, right_arm: place low }
  pose 800 { left_arm: forward middle }
  pose 800 { left_arm: left middle, right_arm: forward low }
}
"""


def _laban(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run([sys.executable, "-m", "laban.cli", *args], capture_output=True, text=True, env=e, timeout=120)


def test_verify_file_json(tmp_path, capsys):
    f = tmp_path / "reach.lab"
    f.write_text(LAB)
    rc = main(["verify", str(f), "--robot", "pepper", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["passed"] is True
    assert out["robot"] == "pepper" and out["gesture"] == "reach"
    assert out["legibility"]["match_rate"] == 1.0


def test_verify_text_line_and_exit_code(tmp_path, capsys):
    f = tmp_path / "reach.lab"
    f.write_text(LAB)
    assert main(["verify", str(f), "-r", "gesturebot"]) == 0
    out = capsys.readouterr().out
    assert "reach on gesturebot: passed" in out and "real time" in out


def test_failed_check_exits_1_with_a_located_diagnostic(tmp_path, capsys):
    from laban.backends.verify.checks import Tolerances
    from laban.backends.verify import verify_gesture

    f = tmp_path / "reach.lab"
    f.write_text(LAB)
    rep = verify_gesture(str(f), "pepper", tolerances=Tolerances(tracking_rms_deg=1e-4))
    assert not rep.passed
    d = next(d for d in rep.diagnostics if d.code == "VER-E101")
    assert d.span.file == str(f) and d.span.line in (4, 5)


def test_usage_errors_exit_2(capsys):
    assert main(["verify"]) == 2
    assert main(["verify", "hello", "--all"]) == 2
    assert main(["verify", "--all", "--robot", "pepper", "--all-robots"]) == 2
    assert main(["verify", "no_such_gesture_xyz"]) == 2
    err = capsys.readouterr().err
    assert "VER-E003" in err and "Traceback" not in err


def test_verify_all_summary_table(monkeypatch, capsys):
    from laban.stdlib_gestures import library

    lib = library()
    few = ["hello", lib.names()[0]]
    monkeypatch.setattr(type(lib), "names", lambda self: few)
    rc = main(["verify", "--all", "--robot", "gesturebot"])
    out = capsys.readouterr().out
    assert rc in (0, 1)
    assert out.splitlines()[0].split()[:3] == ["gesture", "robot", "result"]
    assert "2 runs:" in out and "hello" in out and few[1] in out


def test_render_png_gif_and_mp4(tmp_path):
    png = tmp_path / "hello.png"
    r = _laban("render-motion", "hello", "--robot", "pepper", "-o", str(png), "--time", "1.9", "--size", "160x120")
    assert r.returncode == 0, r.stderr
    import imageio.v3 as iio

    img = iio.imread(png)
    assert img.shape[1] == 160 and img.shape[0] > 120  # picture + caption band
    pic = img[:120].astype(float)
    assert pic.std() > 5 and pic.mean() > 3  # not black: the robot is drawn
    blue = (pic[..., 2] > pic[..., 0] + 40).sum()  # the left arm (blue) is in view
    assert blue > 20
    gif = tmp_path / "hello.gif"
    r = _laban("render-motion", "hello", "-o", str(gif), "--size", "96x72", "--fps", "5")
    assert r.returncode == 0, r.stderr
    frames = iio.imread(gif, index=None)
    assert frames.shape[0] >= 20 and not np.array_equal(frames[0], frames[len(frames) // 3])
    mp4 = tmp_path / "hello.mp4"
    r = _laban("render-motion", "hello", "-o", str(mp4), "--size", "96x72", "--fps", "5")
    assert r.returncode == 0, r.stderr
    assert mp4.stat().st_size > 1000


def test_render_without_gl_says_so_in_one_line(tmp_path):
    r = _laban("render-motion", "hello", "-o", str(tmp_path / "x.png"), env={"MUJOCO_GL": "osmesa"})
    assert r.returncode == 1
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("VER-E201") and "apt-get install" in lines[0]
    assert "Traceback" not in r.stderr


def test_render_after_mujoco_chose_glfw_says_so(tmp_path):
    """A program that imported mujoco before laban chose EGL has GLFW, which cannot render
    without a display: one located error, not MuJoCo aborting the process."""
    code = ("import os, sys; [os.environ.pop(k, None) for k in ('MUJOCO_GL', 'PYOPENGL_PLATFORM', 'DISPLAY')]; "
            "import mujoco; from laban.cli import main; "
            f"sys.exit(main(['render-motion', 'hello', '-o', {str(tmp_path / 'x.png')!r}]))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1, r.stderr
    assert "VER-E201" in r.stderr and "MUJOCO_GL=egl" in r.stderr and "Traceback" not in r.stderr


def test_render_bad_suffix(tmp_path, capsys):
    assert main(["render-motion", "hello", "-o", str(tmp_path / "x.bmp")]) == 2
    assert "VER-E202" in capsys.readouterr().err


def test_command_module_imports_nothing_heavy():
    code = ("import sys, laban.backends.verify.commands, laban.backends.verify; "
            "print([m for m in ('numpy', 'mujoco', 'placo', 'pinocchio') if m in sys.modules])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == "[]", r.stdout + r.stderr
