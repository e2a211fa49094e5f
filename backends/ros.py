"""ROS 2 output formats of a compiled trajectory (docs/ros2.md).

* ``joint-trajectory-json``: one ``trajectory_msgs/msg/JointTrajectory`` as JSON, wrapped
  in a rosbridge ``publish`` operation (send it over rosbridge's websocket as it is).
* ``rosbag2``: a rosbag2 directory (MCAP storage) holding that message on one topic, so
  ``ros2 bag play DIR`` hands it to a ros2_control ``joint_trajectory_controller``.
  Written with the ``rosbags`` package (``laban[ros]``): no ROS installation is needed.

Every sample of the trajectory is one point: its positions [rad] and velocities [rad/s]
exactly as compiled (full float64, not the 6 decimals of the JSON format), and
``time_from_start`` = sample time + ``start_delay``. The header stamp is zero, which the
controller reads as "start now". The trajectory passed the compiler's limit check; it is
checked again here against nothing but its own shape, so what is written is what was
compiled.
"""

from __future__ import annotations

import json
import math
import time as _time
from pathlib import Path
from typing import Any

from laban.backends.trajectory import Trajectory
from laban.lang.errors import Diagnostic, LabanError, Severity

__all__ = ["DEFAULT_TOPIC", "MSGTYPE", "ROS_DISTRO", "joint_trajectory_msg", "to_rosbridge_json", "write_rosbag2",
           "duration_msg"]

DEFAULT_TOPIC = "/joint_trajectory_controller/joint_trajectory"
MSGTYPE = "trajectory_msgs/msg/JointTrajectory"
ROS_DISTRO = "jazzy"  # the message definitions (and their type hash) written into the bag
BAG_VERSION = 8  # rosbag2 metadata version of ROS 2 Jazzy


def duration_msg(seconds: float) -> dict[str, int]:
    """``builtin_interfaces/msg/Duration`` of ``seconds`` (>= 0), to the nanosecond."""
    ns = int(round(seconds * 1e9))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _check(traj: Trajectory, start_delay: float) -> None:
    if not (math.isfinite(start_delay) and start_delay >= 0):
        raise LabanError(Diagnostic("ROB-E021", Severity.ERROR, f"--start-delay must be >= 0 s, got {start_delay}"))
    if not traj.times:
        raise LabanError(Diagnostic("ROB-E021", Severity.ERROR, f"{traj.gesture}: the trajectory has no samples"))


def _validate_topic(topic: str) -> str:
    import re

    if not re.fullmatch(r"/?[A-Za-z~][A-Za-z0-9_~{}]*(/[A-Za-z_{}][A-Za-z0-9_{}]*)*", topic or ""):
        raise LabanError(Diagnostic("ROB-E021", Severity.ERROR, f"{topic!r} is not a ROS topic name",
                                    hint=f"e.g. {DEFAULT_TOPIC}"))
    return topic


def joint_trajectory_msg(traj: Trajectory, *, start_delay: float = 0.0) -> dict[str, Any]:
    """The trajectory as a ``JointTrajectory`` message in ROS 2's JSON shape (field names
    as in the .msg files; ``builtin_interfaces`` times as ``sec``/``nanosec``)."""
    _check(traj, start_delay)
    points = [{"positions": [float(p) for p in pos], "velocities": [float(v) for v in vel],
               "accelerations": [], "effort": [], "time_from_start": duration_msg(t + start_delay)}
              for t, pos, vel in zip(traj.times, traj.positions, traj.velocities)]
    return {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
            "joint_names": list(traj.joints), "points": points}


def to_rosbridge_json(traj: Trajectory, *, topic: str = DEFAULT_TOPIC, start_delay: float = 0.0) -> str:
    """A rosbridge ``publish`` operation carrying the message (one JSON object)."""
    return json.dumps({"op": "publish", "topic": _validate_topic(topic),
                       "msg": joint_trajectory_msg(traj, start_delay=start_delay)})


def write_rosbag2(traj: Trajectory, path: str | Path, *, topic: str = DEFAULT_TOPIC, start_delay: float = 0.0,
                  timestamp_ns: int | None = None) -> Path:
    """Write a rosbag2 directory (MCAP storage) at ``path`` (which must not exist) holding
    the trajectory as one message on ``topic``. ``timestamp_ns``: when the message was
    "recorded" (default: now); ``ros2 bag play`` publishes it at the start of playback."""
    import numpy as np
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    _validate_topic(topic)
    msg = joint_trajectory_msg(traj, start_delay=start_delay)
    path = Path(path)
    if path.exists():
        raise LabanError(Diagnostic("LAB-E023", Severity.ERROR, f"{path} exists; not overwriting it", None,
                                    "a rosbag2 output is a new directory: remove it or choose another -o path"))
    if not path.parent.is_dir():
        raise LabanError(Diagnostic("LAB-E020", Severity.ERROR, f"no such folder: {path.parent}"))
    store = get_typestore(Stores.ROS2_JAZZY)
    Header, Time = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
    Duration = store.types["builtin_interfaces/msg/Duration"]
    Point, JointTrajectory = store.types["trajectory_msgs/msg/JointTrajectoryPoint"], store.types[MSGTYPE]
    empty = np.zeros(0, dtype=np.float64)
    ros_msg = JointTrajectory(
        header=Header(stamp=Time(sec=0, nanosec=0), frame_id=""),
        joint_names=msg["joint_names"],
        points=[Point(positions=np.asarray(p["positions"], dtype=np.float64),
                      velocities=np.asarray(p["velocities"], dtype=np.float64),
                      accelerations=empty, effort=empty, time_from_start=Duration(**p["time_from_start"]))
                for p in msg["points"]])
    stamp = int(timestamp_ns if timestamp_ns is not None else _time.time_ns())
    with Writer(path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(topic, MSGTYPE, typestore=store)
        writer.write(conn, stamp, store.serialize_cdr(ros_msg, MSGTYPE))
    return path
