"""laban plot: compiled joint trajectories against time, key poses marked."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from laban.cli import main

FIX = Path(__file__).parent / "fixtures" / "notation"
NS = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def traj():
    from laban.backends.compile import compile_gesture

    return compile_gesture(FIX / "held.lab", "pepper")


def test_svg_has_a_line_per_plotted_joint_and_key_pose_marks(traj):
    from laban.backends.robots import get_robot
    from laban.lang.notation.plot import trajectory_to_svg

    groups = dict(get_robot("pepper").groups)
    root = ET.fromstring(trajectory_to_svg(traj, groups))
    lines = root.findall(f".//{NS}polyline")
    assert len(lines) == sum(len(v) for v in groups.values()) + len(
        [j for i, j in enumerate(traj.joints)
         if all(j not in v for v in groups.values())
         and max(r[i] for r in traj.positions) - min(r[i] for r in traj.positions) > 1e-4])
    texts = [t.text or "" for t in root.iter(f"{NS}text")]
    assert {f"K{k}" for k in range(1, len(traj.keyframes) + 1)} <= set(texts)
    assert any("right_arm: right middle" in t for t in texts)


def test_cli_plot(tmp_path, capsys):
    out = tmp_path / "j.png"
    assert main(["plot", str(FIX / "held.lab"), "--robot", "pepper", "-o", str(out)]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert main(["plot", str(FIX / "held.lab"), "-o", str(tmp_path / "j.gif")]) == 2
    assert main(["plot", str(FIX / "held.lab"), "--robot", "no_such_robot", "-o", str(out)]) == 2
