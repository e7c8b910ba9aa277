"""SimServoBus: the 12 HX-35H bus servos of the simulated robot (implements devices.ServoBus).

Commanded like the real bus (MOVE_TIME_WRITE): a target position (0.24 deg units) and a move
time (1 ms units); the servo's own trajectory goes linearly from its current setpoint to the
target over the move time, never faster than the no-load speed (0.18 s / 60 deg). The world
calls `apply(t)` (every physics step for fidelity, or every control tick for speed) to write the
ramped setpoint into the position actuators; torque is limited by the actuators (stall 3.4 N.m)
and the joints' back-EMF damping, so the loaded speed is lower than the ramp, as on the real
servo. `read_positions()` returns what POS_READ would: joint angles quantised to 0.24 deg. The
real bus needs ~6 ms per servo read (~70 ms for all 12); the simulation returns all 12 at once
without delay: a runtime that must match the hardware should poll sparingly.
"""

from __future__ import annotations

import mujoco
import numpy as np
from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.leg_geometry import JOINT_NAMES, N_JOINTS


class ServoParams(ParamsModel):
    """HX-35H figures (reference/hardware.md)."""

    max_speed_radps: float = Field(
        np.deg2rad(60.0) / 0.18, gt=0, description="No-load speed 0.18 s/60 deg at 11.1 V."
    )
    unit_rad: float = Field(
        np.deg2rad(0.24), gt=0, description="Position unit: 0-1000 = 0-240 deg (0.24 deg/unit)."
    )
    centre_units: int = Field(500, description="Joint zero = servo centre, 500 units.")
    max_units: int = Field(1000, description="Servo range 0-1000 units (0-240 deg).")
    time_unit_s: float = Field(0.001, gt=0, description="MOVE_TIME_WRITE time in ms.")
    max_move_time_s: float = Field(30.0, gt=0, description="MOVE_TIME_WRITE time 0-30000 ms.")


class SimServoBus:
    """Bus-servo model over a MuJoCo model with actuators named like the 12 joints."""

    def __init__(
        self, model: mujoco.MjModel, data: mujoco.MjData, params: ServoParams | None = None
    ) -> None:
        self.model = model
        self.data = data
        self.params = params or ServoParams()
        self._act = np.array([model.actuator(n).id for n in JOINT_NAMES])
        self._qadr = np.array([model.jnt_qposadr[model.joint(n).id] for n in JOINT_NAMES])
        p = self.params
        self._lo = (0 - p.centre_units) * p.unit_rad
        self._hi = (p.max_units - p.centre_units) * p.unit_rad
        self.reset()

    # --- ServoBus protocol -------------------------------------------------------------------

    def move(self, positions_rad: np.ndarray, move_time_s: float) -> None:
        """MOVE_TIME_WRITE to all 12 servos at the current simulation time."""
        positions = np.asarray(positions_rad, dtype=float)
        if positions.shape != (N_JOINTS,):
            raise ValueError(f"expected {N_JOINTS} joint positions, got shape {positions.shape}")
        p = self.params
        t = float(self.data.time)
        current = self.setpoint(t)
        target = self._quantise(np.clip(positions, self._lo, self._hi))
        move_time = min(
            max(round(move_time_s / p.time_unit_s), 0) * p.time_unit_s, p.max_move_time_s
        )
        self._start = current
        self._target = target
        self._delta = target - current
        self._t0 = t
        # Never faster than the no-load speed; 1/duration with a zero-length move done at once.
        self._duration = np.maximum(np.abs(self._delta) / p.max_speed_radps, move_time)
        self._rate = 1.0 / np.maximum(self._duration, 1e-12)

    def read_positions(self) -> np.ndarray:
        """POS_READ of all 12 servos: measured joint angles, quantised to the servo unit."""
        return self._quantise(self.data.qpos[self._qadr])

    # --- simulation side ---------------------------------------------------------------------

    def setpoint(self, t: float) -> np.ndarray:
        """The servos' internal trajectory setpoint at time t."""
        s = np.minimum((t - self._t0) * self._rate, 1.0)
        np.maximum(s, 0.0, out=s)
        return self._start + self._delta * s

    def apply(self, t: float | None = None) -> None:
        """Write the setpoints for time t (default: now) into data.ctrl."""
        self.data.ctrl[self._act] = self.setpoint(self.data.time if t is None else t)

    def reset(self, positions_rad: np.ndarray | None = None) -> None:
        """Hold the given positions (default: the joints' current angles) with no move pending."""
        q = self.data.qpos[self._qadr] if positions_rad is None else positions_rad
        q = np.array(q, dtype=float)
        self._start = q.copy()
        self._target = q.copy()
        self._delta = np.zeros(N_JOINTS)
        self._t0 = float(self.data.time)
        self._duration = np.zeros(N_JOINTS)
        self._rate = np.full(N_JOINTS, 1e12)
        self.apply()

    @property
    def target(self) -> np.ndarray:
        """The last commanded (quantised) target positions."""
        return self._target.copy()

    def _quantise(self, q: np.ndarray) -> np.ndarray:
        unit = self.params.unit_rad
        return np.round(np.asarray(q) / unit) * unit
