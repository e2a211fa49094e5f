"""The model's own collision meshes, as a second opinion on a key pose that collides.

The verifier (and the compiler, through the one contact model) sees each link as ONE
convex hull of all its collision meshes (``simmodel.py``). A link made of several meshes
(TIAGo's ``torso_lift_link``: four pieces around the shoulder mounts) gets a hull that
fills the space between them, and an arm raised into that space "collides" 130 mm deep
while the meshes themselves are 130 mm apart. Before a failure is blamed on the robot's
body (``reasons.py``, ``body``), :func:`mesh_depth` asks the meshes as the URDF gives them
(coal's BVH models through pinocchio: concave, every triangle), so a contact that exists
only on laban's hulls is called laban's.

pinocchio and coal load lazily; a model whose meshes cannot be read gives None (no
second opinion: the hull's verdict stands).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from laban.backends.robots import Robot

__all__ = ["mesh_depth", "MeshModel"]


class MeshModel:
    """pinocchio's model and collision geometry of one robot, with its meshes."""

    def __init__(self, robot: Robot):
        import pinocchio as pin

        from laban.backends.robots.description import example_robot_data_dir

        from laban.backends.robots.packages import search_dirs

        roots = [str(robot.urdf_path.parent), *search_dirs(robot.urdf_path)]
        try:
            erd = example_robot_data_dir()
            roots += [str(erd.parent.parent), str(erd.parent), str(erd)]
        except Exception:
            pass
        self.pin = pin
        self.model = pin.buildModelFromUrdf(str(robot.urdf_path))
        self.geom = pin.buildGeomFromUrdf(self.model, str(robot.urdf_path), pin.GeometryType.COLLISION,
                                          package_dirs=roots)
        self.data, self.gdata = self.model.createData(), self.geom.createData()
        self._link_of = {k: self.model.frames[o.parentFrame].name for k, o in enumerate(self.geom.geometryObjects)}

    def geoms_of(self, body: str) -> list[int]:
        """The geometry objects of ``body``: its link's and those of links fixed to it
        (the simulation merges a fixed child into its parent)."""
        out = []
        for k, link in self._link_of.items():
            f = self.model.getFrameId(link)
            while True:
                name = self.model.frames[f].name
                if name == body:
                    out.append(k)
                    break
                frame = self.model.frames[f]
                if frame.type == self.pin.FrameType.JOINT or f == 0 or frame.parentFrame == f:
                    break  # a moving joint between them: another body
                f = frame.parentFrame
        return out

    def configuration(self, values: dict[str, float]) -> np.ndarray:
        q = self.pin.neutral(self.model)
        for j, v in values.items():
            if self.model.existJointName(j):
                jm = self.model.joints[self.model.getJointId(j)]
                if jm.nq == 1:
                    q[jm.idx_q] = v
                elif jm.nq == 2:  # continuous: (cos, sin)
                    q[jm.idx_q:jm.idx_q + 2] = [np.cos(v), np.sin(v)]
        return q

    def depth(self, values: dict[str, float], pair: Sequence[str]) -> float | None:
        """The deepest penetration [m] between the two bodies' meshes in the configuration
        ``values`` ({joint: value}); minus their distance when they do not touch; None when
        a body has no mesh here."""
        import coal

        a, b = self.geoms_of(pair[0]), self.geoms_of(pair[1])
        if not a or not b:
            return None
        self.pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata, self.configuration(values))
        objs, place = self.geom.geometryObjects, self.gdata.oMg
        best = -np.inf
        req = coal.CollisionRequest()
        req.enable_contact = True
        req.num_max_contacts = 64
        for i in a:
            for k in b:
                res = coal.CollisionResult()
                coal.collide(objs[i].geometry, place[i], objs[k].geometry, place[k], req, res)
                if res.isCollision():
                    best = max(best, max(abs(c.penetration_depth) for c in res.getContacts()))
                else:
                    dres = coal.DistanceResult()
                    best = max(best, -coal.distance(objs[i].geometry, place[i], objs[k].geometry, place[k],
                                                    coal.DistanceRequest(), dres))
        return float(best)


_MODELS: dict[int, tuple[Robot, Any]] = {}


def mesh_depth(robot: Robot, values: dict[str, float], pair: Sequence[str]) -> float | None:
    """:meth:`MeshModel.depth` on the cached mesh model of ``robot``; None when its
    meshes cannot be loaded (the URDF's package paths unresolved, no meshes)."""
    hit = _MODELS.get(id(robot))
    if hit is None or hit[0] is not robot:
        try:
            model = MeshModel(robot)
        except Exception:  # an unreadable mesh, a package path we cannot resolve: no second opinion
            model = None
        hit = (robot, model)
        _MODELS[id(robot)] = hit
    return None if hit[1] is None else hit[1].depth(values, pair)
