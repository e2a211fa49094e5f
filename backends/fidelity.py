"""The fidelity report of a compiled gesture: per symbol, how far the key pose's segment
is from the direction the score asked for, against the robot's reach floor."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from laban.backends.reach import Reach
from laban.backends.rewrite import SymbolRecord
from laban.backends.robots import Robot
from laban.backends.seeds import angle_deg, nearest_index
from laban.backends.solve import SolvedPose
from laban.compiler import ir
from laban.lang.directions import Direction

__all__ = ["fidelity_report", "WITHIN_FLOOR_DEG", "STATUSES"]

WITHIN_FLOOR_DEG = 1.0  # [deg] a symbol within this of its reach floor counts as "within floor"
STATUSES = ("ok", "hold", "dropped", "unreachable", "blocked")
_REWRITTEN_UNREACHABLE = ("ROB-N002", "ROB-N003")  # head axes the robot does not have


def _achieved(robot: Robot, reach: Reach, rec: SymbolRecord, pose: SolvedPose | None, entry: dict) -> None:
    """Fill ``entry``'s error, floor and status from the key pose the symbol arrives at."""
    s, col = rec.symbol, rec.column
    if rec.performed_by is not None:  # one_arm: measured on the arm that performs it
        entry["performed_by"] = rec.performed_by
        col = rec.performed_by
    if not s.value.is_defined:
        entry["status"] = "hold"
    elif rec.value is None:
        entry["status"] = "dropped"
        if pose is not None and col.endswith("forearm"):  # the forearm follows the upper arm
            up = col.replace("forearm", "arm")
            if up in pose.achieved:
                entry["error_deg"] = round(angle_deg(pose.achieved[up], s.value.vector()), 3)
    elif pose is not None and col in pose.achieved:
        want = pose.intended.get(col)
        if want is None:
            asked = rec.value if rec.performed_by is not None and isinstance(rec.value, Direction) else s.value
            want = np.asarray(asked.vector(), float)
        err = angle_deg(pose.achieved[col], want)
        upper = None
        if col.endswith("forearm"):
            up = col.replace("forearm", "arm")
            upper = nearest_index(pose.targets[up]) if up in pose.targets else None
        floor = reach.floor(col, nearest_index(want), upper)
        entry["error_deg"] = round(err, 3)
        entry["floor_deg"] = None if floor is None else round(floor, 3)
        if floor is not None and floor > robot.reach_threshold_deg:
            entry["status"] = "unreachable"
        elif rec.code in _REWRITTEN_UNREACHABLE:
            entry["status"] = "unreachable"
        elif col in pose.tilted:  # reachable alone, not without the body in the way (ROB-W008)
            entry["status"] = "blocked"
            entry["tilt_deg"] = round(pose.tilted[col], 2)


def _summary(per: list[dict]) -> dict:
    ok = [e for e in per if e["status"] == "ok" and e["error_deg"] is not None]
    errs = [e["error_deg"] for e in ok]
    within = sum(1 for e in ok if e["floor_deg"] is None or e["error_deg"] <= e["floor_deg"] + WITHIN_FLOOR_DEG)
    moved = sum(1 for e in per if e.get("performed_by"))
    return {
        "mean_deg": round(float(np.mean(errs)), 3) if errs else 0.0,
        "max_deg": round(float(np.max(errs)), 3) if errs else 0.0,
        "reachable": len(ok),
        "within_floor": within,
        "unreachable": sum(1 for e in per if e["status"] == "unreachable"),
        "blocked": sum(1 for e in per if e["status"] == "blocked"),
        "dropped": sum(1 for e in per if e["status"] == "dropped"),
        "per_symbol": per,
        **({"moved": moved} if moved else {}),  # one_arm: performed by the other arm
    }


def fidelity_report(robot: Robot, reach: Reach, records: dict[tuple[str, int], SymbolRecord], score: ir.Score,
                    poses: list[SolvedPose], warp: Callable[[float], float]) -> dict[str, Any]:
    """Per direction symbol of the original score (in time order): what was performed,
    its error [deg] at the key pose it arrives at, its reach floor and status; and the
    summary counts."""
    by_time = {round(p.time, 9): p for p in poses}
    per = []
    tm = score.timing
    ends = sorted(((tm.to_seconds(rec.symbol.end), key), rec) for key, rec in records.items()
                  if isinstance(rec.symbol.value, Direction))  # (keys are unique: records never compared)
    for (end, (col, i)), rec in ends:
        s = rec.symbol
        t = round(end, 9)
        entry: dict[str, Any] = {
            "column": col, "direction": str(s.value), "performed": str(rec.value) if rec.value is not None else None,
            "time": round(warp(t), 6),
            "line": s.span.line if s.span else None, "col": s.span.col if s.span else None,
            "error_deg": None, "floor_deg": None, "status": "ok",
        }
        _achieved(robot, reach, rec, by_time.get(t), entry)
        per.append(entry)
    return _summary(per)
