"""ROS 2 outputs: a rosbag2 (MCAP) read back with rosbags, and rosbridge JSON; every
point equals the compiled trajectory."""

from __future__ import annotations

import json

import numpy as np
import pytest

import rosbags  # noqa: F401  # the dev extra: a hard dependency of the suite
from rosbags.rosbag2 import Reader  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from laban.backends import ros  # noqa: E402
from laban.backends.compile import compile_gesture  # noqa: E402
from laban.cli import main  # noqa: E402

SCORE = """score wave {
  timing ms
  start { right_arm: place low, right_forearm: place low }
  pose 400 { right_arm: right middle, right_forearm: right high }
  pose 400 { head: left middle, right_arm: right_forward middle }
}
"""


@pytest.fixture(scope="module")
def traj():
    return compile_gesture(SCORE, "pepper")


def _ns(d) -> int:
    return d.sec * 1_000_000_000 + d.nanosec


def test_rosbag2_reads_back_equal_to_the_compiled_trajectory(traj, tmp_path):
    out = ros.write_rosbag2(traj, tmp_path / "bag", topic="/arm_controller/joint_trajectory", start_delay=0.5,
                            timestamp_ns=1_700_000_000_000_000_000)
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(out) as reader:
        assert [(c.topic, c.msgtype) for c in reader.connections] == [("/arm_controller/joint_trajectory", ros.MSGTYPE)]
        assert reader.message_count == 1 and (out / "bag.mcap").exists()
        (conn, stamp, raw), = list(reader.messages())
    assert stamp == 1_700_000_000_000_000_000
    msg = store.deserialize_cdr(raw, conn.msgtype)
    assert list(msg.joint_names) == traj.joints and len(msg.points) == len(traj.times) > 10
    assert _ns(msg.header.stamp) == 0
    for p, t, pos, vel in zip(msg.points, traj.times, traj.positions, traj.velocities):
        assert np.array_equal(p.positions, np.asarray(pos)) and np.array_equal(p.velocities, np.asarray(vel))
        assert _ns(p.time_from_start) == round((t + 0.5) * 1e9)
    assert [_ns(p.time_from_start) for p in msg.points] == sorted({_ns(p.time_from_start) for p in msg.points})


def test_joint_trajectory_json_is_the_same_message(traj):
    op = json.loads(ros.to_rosbridge_json(traj))
    assert op["op"] == "publish" and op["topic"] == ros.DEFAULT_TOPIC
    msg = op["msg"]
    assert msg["joint_names"] == traj.joints and msg["header"]["stamp"] == {"sec": 0, "nanosec": 0}
    assert [p["positions"] for p in msg["points"]] == traj.positions
    assert [p["velocities"] for p in msg["points"]] == traj.velocities
    assert [p["time_from_start"] for p in msg["points"]] == [ros.duration_msg(t) for t in traj.times]
    assert ros.duration_msg(1.25) == {"sec": 1, "nanosec": 250_000_000}


def test_cli(tmp_path, capsys):
    src = tmp_path / "wave.lab"
    src.write_text(SCORE)
    bag = tmp_path / "wave_bag"
    assert main(["compile", str(src), "--robot", "pepper", "--format", "rosbag2", "-o", str(bag), "-q"]) == 0
    assert (bag / "metadata.yaml").exists() and "storage_identifier: mcap" in (bag / "metadata.yaml").read_text()
    assert main(["compile", str(src), "--robot", "pepper", "--format", "rosbag2", "-o", str(bag), "-q"]) == 2
    assert "LAB-E023" in capsys.readouterr().err  # never over an existing directory
    assert main(["compile", str(src), "--robot", "pepper", "--format", "rosbag2", "-q"]) == 2
    assert "ROB-E020" in capsys.readouterr().err
    assert main(["compile", str(src), "--robot", "pepper", "-f", "joint-trajectory-json", "--topic", "/x/y", "-q"]) == 0
    assert json.loads(capsys.readouterr().out)["topic"] == "/x/y"
    assert main(["compile", str(src), "--robot", "pepper", "-f", "joint-trajectory-json", "--topic", "no topic", "-q"]) == 2
    assert "ROB-E021" in capsys.readouterr().err
