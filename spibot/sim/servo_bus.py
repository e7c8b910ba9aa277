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

Faults (`set_faults`, armed spibot.world.fault_plan events; docs/faults.md): a leg's servos
`dead` (unpowered: no holding torque, limp, and no
reply: NaN in POS_READ, as `hardware.servo_polling` gives), `stalled` (jammed gear: holds where it was,
ignores commands), `weak` (stall torque x severity) or `slow` (speed x severity); the whole
bus `dead` (no command arrives, POS_READ gets no reply: the servos hold their last target);
battery `sag` (`spibot.world.battery`: torque and speed follow the pack voltage under load).
With no fault set, nothing here changes.
"""

from __future__ import annotations

import mujoco
import numpy as np
from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.leg_geometry import JOINT_NAMES, LEG_NAMES, N_JOINTS
from spibot.world.battery import BatteryModel, BatteryParams
from spibot.world.fault_plan import ArmedFault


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


IDEAL_PACK_V = BatteryParams().open_circuit_v  # no battery fault: the pack does not sag


class SimServoBus:
    """Bus-servo model over a MuJoCo model with actuators named like the 12 joints."""

    full_sweep_reads = True  # read_positions answers all 12 at once (the robot's fault watch)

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
        self._faults: list[ArmedFault] = []
        self._battery: BatteryModel | None = None  # with a fault plan (set_faults)
        self.reset()

    # --- ServoBus protocol -------------------------------------------------------------------

    def move(self, positions_rad: np.ndarray, move_time_s: float) -> None:
        """MOVE_TIME_WRITE to all 12 servos at the current simulation time."""
        positions = np.asarray(positions_rad, dtype=float)
        if positions.shape != (N_JOINTS,):
            raise ValueError(f"expected {N_JOINTS} joint positions, got shape {positions.shape}")
        if self._faults and self._bus_dead():
            return  # the command never reaches the servos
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
        speed = p.max_speed_radps if not self._faults else p.max_speed_radps * self._speed
        self._duration = np.maximum(np.abs(self._delta) / speed, move_time)
        self._rate = 1.0 / np.maximum(self._duration, 1e-12)

    def read_positions(self) -> np.ndarray | None:
        """POS_READ of all 12 servos: measured joint angles, quantised to the servo unit (None
        while the bus is dead or its controllers reboot after a brown-out)."""
        if self._faults and (self._bus_dead() or self._browned_out()):
            return None
        positions = self._quantise(self.data.qpos[self._qadr])
        if self._faults:
            positions[self._silent_joints()] = np.nan  # a dead servo does not answer
        return positions

    def _silent_joints(self) -> list[int]:
        t = float(self.data.time)
        joints: list[int] = []
        for fault in self._faults:
            event = fault.event
            if event.device == "servo" and event.kind == "dead" and fault.active(t):
                joints += _leg_joints(str(event.leg), event.joint)
        return joints

    # --- simulation side ---------------------------------------------------------------------

    def setpoint(self, t: float) -> np.ndarray:
        """The servos' internal trajectory setpoint at time t."""
        s = np.minimum((t - self._t0) * self._rate, 1.0)
        np.maximum(s, 0.0, out=s)
        return self._start + self._delta * s

    def apply(self, t: float | None = None) -> None:
        """Write the setpoints for time t (default: now) into data.ctrl."""
        t = self.data.time if t is None else t
        if self._faults:
            self._apply_faults(t)
            return
        self.data.ctrl[self._act] = self.setpoint(t)

    # --- faults ------------------------------------------------------------------------------

    def set_faults(self, faults: list[ArmedFault]) -> None:
        """The servo, servo_bus and battery faults of the mission (armed or still to arm)."""
        m = self.model
        self._faults = [f for f in faults if f.event.device in ("servo", "servo_bus", "battery")]
        self._kp = m.actuator_gainprm[self._act, 0].copy()
        self._force = m.actuator_forcerange[self._act].copy()
        self._speed = np.ones(N_JOINTS)
        self._frozen: dict[int, float] = {}
        self._battery = BatteryModel()
        self._written: tuple | None = None

    def _bus_dead(self) -> bool:
        t = float(self.data.time)
        return any(f.event.device == "servo_bus" and f.active(t) for f in self._faults)

    def _apply_faults(self, t: float) -> None:
        torque = np.ones(N_JOINTS)
        speed = np.ones(N_JOINTS)
        limp = np.zeros(N_JOINTS, dtype=bool)
        stalled = np.zeros(N_JOINTS, dtype=bool)
        for fault in self._faults:
            event = fault.event
            if event.device != "servo" or not fault.active(t):
                continue
            joints = _leg_joints(str(event.leg), event.joint)
            if event.kind == "dead":
                limp[joints] = True
            elif event.kind == "weak":
                torque[joints] *= event.level
            elif event.kind == "slow":
                speed[joints] *= event.level
            elif event.kind == "stalled":
                stalled[joints] = True
        scale = self._battery_scale(t)
        torque *= scale
        speed *= max(scale, 0.05)
        limp |= scale <= 0.0
        self._speed = speed
        ctrl = self.setpoint(t)
        q = self.data.qpos[self._qadr]
        for j in np.flatnonzero(stalled):
            ctrl[j] = self._frozen.setdefault(int(j), float(q[j]))
        self._write_actuators(torque, limp)
        self.data.ctrl[self._act] = ctrl

    def _battery_scale(self, t: float) -> float:
        sag = [f for f in self._faults if f.event.device == "battery" and f.active(t)]
        if not sag:
            return 1.0
        assert self._battery is not None  # set_faults made it
        load = float(np.abs(self.data.actuator_force[self._act]).sum())
        return self._battery.update(load, sag[0].event.level, t)

    def _write_actuators(self, torque: np.ndarray, limp: np.ndarray) -> None:
        state = (torque.tobytes(), limp.tobytes())
        if state == self._written:
            return
        self._written = state
        m = self.model
        kp = np.where(limp, 0.0, self._kp)
        m.actuator_gainprm[self._act, 0] = kp
        m.actuator_biasprm[self._act, 1] = -kp
        m.actuator_forcerange[self._act] = self._force * torque[:, None]

    @property
    def battery_voltage_v(self) -> float | None:
        """The pack voltage under the servos' load (None without a battery fault model)."""
        return None if self._battery is None else self._battery.voltage_v

    def read_supply_v(self) -> float | None:
        """VIN_READ of one servo: the pack voltage at its terminals, to the mV; None while the
        bus is dead or the servos reboot after a brown-out. Without a battery fault the pack
        is ideal (no sag), as everywhere else in the simulation."""
        if self._faults and self._bus_dead():
            return None
        battery = self._battery
        if battery is None or not self._battery_active():
            return IDEAL_PACK_V
        if battery.browned_out:
            return None
        return round(battery.voltage_v, 3)

    def _browned_out(self) -> bool:
        return self._battery is not None and self._battery.browned_out

    def _battery_active(self) -> bool:
        t = float(self.data.time)
        return any(f.event.device == "battery" and f.active(t) for f in self._faults)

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


def _leg_joints(leg: str, joint: str) -> list[int]:
    """Indices of a leg's servos (coxa, lift or both) in the canonical joint order."""
    base = 2 * LEG_NAMES.index(leg)
    return {"coxa": [base], "lift": [base + 1], "both": [base, base + 1]}[joint]
