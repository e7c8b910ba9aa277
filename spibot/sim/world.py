"""The simulated retrieval world: MuJoCo physics + the devices both computers talk to.

One `SimWorld` per mission. It owns the model and data and implements, from simulation state,
every device of `spibot.devices`: the robot's servo bus, ultrasonic pair, FSR and IMU, and the
drone's winch, flight controller and target detector. `step()` advances one 20 ms control
period (10 physics steps of 2 ms), driving the deck, the servos' trajectories, the sensors and
the winch at physics rate. Ground truth (for reports and success, never for the controllers)
comes from `truth()`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from spibot.core.angles import wrap_angle
from spibot.core.constants import CONTROL_PERIOD_S
from spibot.core.leg_geometry import JOINT_NAMES
from spibot.core.postures import Posture, posture_joints
from spibot.sim.scene import robot_assets
from spibot.sim.sensors import make_robot_sensors
from spibot.sim.servo_bus import SimServoBus
from spibot.sim.winch import SimWinch, SimWinchParams
from spibot.sim.world_scene import (
    build_world_xml,
    deck_moves,
    heightfield_bytes,
    terrain_file,
)
from spibot.world.deck_motion import rotation_matrix
from spibot.world.faults import SensorFaults
from spibot.world.perception_model import PerceptionTruth, PlanarPose
from spibot.world.scenarios import EpisodeSpec

AIR_DENSITY = 1.225


class WorldParams(BaseModel):
    model_config = ConfigDict(extra="forbid")

    winch: SimWinchParams = Field(default_factory=SimWinchParams)
    faults: SensorFaults = Field(default_factory=SensorFaults)
    robot_drag_area_m2: float = Field(
        0.085, gt=0, description="Cd x frontal area of the hanging robot: 1.05 x 0.3 x 0.27 m."
    )
    drone_transit_speed_mps: float = Field(
        0.5, gt=0, description="Horizontal speed when repositioning with the robot hanging (est.)."
    )
    drone_climb_speed_mps: float = Field(
        0.3, gt=0, description="Vertical speed of the autopilot with the robot hanging (est.)."
    )
    drone_vertical_accel_mps2: float = Field(
        0.5, gt=0, description="Vertical acceleration limit with the load hanging (est.)."
    )
    deck_table_chunk_s: float = Field(10.0, gt=0, description="Deck motion precomputed per chunk.")
    airborne_noslip_iterations: int = Field(
        4,
        ge=0,
        description="MuJoCo noslip passes while the robot holds the case off the ground "
        "(touching it, touching no terrain): soft contacts let a held case creep ~0.5-1 mm/s down the feet, a numerical "
        "slip that rubber on plastic at a tenth of its friction budget does not have; noslip "
        "removes it. Off on the ground, where it costs 3-4x the step time on heightfields.",
    )
    airborne_elliptic_cones: bool = Field(
        True,
        description="Elliptic friction cones while the robot holds the case off the ground: "
        "the scene's pyramidal cones (cheaper on the ground's many contacts) cap friction at "
        "mu/sqrt(2) along their diagonals, 29 % under the real Coulomb cone; lightly pressed "
        "legs of an off-centre grip then slid and the case crept out during the 30 s reel-in "
        "(the 5 false-claim seeds probed all became retrievals; on 70 development missions "
        "false claims went 6 -> 1).",
    )
    drone_sag: bool = Field(
        True,
        description="Let the drone give vertically under wire tension (DroneSag). Off = an "
        "immovable anchor: 27 of 40 terrain seeds retrieved vs 33 of 40 with it.",
    )
    drone_mass_kg: float = Field(
        10.0,
        gt=0,
        description="Carrier multirotor with its 404 x 502 mm landing gear and a 3 kg payload "
        "(est.): the mass the tether tugs on.",
    )
    drone_altitude_bandwidth_hz: float = Field(
        0.5,
        gt=0,
        description="Altitude-hold loop natural frequency of a loaded multirotor (est.; "
        "PX4-class position loops are ~0.5-1 Hz).",
    )
    drone_altitude_damping: float = Field(0.7, gt=0, description="Altitude loop damping ratio.")
    drone_max_sag_m: float = Field(
        0.25, gt=0, description="Altitude error the autopilot tolerates before it fights hard."
    )
    drone_trim_tau_s: float = Field(
        2.0,
        gt=0,
        description="Time constant with which thrust trim (integrator) absorbs a steady wire "
        "load: a hanging robot does not pull the drone down for good.",
    )


CRADLE_REACH_M = 0.05  # paid-out line beyond which the robot cannot touch the cradle


class SimulationDiverged(RuntimeError):
    """MuJoCo found NaN/huge accelerations and reset the state: the episode has no result."""


class DroneSag:
    """The drone's vertical give under tether tension changes (its altitude hold is a spring).

    A mocap drone is an immovable anchor: a robot pinned between a heaving deck and a taut wire
    then feels whatever force the constraint needs (150 N spikes seen on the pontoon). A real
    multirotor yields: tension above its thrust trim accelerates it down until its altitude
    loop (natural frequency, damping) and its integrator (trim time constant) push back.
    """

    def __init__(self, params: WorldParams) -> None:
        self.mass = params.drone_mass_kg
        self.omega = 2 * math.pi * params.drone_altitude_bandwidth_hz
        self.zeta = params.drone_altitude_damping
        self.trim_tau = params.drone_trim_tau_s
        self.z = 0.0  # below (negative) or above the set-point, m
        self.vz = 0.0
        self.trim_n = 0.0  # tension the thrust trim already carries
        self.max_sag_m = params.drone_max_sag_m

    def step(self, tension_n: float, dt: float) -> float:
        """Advance by dt under this wire tension; returns the vertical offset, m."""
        # The airframe feels the wire's instantaneous force; its mass averages the tendon
        # limit's chatter. (A variant fed a 50 ms low-pass and frozen while stowed let lift-off
        # snatches through: 23 of 40 terrain seeds retrieved vs 33 of 40.)
        excess = tension_n - self.trim_n
        self.trim_n += excess * min(1.0, dt / self.trim_tau)
        accel = -excess / self.mass - 2 * self.zeta * self.omega * self.vz - self.omega**2 * self.z
        self.vz += accel * dt  # semi-implicit Euler: stable at the 2 ms physics step
        self.z += self.vz * dt
        if abs(self.z) > self.max_sag_m:  # the autopilot's altitude guard
            self.z = math.copysign(self.max_sag_m, self.z)
            self.vz = 0.0
        return self.z


class SimDroneFlight:
    """The autopilot holding station: goto() moves the set-point, wind adds the error."""

    def __init__(self, world: SimWorld, x: float, y: float, altitude: float) -> None:
        self.world = world
        self.setpoint = np.array([x, y, altitude], dtype=float)
        self.goal = self.setpoint.copy()
        self.vz = 0.0

    def goto(self, x_m: float, y_m: float, altitude_m: float) -> None:
        self.goal = np.array([x_m, y_m, altitude_m], dtype=float)

    def advance(self, dt: float) -> None:
        step = self.goal - self.setpoint
        dist = float(np.linalg.norm(step[:2]))
        max_step = self.world.p.drone_transit_speed_mps * dt
        if dist > max_step:
            step[:2] *= max_step / dist
        # Vertical: speed and acceleration limited (a loaded multirotor climbs gently).
        p = self.world.p
        wanted = max(-p.drone_climb_speed_mps, min(p.drone_climb_speed_mps, step[2] / dt))
        dv = p.drone_vertical_accel_mps2 * dt
        self.vz += max(-dv, min(dv, wanted - self.vz))
        step[2] = self.vz * dt
        self.setpoint += step

    def position(self) -> tuple[float, float, float]:
        pos = self.world.drone_position()
        return float(pos[0]), float(pos[1]), float(pos[2] - self.world.ground_z)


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


class SimWorld:
    def __init__(self, spec: EpisodeSpec, params: WorldParams | None = None) -> None:
        self.spec = spec
        self.p = params or WorldParams()
        self.terrain = spec.build_terrain()
        self.ground_z = float(self.terrain.height_at(spec.target.x, spec.target.y))
        self.xml = build_world_xml(spec, self.terrain, self.p.winch.stowed_length_m)
        assets = robot_assets() | {terrain_file(spec): heightfield_bytes(self.terrain)}
        self.model = mujoco.MjModel.from_xml_string(self.xml, assets=assets)
        self.data = mujoco.MjData(self.model)
        m, d = self.model, self.data
        self.n_substeps = round(CONTROL_PERIOD_S / m.opt.timestep)
        # The servo ramp is written twice per tick (B's measurement: every step costs ~15 %
        # speed for no visible difference at 5.8 rad/s over 10 ms).
        self.servo_write_every = max(1, self.n_substeps // 2)
        self._robot_body = m.body("spibot").id
        self._target_body = m.body("target").id
        self._target_geom = m.geom("target").id
        self._drone_mocap = m.body_mocapid[m.body("drone").id]
        self._anchor_site = m.site("tether_anchor").id
        self._target_half_h = float(m.geom_size[self._target_geom][2])
        # Views into MuJoCo's buffers, fetched once (each attribute access builds a new array
        # object, which adds up at 500 steps per simulated second).
        self._mocap_pos = d.mocap_pos[self._drone_mocap]
        self._mocap_quat = d.mocap_quat[self._drone_mocap]
        self._robot_cvel = d.cvel[self._robot_body]
        self._robot_xfrc = d.xfrc_applied[self._robot_body]
        # Fraction of the tick reached after each substep, for the drone's interpolated path.
        self._substep_frac = np.arange(1, self.n_substeps + 1)[:, None] / self.n_substeps
        robot_bodies = [b for b in range(m.nbody) if self._is_in_subtree(b, self._robot_body)]
        self._robot_geoms = np.isin(m.geom_bodyid, robot_bodies)
        target_bodies = [b for b in range(m.nbody) if self._is_in_subtree(b, self._target_body)]
        self._target_geoms = np.isin(m.geom_bodyid, target_bodies)
        drone_geoms = m.geom_bodyid == m.body("drone").id  # the stowage cradle is not ground
        self._cradle_geom = m.geom("drone_cradle").id
        self._contact_force = np.zeros(6)
        # Everything else the robot can touch is "ground": terrain, deck, floor.
        self._ground_geoms = ~(self._robot_geoms | self._target_geoms | drone_geoms)

        self.deck = spec.build_deck_motion() if deck_moves(spec) else None
        self._deck_qadr = self._deck_vadr = None
        if self.deck is not None:
            jid = m.joint("deck_root").id
            self._deck_qadr, self._deck_vadr = m.jnt_qposadr[jid], m.jnt_dofadr[jid]
            self._deck_qpos = d.qpos[self._deck_qadr : self._deck_qadr + 7]
            self._deck_qvel = d.qvel[self._deck_vadr : self._deck_vadr + 6]
            self._deck_chunk_n = round(self.p.deck_table_chunk_s / m.opt.timestep)
            self._deck_tables: dict[int, tuple[np.ndarray, np.ndarray]] = {}
            self._write_deck(0.0)
            self._put_target_on_deck()

        wind = spec.build_wind()
        self.wind = wind
        self.station = spec.build_station_keeping(wind)
        landing = spec.landings[0]
        self.flight = SimDroneFlight(self, landing.x, landing.y, spec.params.drone_altitude_m)
        self.sag = DroneSag(self.p)
        self._place_drone()
        self._hang_robot(landing.yaw)
        self.servos = SimServoBus(m, d)
        stabilizing = posture_joints(Posture.STABILIZING)
        for i, name in enumerate(JOINT_NAMES):
            d.qpos[m.jnt_qposadr[m.joint(name).id]] = stabilizing[i]
        mujoco.mj_forward(m, d)
        self.servos.reset(stabilizing)
        self.sensors = make_robot_sensors(
            m, d, np.random.SeedSequence(spec.seeds.imu), faults=self.p.faults
        )
        self.winch = SimWinch(m, d, np.random.default_rng(spec.seeds.winch), self.p.winch)
        self.detector = spec.build_detector()
        mujoco.mj_forward(m, d)

    # -- construction helpers --------------------------------------------------------------
    def _is_in_subtree(self, body: int, root: int) -> bool:
        while body > 0:
            if body == root:
                return True
            body = self.model.body_parentid[body]
        return False

    def _hang_robot(self, yaw: float) -> None:
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)
        anchor_local = m.site_pos[self._anchor_site].copy()
        winch = d.site_xpos[m.site("winch").id].copy()
        adr = m.jnt_qposadr[m.joint("spibot_root").id]
        pos = winch - np.array([0.0, 0.0, self.p.winch.stowed_length_m + 0.01]) - anchor_local
        d.qpos[adr : adr + 3] = pos
        d.qpos[adr + 3 : adr + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))

    def _place_drone(self) -> None:
        self._mocap_pos[:] = self.drone_position()
        roll, pitch = self.station.drone_rpy(self.data.time)[:2]
        self._mocap_quat[:] = _quat_from_rpy(float(roll), float(pitch), 0.0)

    def drone_position(self, t: float | None = None) -> np.ndarray:
        offset = self.station.drone_offset(self.data.time if t is None else t)
        pos = self.flight.setpoint + offset
        return np.array([pos[0], pos[1], pos[2] + self.ground_z + self.sag.z])

    # -- the deck --------------------------------------------------------------------------
    def _deck_table(self, chunk: int) -> tuple[np.ndarray, np.ndarray]:
        table = self._deck_tables.get(chunk)
        if table is None:
            dt = self.model.opt.timestep
            n = round(self.p.deck_table_chunk_s / dt)
            t = (chunk * n + np.arange(n)) * dt
            pos, _ = self.deck.pose(t)
            quat = self.deck.quat(t)
            lin, _ = self.deck.velocity(t)
            ang = self.deck.angular_velocity(t, "body")
            table = (np.hstack([pos, quat]), np.hstack([lin, ang]))
            self._deck_tables = {chunk: table}  # keep only the current chunk
        return table

    def _put_target_on_deck(self) -> None:
        """Carry the case from the deck's rest frame into its pose at t = 0.

        The scene places the case on the terrain as if the deck were at rest; the deck starts
        wherever its motion is at t = 0 (up to ~0.3 m heave and a few degrees of roll/pitch
        at SS3-SS4). Left there, the case began buried up to 6 cm in the deck plating, the
        ultrasonic sensors saw a 4 cm "case" (under their 5 cm margin) and ship-deck missions
        ended in target_lost."""
        m, d = self.model, self.data
        jid = m.body_jntadr[self._target_body]
        adr, vadr = m.jnt_qposadr[jid], m.jnt_dofadr[jid]
        pos, rpy = self.deck.pose(0.0)
        lever = rotation_matrix(rpy) @ d.qpos[adr : adr + 3]  # deck origin -> case, world
        d.qpos[adr : adr + 3] = pos + lever
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, self.deck.quat(0.0), d.qpos[adr + 3 : adr + 7].copy())
        d.qpos[adr + 3 : adr + 7] = quat
        lin, _ = self.deck.velocity(0.0)  # the case rides along: no jolt at the first contact
        d.qvel[vadr : vadr + 3] = lin + np.cross(self.deck.angular_velocity(0.0, "world"), lever)

    def _write_deck(self, t: float) -> None:
        n = self._deck_chunk_n
        k = round(t / self.model.opt.timestep)
        qpos, qvel = self._deck_table(k // n)
        self._deck_qpos[:] = qpos[k % n]
        self._deck_qvel[:] = qvel[k % n]

    # -- stepping --------------------------------------------------------------------------
    def step(self) -> float:
        """Advance one control period; returns the new simulation time."""
        m, d = self.model, self.data
        dt = m.opt.timestep
        t_begin = d.time
        self._apply_wind()
        # The drone (and the winch site on it) moves smoothly: interpolate its pose over the
        # substeps, since a 20 ms jump of the wire's end would jerk the stiff tether.
        start = self._mocap_pos.copy()
        self.flight.advance(CONTROL_PERIOD_S)
        t_end = d.time + CONTROL_PERIOD_S
        end = self.drone_position(t_end)
        path = start + (end - start) * self._substep_frac  # one row per substep
        deck = self.deck is not None
        sensors, winch, servos, sag = self.sensors, self.winch, self.servos, self.sag
        sag_on = self.p.drone_sag
        # Both ends of the path carry the current sag; it is re-applied substep by substep.
        path[:, 2] -= sag.z
        for k in range(self.n_substeps):
            if deck:
                self._write_deck(d.time)
            self._mocap_pos[:] = path[k]
            self._mocap_pos[2] += sag.z
            if k % self.servo_write_every == 0:
                servos.apply()
            mujoco.mj_step(m, d)
            sensors.update(d.time)
            winch.update(dt)
            if sag_on:
                load = winch.tension_n
                if winch.paid_out_m < CRADLE_REACH_M:
                    load -= self._cradle_push_n()
                sag.step(load, dt)
        if d.time < t_begin:  # mj_step reset the data after a bad-acceleration warning
            raise SimulationDiverged(f"simulation diverged near t = {t_begin:.2f} s")
        self._place_drone()
        on_ground, holding = self._robot_contacts()
        # noslip only for a case held in the air (cheap: a handful of contacts then).
        airborne_with_case = holding and not on_ground
        m.opt.noslip_iterations = self.p.airborne_noslip_iterations if airborne_with_case else 0
        elliptic = airborne_with_case and self.p.airborne_elliptic_cones
        m.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC if elliptic else mujoco.mjtCone.mjCONE_PYRAMIDAL
        self.detector.update(d.time, self.perception_truth)  # built only for a frame
        return float(d.time)

    def _apply_wind(self) -> None:
        v = self.wind.velocity(self.data.time)
        rel = v - self._robot_cvel[3:]
        speed = math.sqrt(float(rel.dot(rel)))  # = np.linalg.norm(rel), without its wrapper
        self._robot_xfrc[:3] = 0.5 * AIR_DENSITY * self.p.robot_drag_area_m2 * speed * rel

    # -- truth -----------------------------------------------------------------------------
    def _yaw(self, body: int) -> float:
        mat = self.data.xmat[body]
        return math.atan2(mat[3], mat[0])

    def perception_truth(self) -> PerceptionTruth:
        d = self.data
        t = float(d.time)
        rpy = self.station.drone_rpy(t)
        robot = d.xpos[self._robot_body]
        target = d.xpos[self._target_body]
        return PerceptionTruth(
            t=t,
            camera_pos=tuple(self._mocap_pos.tolist()),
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

    def surface_z_below(self, x: float, y: float) -> float:
        if self.deck is None:
            return float(self.terrain.height_at(x, y))
        pos, rpy = self.deck.pose(self.data.time)
        rot = rotation_matrix(rpy)
        local = rot.T @ (np.array([x, y, 0.0]) - pos)
        surface_local = np.array(
            [local[0], local[1], float(self.terrain.height_at(local[0], local[1]))]
        )
        return float((pos + rot @ surface_local)[2])

    def _cradle_push_n(self) -> float:
        """Upward push of the robot on the stowage cradle, N. The wire and the cradle then
        squeeze the robot between two parts of the drone: those forces cancel on the airframe,
        which feels only the robot's weight (without this a jammed robot's kN-level contact
        looked like a kN wire load to DroneSag)."""
        d = self.data
        if d.ncon == 0:
            return 0.0
        geoms = d.contact.geom
        push = 0.0
        for i in np.flatnonzero((geoms == self._cradle_geom).any(axis=1)):
            mujoco.mj_contactForce(self.model, d, int(i), self._contact_force)
            # Contact frame rows: normal (geom1 -> geom2) and tangents; the force acts on geom2.
            f_world = d.contact.frame[i].reshape(3, 3).T @ self._contact_force[:3]
            on_cradle = f_world if geoms[i, 1] == self._cradle_geom else -f_world
            push += float(on_cradle[2])
        return push

    def _robot_contacts(self) -> tuple[bool, bool]:
        """(on the ground, touching the case) from this step's contacts."""
        d = self.data
        if d.ncon == 0:
            return False, False
        g1, g2 = d.contact.geom1, d.contact.geom2
        robot1, robot2 = self._robot_geoms[g1], self._robot_geoms[g2]
        other1, other2 = self._ground_geoms[g1], self._ground_geoms[g2]
        case1, case2 = self._target_geoms[g1], self._target_geoms[g2]
        return (
            bool(np.any((robot1 & other2) | (robot2 & other1))),
            bool(np.any((robot1 & case2) | (robot2 & case1))),
        )

    def target_touching_robot(self) -> bool:
        d = self.data
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = c.geom1, c.geom2
            if (g1 == self._target_geom and self._robot_geoms[g2]) or (
                g2 == self._target_geom and self._robot_geoms[g1]
            ):
                return True
        return False

    def truth(self) -> Truth:
        d = self.data
        rx, ry = float(d.xpos[self._robot_body][0]), float(d.xpos[self._robot_body][1])
        tx, ty, tz = (float(v) for v in d.xpos[self._target_body])
        ryaw, tyaw = self._yaw(self._robot_body), self._yaw(self._target_body)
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
            target_touching_robot=self.target_touching_robot(),
            tether_tension_n=self.winch.tension_n,
            paid_out_m=self.winch.paid_out_m,
            drone_xyz=tuple(float(v) for v in d.mocap_pos[self._drone_mocap]),
        )

    # -- devices ---------------------------------------------------------------------------
    @property
    def rangefinders(self) -> list:
        return [self.sensors.us_front, self.sensors.us_rear]


def _quat_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )
