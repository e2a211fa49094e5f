"""Self-collision checks on the model's primitive collision shapes (pinocchio + coal).

Only models that carry collision geometry are checked (laban's own Pepper, NAO and
gestureBot; the example-robot-data models have none once their meshes are stripped).
Pairs that always touch are disabled the way an SRDF would: links joined through at most
two joints, and pairs already in contact at the rest posture.

Used twice: the seed-table builder prefers collision-free solutions, and the compiler
warns (ROB-W005) about a key pose that still collides (for example two forearms crossed
in front of the chest).
"""

from __future__ import annotations

import threading

import numpy as np
import pinocchio as pin

from laban.backends.robots.description import Robot

__all__ = ["SelfCollision", "self_collision_for"]


class SelfCollision:
    def __init__(self, robot: Robot, joint_names: list[str]):
        xml = robot.urdf_text()
        self.active = "<collision" in xml
        if not self.active:  # no shapes (meshes stripped): nothing to check, skip the parse
            return
        self.model = pin.buildModelFromXML(xml)
        self.geom = pin.buildGeomFromUrdfString(self.model, xml, pin.GeometryType.COLLISION)
        self.active = self.geom.ngeoms > 1
        self._qidx = np.array([self.model.joints[self.model.getJointId(j)].idx_q for j in joint_names])
        if not self.active:
            return
        self.geom.addAllCollisionPairs()
        self.data = self.model.createData()
        self.gdata = pin.GeometryData(self.geom)
        q = pin.neutral(self.model)
        for j, v in robot.rest.items():
            jid = self.model.getJointId(j)
            if jid < self.model.njoints:
                q[self.model.joints[jid].idx_q] = v
        pin.computeCollisions(self.model, self.data, self.geom, self.gdata, q, False)
        keep = []
        for k, p in enumerate(self.geom.collisionPairs):
            if self.gdata.collisionResults[k].isCollision() or self._near(p.first, p.second):
                continue
            keep.append(pin.CollisionPair(p.first, p.second))
        self.geom.removeAllCollisionPairs()
        for p in keep:
            self.geom.addCollisionPair(p)
        self.gdata = pin.GeometryData(self.geom)
        self.active = len(keep) > 0

    def _near(self, a: int, b: int) -> bool:
        """Shapes on the same joint, on joints up to three apart along one chain (an elbow
        made of two coincident joints, a wrist on a bent elbow: always touching with
        primitive shapes), or on sibling joints of the same parent (two shoulders)."""
        ja = self.geom.geometryObjects[a].parentJoint
        jb = self.geom.geometryObjects[b].parentJoint
        par = self.model.parents

        def up(j: int, n: int) -> set[int]:
            out = {j}
            for _ in range(n):
                j = par[j] if j > 0 else 0
                out.add(j)
            return out

        if jb in up(ja, 3) or ja in up(jb, 3):
            return True
        return par[ja] == par[jb] and par[ja] != 0

    def _q(self, q_kin: np.ndarray) -> np.ndarray:
        q = pin.neutral(self.model)
        q[self._qidx] = q_kin
        return q

    def collides(self, q_kin: np.ndarray) -> bool:
        """Any enabled pair in contact at this configuration (joints in Kinematics order)."""
        if not self.active:
            return False
        return bool(pin.computeCollisions(self.model, self.data, self.geom, self.gdata, self._q(q_kin), True))

    def pairs(self, q_kin: np.ndarray) -> list[tuple[str, str]]:
        """Link names of every colliding pair (for the diagnostic)."""
        if not self.active:
            return []
        pin.computeCollisions(self.model, self.data, self.geom, self.gdata, self._q(q_kin), False)
        out = []
        for k, p in enumerate(self.geom.collisionPairs):
            if self.gdata.collisionResults[k].isCollision():
                a = self.geom.geometryObjects[p.first].name.rsplit("_", 1)[0]
                b = self.geom.geometryObjects[p.second].name.rsplit("_", 1)[0]
                if (a, b) not in out:
                    out.append((a, b))
        return out


_CACHE: dict[tuple[int, int], tuple[Robot, SelfCollision]] = {}


def self_collision_for(robot: Robot, joint_names: list[str]) -> SelfCollision:
    """Cached per robot and thread (pinocchio's data objects are scratch space)."""
    key = (id(robot), threading.get_ident())
    hit = _CACHE.get(key)
    if hit is None or hit[0] is not robot:
        hit = (robot, SelfCollision(robot, joint_names))
        _CACHE[key] = hit
    return hit[1]
