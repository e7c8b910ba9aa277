"""The simulated retrieval world: MuJoCo physics + the devices both computers talk to.

One `SimWorld` per mission. It owns the model and data and implements, from simulation state,
every device of `spibot.devices`: the robot's servo bus, ultrasonic pair, FSR and IMU, and the
drone's winch, flight controller and target detector. `step()` advances one 20 ms control
period (10 physics steps of 2 ms), driving the deck, the drone, the servos' trajectories and the
winch at physics rate; the sensors' filters run over the tick's recorded steps at its end.
Ground truth (for reports and success, never for the controllers) comes from `truth()`.

The parts, one module each: `sim.drone` (flight set-point, sag, mocap pose), `sim.deck` (the
moving deck's drive), `sim.wind_drag`, `sim.contacts` (who touches what), `sim.solver`
(noslip and cones while a case is held aloft), `sim.truth`; parameters in `sim.params`.
"""

from __future__ import annotations

import mujoco
import numpy as np

from spibot.core.constants import CONTROL_PERIOD_S
from spibot.core.leg_geometry import JOINT_NAMES
from spibot.core.postures import Posture, posture_joints
from spibot.sim.compile import compile_world
from spibot.sim.contacts import WorldContacts
from spibot.sim.deck import DeckDrive
from spibot.sim.drone import SimDrone
from spibot.sim.params import WorldParams
from spibot.sim.sensors import make_robot_sensors
from spibot.sim.servo_bus import SimServoBus
from spibot.sim.solver import AirborneCaseSolver
from spibot.sim.truth import GroundTruth, Truth
from spibot.sim.ultrasonic import SimUltrasonic
from spibot.sim.winch import SimWinch
from spibot.sim.wind_drag import WindDrag
from spibot.world.description import describe_world
from spibot.world.perception_model import PerceptionTruth
from spibot.world.scenarios import EpisodeSpec


class SimulationDiverged(RuntimeError):
    """MuJoCo found NaN/huge accelerations and reset the state: the episode has no result."""


class SimWorld:
    """The world of one episode; `step()` it once per control tick."""

    def __init__(self, spec: EpisodeSpec, params: WorldParams | None = None) -> None:
        self.spec = spec
        self.p = params or WorldParams()
        self.model = self._compile(spec, self.p)
        self.data = mujoco.MjData(self.model)
        m, d = self.model, self.data
        # Altitudes are measured from the surface under the target.
        self.ground_z = float(self.terrain.height_at(spec.target.x, spec.target.y))
        self.n_substeps = round(CONTROL_PERIOD_S / m.opt.timestep)
        # Each physics step's time and sensor outputs, for the sensors' filters (sim.sensors).
        self._step_times = np.zeros(self.n_substeps)
        self._step_sensordata = np.zeros((self.n_substeps, m.nsensordata))
        # The servo ramp is written twice per tick (B's measurement: every step costs ~15 %
        # speed for no visible difference at 5.8 rad/s over 10 ms).
        self.servo_write_every = max(1, self.n_substeps // 2)
        self.contacts = WorldContacts(m, d)
        self.deck = self._start_deck(spec)
        wind = spec.build_wind()
        station = spec.build_station_keeping(wind)
        self.wind_drag = WindDrag(m, d, wind, self.p.robot_drag_area_m2)
        landing = spec.landings[0]
        self.drone = SimDrone(
            m,
            d,
            self.p,
            station,
            (landing.x, landing.y),
            spec.params.drone_altitude_m,
            self.ground_z,
            self.n_substeps,
        )
        self.flight = self.drone.flight
        self.drone.place(d.time)
        self._hang_robot(landing.yaw)
        # The drone has been hovering with the robot stowed: its thrust trim already carries
        # the robot (from zero, it sagged 0.15 m in the first second of every mission).
        robot_mass = float(m.body_subtreemass[m.body("spibot").id])
        self.drone.sag.trim_n = robot_mass * -float(m.opt.gravity[2])
        self.servos = self._stand_robot()
        self.sensors = make_robot_sensors(
            m, d, np.random.SeedSequence(spec.seeds.imu), faults=self.p.faults
        )
        self.winch = SimWinch(m, d, np.random.default_rng(spec.seeds.winch), self.p.winch)
        self.detector = spec.build_detector()
        self.solver = AirborneCaseSolver(m, self.p)
        deck_motion = None if self.deck is None else self.deck.motion
        self.ground_truth = GroundTruth(
            m, d, self.terrain, deck_motion, station, self.winch, self.contacts
        )
        mujoco.mj_forward(m, d)

    # -- construction ----------------------------------------------------------------------
    def _compile(self, spec: EpisodeSpec, params: WorldParams) -> mujoco.MjModel:
        """The episode's scene, compiled; sets `description`, `terrain` and `xml` on the way.

        The only place the model is built from the spec: the world is first described as
        plain data, then compiled into MJCF in one pass; everything after it finds its parts
        by name.
        """
        self.description = describe_world(spec)
        self.terrain = self.description.terrain
        scene = compile_world(self.description, params.winch.stowed_length_m)
        self.xml = scene.xml
        return scene.load_model()

    def _start_deck(self, spec: EpisodeSpec) -> DeckDrive | None:
        """The deck drive at t = 0 with the case carried onto it; None for a still surface."""
        if self.description.deck is None:
            return None
        deck = DeckDrive(self.model, self.data, spec.build_deck_motion(), self.p.deck_table_chunk_s)
        deck.write(0.0)
        deck.carry_onto_deck(self.model.body("target").id)
        return deck

    def _hang_robot(self, yaw: float) -> None:
        """Put the robot under the winch, its wire at the stowed length, facing `yaw`."""
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)
        anchor_local = m.site_pos[m.site("tether_anchor").id].copy()
        winch = d.site_xpos[m.site("winch").id].copy()
        adr = m.jnt_qposadr[m.joint("spibot_root").id]
        # At the wire's length exactly: hung 1 cm lower, the tendon limit snapped it up (up
        # to 215 N, pontoon seed 1) and it bounced for ~1 s at the start of every mission.
        pos = winch - np.array([0.0, 0.0, self.p.winch.stowed_length_m]) - anchor_local
        d.qpos[adr : adr + 3] = pos
        # Same bits (zero signs included) as the former (cos(yaw/2), 0, 0, sin(yaw/2)).
        mujoco.mju_euler2Quat(d.qpos[adr + 3 : adr + 7], np.array([0.0, 0.0, yaw]), "XYZ")

    def _stand_robot(self) -> SimServoBus:
        """The servo bus, with the legs in the stabilizing posture and held there."""
        m, d = self.model, self.data
        servos = SimServoBus(m, d)
        stabilizing = posture_joints(Posture.STABILIZING)
        for i, name in enumerate(JOINT_NAMES):
            d.qpos[m.jnt_qposadr[m.joint(name).id]] = stabilizing[i]
        mujoco.mj_forward(m, d)
        servos.reset(stabilizing)
        return servos

    # -- stepping --------------------------------------------------------------------------
    def step(self) -> float:
        """Advance one control period; returns the new simulation time."""
        d = self.data
        t_begin = d.time
        self.wind_drag.apply(t_begin)
        path = self.drone.path_over_tick(d.time, CONTROL_PERIOD_S)
        self._run_substeps(path)
        if d.time < t_begin:  # mj_step reset the data after a bad-acceleration warning
            raise SimulationDiverged(f"simulation diverged near t = {t_begin:.2f} s")
        self.drone.place(d.time)
        on_ground, holding = self.contacts.robot_contacts()
        self.solver.update(on_ground, holding)
        self.detector.update(d.time, self.perception_truth)  # built only for a frame
        return float(d.time)

    def _run_substeps(self, drone_path: np.ndarray) -> None:
        """The physics steps of one tick, with everything that runs at physics rate."""
        m, d = self.model, self.data
        dt = m.opt.timestep
        # Locals: this loop runs 500 times per simulated second.
        deck, drone, sensors, winch, servos = (
            self.deck,
            self.drone,
            self.sensors,
            self.winch,
            self.servos,
        )
        sag_on = self.p.drone_sag
        cradle_push_n = self.contacts.cradle_push_n
        times, rows, sensordata = self._step_times, self._step_sensordata, d.sensordata
        us_due = sensors.next_ultrasonic_event_s()
        for k in range(self.n_substeps):
            if deck is not None:
                deck.write(d.time)
            drone.follow(drone_path[k])
            if k % self.servo_write_every == 0:
                servos.apply()
            mujoco.mj_step(m, d)
            t = d.time
            times[k] = t
            rows[k] = sensordata
            if t >= us_due:
                sensors.update_ultrasonics(t)
                us_due = sensors.next_ultrasonic_event_s()
            winch.update(dt)
            if sag_on:
                drone.take_wire_load(winch, cradle_push_n, dt)
        sensors.advance(times, rows)

    # -- truth -----------------------------------------------------------------------------
    def truth(self) -> Truth:
        """Ground truth now (reports and success only)."""
        return self.ground_truth.truth()

    def perception_truth(self) -> PerceptionTruth:
        """What the drone's camera has in view now (input of the simulated detector)."""
        return self.ground_truth.perception()

    def surface_z_below(self, x: float, y: float) -> float:
        """Height of the (possibly moving) surface under (x, y) now."""
        return self.ground_truth.surface_z_below(x, y)

    def drone_position(self, t: float | None = None) -> np.ndarray:
        """Where the drone is at t (default: now)."""
        return self.drone.position(self.data.time if t is None else t)

    # -- devices ---------------------------------------------------------------------------
    @property
    def rangefinders(self) -> list[SimUltrasonic]:
        """The ultrasonic pair, front then rear."""
        return [self.sensors.us_front, self.sensors.us_rear]
