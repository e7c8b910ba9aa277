"""The simulated carrier drone: its autopilot's set-point, its give under wire tension, its pose.

The drone is the mocap body `drone` (with the winch site and the stowage cradle). Where it is
= the autopilot's set-point (`SimDroneFlight`, the `spibot.devices.DroneFlight` the mission
manager flies) + the station-keeping error wind causes + the vertical sag the wire pulls into
its altitude hold (`DroneSag`). `SimDrone` puts the three together and writes the mocap pose.

Station-keeping faults (`SimDrone.set_faults`; docs/faults.md): a `gust` beyond what the
autopilot can hold pushes the drone off station (a raised-cosine excursion of `severity` m
over the fault's duration; the autopilot sees where it is), a position `glitch` makes its
estimate jump by `severity` m: the autopilot flies the real drone the other way (first-order,
GLITCH_TAU_S) while it reports the position it believes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import mujoco
import numpy as np

if TYPE_CHECKING:
    from spibot.sim.params import WorldParams
    from spibot.sim.winch import SimWinch
    from spibot.world.fault_plan import ArmedFault
    from spibot.world.wind import DroneStationKeeping

CRADLE_REACH_M = 0.05  # paid-out line beyond which the robot cannot touch the cradle
GLITCH_TAU_S = 1.0  # how fast the position loop flies a wrong estimate out (est., ~1 Hz loop)
DEFAULT_GUST_S = 6.0  # a gust fault without a duration
GUST_DIRECTION = (0.0, 1.0)  # world direction of a gust's push (fixed: reproducible)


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
    """The autopilot holding station: goto() moves the set-point, wind adds the error.

    `measured_position` gives the drone's actual world position (set-point + wind error +
    sag); `position()` reports it as the autopilot does, with the altitude above `ground_z`.
    """

    def __init__(
        self,
        params: WorldParams,
        x: float,
        y: float,
        altitude: float,
        measured_position: Callable[[], np.ndarray],
        ground_z: float,
    ) -> None:
        self.p = params
        self.setpoint = np.array([x, y, altitude], dtype=float)
        self.goal = self.setpoint.copy()
        self.vxy = np.zeros(2)
        self.vz = 0.0
        self._measured_position = measured_position
        self._ground_z = ground_z

    def goto(self, x_m: float, y_m: float, altitude_m: float) -> None:
        self.goal = np.array([x_m, y_m, altitude_m], dtype=float)

    def advance(self, dt: float) -> None:
        """Move the set-point towards the goal, within the loaded drone's speed and
        acceleration limits (a loaded multirotor starts, stops and climbs gently)."""
        p = self.p
        step = self.goal - self.setpoint
        dist = math.hypot(step[0], step[1])
        # Horizontal: towards the goal at up to the transit speed, slowing to stop on it.
        accel = p.drone_horizontal_accel_mps2
        speed = min(p.drone_transit_speed_mps, math.sqrt(2.0 * accel * dist), dist / dt)
        wanted = step[:2] * (speed / dist) if dist > 0.0 else np.zeros(2)
        dv = wanted - self.vxy
        dv_norm = math.hypot(dv[0], dv[1])
        if dv_norm > accel * dt:
            dv *= accel * dt / dv_norm
        self.vxy = self.vxy + dv
        step[:2] = self.vxy * dt
        # Vertical: speed and acceleration limited.
        wanted_vz = max(-p.drone_climb_speed_mps, min(p.drone_climb_speed_mps, step[2] / dt))
        dvz = p.drone_vertical_accel_mps2 * dt
        self.vz += max(-dvz, min(dvz, wanted_vz - self.vz))
        step[2] = self.vz * dt
        self.setpoint += step

    def position(self) -> tuple[float, float, float]:
        pos = self._measured_position()
        return float(pos[0]), float(pos[1]), float(pos[2] - self._ground_z)


class SimDrone:
    """The drone body in the world: flight set-point + station-keeping error + sag -> mocap.

    `ground_z` is the surface height the altitudes are measured from (under the target).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        params: WorldParams,
        station: DroneStationKeeping,
        start_xy: tuple[float, float],
        altitude: float,
        ground_z: float,
        n_substeps: int,
    ) -> None:
        self.data = data
        self.station = station
        self.ground_z = ground_z
        self._faults: list[ArmedFault] = []
        self.flight = SimDroneFlight(
            params, start_xy[0], start_xy[1], altitude, self._reported_now, ground_z
        )
        self.sag = DroneSag(params)
        mocap = model.body_mocapid[model.body("drone").id]
        # Views into MuJoCo's buffers, fetched once (each attribute access builds a new array
        # object, which adds up at 500 steps per simulated second).
        self.mocap_pos = data.mocap_pos[mocap]
        self.mocap_quat = data.mocap_quat[mocap]
        # Fraction of the tick reached after each substep, for the interpolated path.
        self._substep_frac = np.arange(1, n_substeps + 1)[:, None] / n_substeps

    def position(self, t: float) -> np.ndarray:
        """World position of the drone (its winch end of the wire moves with it) at t."""
        offset = self.station.drone_offset(t)
        pos = self.flight.setpoint + offset
        if self._faults:
            pos = pos + self._fault_offset(t)
        return np.array([pos[0], pos[1], pos[2] + self.ground_z + self.sag.z])

    def _position_now(self) -> np.ndarray:
        return self.position(self.data.time)

    def _reported_now(self) -> np.ndarray:
        """Where the autopilot believes it is (= where it is, but during a glitch)."""
        pos = self.position(self.data.time)
        if self._faults:
            pos = pos + self._estimate_error(self.data.time)
        return pos

    # -- faults ----------------------------------------------------------------------------
    def set_faults(self, faults: list[ArmedFault]) -> None:
        """The drone_position faults of the mission (armed or still to arm)."""
        self._faults = [f for f in faults if f.event.device == "drone_position"]

    def _fault_offset(self, t: float) -> np.ndarray:
        """How far off station the faults put the real drone at t (horizontal)."""
        dx, dy = 0.0, 0.0
        ux, uy = GUST_DIRECTION
        for fault in self._faults:
            since = fault.since(t)
            if since < 0.0:
                continue
            level = fault.event.level
            if fault.event.kind == "gust":
                length = fault.event.length_s or DEFAULT_GUST_S
                if since < length:
                    push = level * 0.5 * (1.0 - math.cos(2.0 * math.pi * since / length))
                    dx, dy = dx + push * ux, dy + push * uy
            else:  # glitch: flown out, then back once the estimate is right again
                on = min(since, (fault.t_off or math.inf) - fault.t_on)
                shift = -level * (1.0 - math.exp(-on / GLITCH_TAU_S))
                if fault.t_off is not None and t > fault.t_off:
                    shift *= math.exp(-(t - fault.t_off) / GLITCH_TAU_S)
                dx, dy = dx + shift * ux, dy + shift * uy
        return np.array([dx, dy, 0.0])

    def _estimate_error(self, t: float) -> np.ndarray:
        """The autopilot's position estimate minus the truth (a glitch while it lasts)."""
        ux, uy = GUST_DIRECTION
        error = 0.0
        for fault in self._faults:
            if fault.event.kind == "glitch" and fault.active(t):
                error += fault.event.level
        return np.array([error * ux, error * uy, 0.0])

    def place(self, t: float) -> None:
        """Write the mocap pose for time t: position, and the roll/pitch wind costs it."""
        self.mocap_pos[:] = self.position(t)
        roll, pitch = self.station.drone_rpy(t)[:2]
        # Bit-identical to the former hand-written ZYX formula (checked on 20 000 draws).
        mujoco.mju_euler2Quat(self.mocap_quat, np.array([float(roll), float(pitch), 0.0]), "XYZ")

    def path_over_tick(self, t: float, period: float) -> np.ndarray:
        """Advance the autopilot one tick from t; the mocap position after each substep.

        The drone (and the winch site on it) moves smoothly: a 20 ms jump of the wire's end
        would jerk the stiff tether. The rows carry no sag: `follow` adds the sag of its
        substep, since the sag is integrated substep by substep.
        """
        start = self.mocap_pos.copy()
        self.flight.advance(period)
        end = self.position(t + period)
        path = start + (end - start) * self._substep_frac  # one row per substep
        path[:, 2] -= self.sag.z  # both ends carry the current sag
        return path

    def follow(self, row: np.ndarray) -> None:
        """Put the drone on one row of `path_over_tick`, with the sag of this substep."""
        self.mocap_pos[:] = row
        self.mocap_pos[2] += self.sag.z

    def take_wire_load(
        self, winch: SimWinch, cradle_push_n: Callable[[], float], dt: float
    ) -> None:
        """Let the airframe give under this substep's wire load.

        The wire and the cradle squeeze a stowed robot between two parts of the drone: those
        forces cancel on the airframe, which feels only the robot's weight (without this a
        jammed robot's kN-level contact looked like a kN wire load to DroneSag).
        """
        load = winch.tension_n
        if winch.paid_out_m < CRADLE_REACH_M:
            load -= cradle_push_n()
        self.sag.step(load, dt)
