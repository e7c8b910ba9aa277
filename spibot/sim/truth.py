"""Ground truth of the retrieval world: for reports, success and the camera model, never for
the controllers.

`Truth` is the per-tick record (robot and case poses, lift, contact, wire, drone);
`PerceptionTruth` is what the simulated camera would see; `surface_z_below` is the height of
the (possibly moving) surface under a point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from spibot.core.angles import wrap_angle
from spibot.world.deck_motion import rotation_matrix
from spibot.world.perception_model import PerceptionTruth, PlanarPose

if TYPE_CHECKING:
    from spibot.sim.contacts import WorldContacts
    from spibot.sim.winch import SimWinch
    from spibot.world.deck_motion import DeckMotion
    from spibot.world.terrain import Heightfield
    from spibot.world.wind import DroneStationKeeping


@dataclass
class Truth:
    t: float
    robot_xy: tuple[float, float]
    robot_yaw: float
    robot_in_target: tuple[float, float, float]  # x, y, yaw of the robot in the target frame
    robot_tilt_rad: float
    target_xyz: tuple[float, float, float]
    target_lift_m: float  # case bottom above the surface under it
    target_touching_robot: bool
    tether_tension_n: float
    paid_out_m: float
    drone_xyz: tuple[float, float, float]


def surface_z_below(
    terrain: Heightfield, deck: DeckMotion | None, x: float, y: float, t: float
) -> float:
    """Height of the surface under (x, y) at t: the terrain, carried by the deck if it moves."""
    if deck is None:
        return float(terrain.height_at(x, y))
    pos, rpy = deck.pose(t)
    rot = rotation_matrix(rpy)
    local = rot.T @ (np.array([x, y, 0.0]) - pos)
    surface_local = np.array([local[0], local[1], float(terrain.height_at(local[0], local[1]))])
    return float((pos + rot @ surface_local)[2])


class GroundTruth:
    """Reads the truth of one world from its MuJoCo state and its devices."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        terrain: Heightfield,
        deck: DeckMotion | None,
        station: DroneStationKeeping,
        winch: SimWinch,
        contacts: WorldContacts,
    ) -> None:
        self.data = data
        self.terrain = terrain
        self.deck = deck
        self.station = station
        self.winch = winch
        self.contacts = contacts
        self._robot_body = model.body("spibot").id
        self._target_body = model.body("target").id
        self._anchor_site = model.site("tether_anchor").id
        self._target_half_h = float(model.geom_size[model.geom("target").id][2])
        # The camera sits on the drone: its mocap position, a view fetched once.
        self._drone_pos = data.mocap_pos[model.body_mocapid[model.body("drone").id]]

    def _yaw(self, body: int) -> float:
        mat = self.data.xmat[body]
        return math.atan2(mat[3], mat[0])

    def surface_z_below(self, x: float, y: float) -> float:
        """Height of the surface under (x, y) now."""
        return surface_z_below(self.terrain, self.deck, x, y, self.data.time)

    def perception(self) -> PerceptionTruth:
        """What the drone's camera has in view now (poses of robot and case, camera motion)."""
        d = self.data
        t = float(d.time)
        rpy = self.station.drone_rpy(t)
        robot = d.xpos[self._robot_body]
        target = d.xpos[self._target_body]
        return PerceptionTruth(
            t=t,
            camera_pos=tuple(self._drone_pos.tolist()),
            camera_rpy=(float(rpy[0]), float(rpy[1]), 0.0),
            robot=PlanarPose(
                float(robot[0]),
                float(robot[1]),
                self._yaw(self._robot_body),
                float(d.site_xpos[self._anchor_site][2]),
            ),
            target=PlanarPose(
                float(target[0]),
                float(target[1]),
                self._yaw(self._target_body),
                float(target[2] + self._target_half_h),
            ),
            camera_lin_vel=tuple(self.station.drone_velocity(t).tolist()),
        )

    def truth(self) -> Truth:
        """The record of this moment."""
        d = self.data
        rx, ry = float(d.xpos[self._robot_body][0]), float(d.xpos[self._robot_body][1])
        tx, ty, tz = (float(v) for v in d.xpos[self._target_body])
        ryaw, tyaw = self._yaw(self._robot_body), self._yaw(self._target_body)
        # The robot in the case's frame, a planar rotation kept by hand: scipy's Rotation and
        # mju_rotVecQuat round differently in ~80 % of draws, and the report carries these.
        c, s = math.cos(tyaw), math.sin(tyaw)
        dx, dy = rx - tx, ry - ty
        rel = (c * dx + s * dy, -s * dx + c * dy, wrap_angle(ryaw - tyaw))
        zaxis = d.xmat[self._robot_body][6:9]
        tilt = math.acos(max(-1.0, min(1.0, float(zaxis[2]))))
        lift = tz - self._target_half_h - self.surface_z_below(tx, ty)
        return Truth(
            t=float(d.time),
            robot_xy=(rx, ry),
            robot_yaw=ryaw,
            robot_in_target=rel,
            robot_tilt_rad=tilt,
            target_xyz=(tx, ty, tz),
            target_lift_m=float(lift),
            target_touching_robot=self.contacts.target_touching_robot(),
            tether_tension_n=self.winch.tension_n,
            paid_out_m=self.winch.paid_out_m,
            drone_xyz=tuple(float(v) for v in self._drone_pos),
        )
