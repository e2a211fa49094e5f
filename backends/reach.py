"""Reach queries on a robot's seed table: how close each discrete direction can be
reached (the *floor*, degrees of error of the best IK solution), and the nearest
reachable direction. Used by the ``nearest_reachable`` rewrite rule, the key-pose
targets (a held forearm kept reachable) and the fidelity report."""

from __future__ import annotations

import numpy as np

from laban.backends.kinematics import Kinematics
from laban.backends.robots import Robot
from laban.backends.seeds import DIR_INDEX, DIRECTIONS, VECTORS, SeedTable, nearest_index
from laban.compiler.ir import group_of_column
from laban.lang.directions import Direction, geodesic_angle

__all__ = ["Reach", "reach_for"]

UPPER_ARMS = ("right_arm", "left_arm")


class Reach:
    """Reach floors of one robot (its seed table), per column and direction."""

    def __init__(self, robot: Robot, table: SeedTable, kin: Kinematics):
        self.robot, self.table, self.kin = robot, table, kin
        self.thr = robot.reach_threshold_deg
        kin.set_q(kin.rest)
        self.rest_upper = {c: nearest_index(kin.segment_vector(c)) for c in UPPER_ARMS if c in kin.segments}
        self._nearest: dict[tuple, tuple[Direction, float, float]] = {}  # (a function of the table alone)

    def floors(self, col: str, upper: int | None) -> np.ndarray | None:
        """The floor [deg] of every direction for column ``col`` (a forearm's: with its
        upper arm pointing at direction index ``upper``, default where it rests)."""
        if col == "head":
            return self.table.head.floor if self.table.head else None
        if col in UPPER_ARMS:
            return self.table.arms[col].upper_floor
        arm = self.table.arms[group_of_column(col)]
        if arm.pair_err is None:
            return None
        u = upper if upper is not None else self.rest_upper[group_of_column(col)]
        return arm.pair_err[u, :, 1]

    def floor(self, col: str, d_index: int, upper: int | None = None) -> float | None:
        f = self.floors(col, upper)
        return None if f is None else float(f[d_index])

    def nearest(self, col: str, d: Direction, upper: Direction | None) -> tuple[Direction, float, float]:
        """(the reachable direction nearest ``d``, floor of ``d``, floor of it)."""
        key = (col, d, upper)
        hit = self._nearest.get(key)
        if hit is None:
            hit = self._nearest[key] = self._find_nearest(col, d, upper)  # at most 27 x 27 per column
        return hit

    def _find_nearest(self, col: str, d: Direction, upper: Direction | None) -> tuple[Direction, float, float]:
        u = DIR_INDEX[upper] if upper is not None else None
        f = self.floors(col, u)
        if f is None:
            return d, 0.0, 0.0
        i = DIR_INDEX[d]
        if f[i] <= self.thr:
            return d, float(f[i]), float(f[i])
        ok = [j for j in range(len(DIRECTIONS)) if f[j] <= self.thr]
        if not ok:
            return d, float(f[i]), float(f[i])
        j = min(ok, key=lambda j: (round(geodesic_angle(VECTORS[i], VECTORS[j]), 6), f[j]))
        return DIRECTIONS[j], float(f[i]), float(f[j])


_CACHE: dict[tuple[int, int, int], tuple[Robot, SeedTable, Kinematics, Reach]] = {}


def reach_for(robot: Robot, table: SeedTable, kin: Kinematics) -> Reach:
    """The :class:`Reach` of these objects, made once: it reads only the robot, its seed
    table and its model's rest pose, which do not change (every compile used to make its
    own, and with it a forward kinematics pass at the rest pose)."""
    key = (id(robot), id(table), id(kin))
    hit = _CACHE.get(key)
    if hit is None or hit[0] is not robot or hit[1] is not table or hit[2] is not kin:
        hit = (robot, table, kin, Reach(robot, table, kin))
        _CACHE[key] = hit  # holding the objects keeps their ids unique
    return hit[3]
