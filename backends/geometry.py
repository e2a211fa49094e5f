"""Vector geometry of directions, shared by the IK, the seed tables, the compiler and the
verifier (numpy 3-vectors in the Laban frame: x forward, y left, z up).

The Direction vocabulary itself (names, unit vectors, the geodesic angle between two
directions) is the front end's: :mod:`laban.lang.directions`.

>>> round(angle_deg([1, 0, 0], [0, 1, 0]), 6)
90.0
>>> [round(float(x), 6) for x in rot_z([1.0, 0.0, 0.0], 90.0)]
[0.0, 1.0, 0.0]
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["cross3", "cross_norm", "angle_deg", "rot_z"]


def cross3(a, b) -> np.ndarray:
    """``np.cross(a, b)`` of two 3-vectors, the same floats (numpy computes each component
    as the same two products and one difference) for a twentieth of its cost."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def cross_norm(a: np.ndarray, b: np.ndarray) -> float:
    """|a x b| for 3-vectors (np.cross costs ~20 us per call)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return math.sqrt((a1 * b2 - a2 * b1) ** 2 + (a2 * b0 - a0 * b2) ** 2 + (a0 * b1 - a1 * b0) ** 2)


def angle_deg(a, b) -> float:
    """Angle [deg] between two 3-vectors (atan2 of |a x b| and a . b: exact near 0 and 180)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return math.degrees(math.atan2(cross_norm(a, b), float(np.dot(a, b))))


def rot_z(v, deg: float) -> np.ndarray:
    """``v`` turned ``deg`` degrees about the vertical (positive: to the left)."""
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])
