"""Small builders of Foxglove message parts from plain numbers (MuJoCo's w-first quaternions).

The log's frames: `world` (z up), `deck` (the surface; `world` itself on a still terrain),
`target`, `drone`, `camera` (optical: z forward, x right, y down), `robot` (body: x forward,
y left, z up) and the leg links `<leg>_coxa`, `<leg>_femur`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from foxglove.messages import Color, Point3, Pose, Quaternion, Vector3

WORLD_FRAME = "world"
ROBOT_FRAME = "robot"
IDENTITY_WXYZ = (1.0, 0.0, 0.0, 0.0)


def vector3(xyz: Sequence[float]) -> Vector3:
    return Vector3(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))


def point3(xyz: Sequence[float]) -> Point3:
    return Point3(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))


def quaternion(wxyz: Sequence[float]) -> Quaternion:
    """A Foxglove quaternion (x, y, z, w fields) from MuJoCo's (w, x, y, z) order."""
    return Quaternion(x=float(wxyz[1]), y=float(wxyz[2]), z=float(wxyz[3]), w=float(wxyz[0]))


def yaw_wxyz(yaw_rad: float) -> tuple[float, float, float, float]:
    """The rotation by yaw about z, w first."""
    return (math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2))


def pose(xyz: Sequence[float], wxyz: Sequence[float] = IDENTITY_WXYZ) -> Pose:
    return Pose(position=vector3(xyz), orientation=quaternion(wxyz))


def color(rgba: Sequence[float]) -> Color:
    return Color(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))
