"""The simulated MX-64AR winch: line paid out = the tether tendon's length limit.

Implements `spibot.devices.Winch`. The motor's torque-speed line limits the line speed under
load (the motor and drum figures are `spibot.core.winch_motor.WinchMotorSpec`, shared with the
drone params and the hardware driver), and the load it reports comes from the motor current: a
low-passed tether tension with current-sense noise and a gear-friction bias that follows the
direction of motion.

Faults (`set_faults`, armed spibot.world.fault_plan events; docs/faults.md): winch `stall`
(the drum stops and holds: commands do nothing), `slip` (line slips out on the drum under
load, which the motor's encoder does not see), `encoder_loss` (no more readings); wire
`snap` (the tendon is gone: nothing holds the robot any more) and `overload` (the robot is
snagged: a force of up to `severity` N holds it down where it was). `paid_out_m` stays the
true line length (ground truth); readings carry what the encoder counts.
"""

from __future__ import annotations

import mujoco
import numpy as np
from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.winch_motor import WinchMotorSpec
from spibot.devices import WinchReading
from spibot.world.fault_plan import ArmedFault

SNAG_STIFFNESS_N_PER_M = 5000.0  # a leg wedged under a root or a mat edge (est.)
SLIP_MIN_TENSION_N = 5.0  # the drum slips only with a load on the line (est.)
# The drum may reel a little past the stowed length: the wire then pulls the top plate into the
# cradle (2 mm above it at the stowed length) and the tension rises until the motor stalls
# or back-drives; the floor only keeps a runaway command from folding the tendon (est.).
PAST_STOW_M = 0.05


class SimWinchParams(ParamsModel):
    """The simulated winch: its motor, the line on the drum and the current sensing."""

    motor: WinchMotorSpec = Field(
        default_factory=WinchMotorSpec,
        description="MX-64AR on its drum: the torque-speed line and the stall tension.",
    )
    stowed_length_m: float = Field(
        0.15, gt=0, description="Wire from the winch site to the top plate when stowed (est.)."
    )
    max_paid_out_m: float = Field(6.0, gt=0, description="Line on the drum (est.).")
    load_tau_s: float = Field(
        0.1, gt=0, description="Current-loop + drum compliance low-pass of the load (est.)."
    )
    load_noise_n: float = Field(0.8, ge=0, description="Current-sense noise, 1 sigma (est.).")
    friction_bias_n: float = Field(
        0.6, ge=0, description="Gear friction seen in the current, sign of motion (est.)."
    )
    rate_hz: float = Field(50.0, gt=0, description="Present Current/Position polling rate.")
    backdrive_speed_mps: float = Field(
        0.05,
        gt=0,
        description="Speed at which the drum pays out while the wire pulls harder than the "
        "stall tension (the gear train is back-driven; est.).",
    )
    max_accel_mps2: float = Field(
        0.3,
        gt=0,
        description="Line acceleration limit: the MX-64's Profile Acceleration trapezoid, set "
        "so a start/stop does not jerk the hanging robot (est.).",
    )


class SimWinch:
    """Call `update(dt)` after every physics step; the drone side calls set_line_speed/read."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        rng: np.random.Generator,
        params: SimWinchParams | None = None,
    ) -> None:
        self.p = params or SimWinchParams()
        self.model = model
        self.data = data
        self.rng = rng
        self._tendon = model.tendon("tether").id
        self._force_adr = int(model.sensor_adr[model.sensor("tether_force").id])
        # Views into MuJoCo's own buffers, fetched once: update() runs at every physics step.
        self._sensordata = data.sensordata
        self._tendon_range = model.tendon_range
        self.paid_out_m = 0.0
        self.commanded_mps = 0.0
        self.line_speed_mps = 0.0
        self._load = 0.0
        self._t_next = 0.0
        self._pending: WinchReading | None = None
        self.no_load_speed_mps = self.p.motor.no_load_line_speed_mps
        self.stall_tension_n = self.p.motor.stall_tension_n
        self._faults: list[ArmedFault] = []
        self.slipped_m = 0.0  # line slipped out past the encoder (fault `slip`)
        self.snapped = False
        self._apply_length()

    def set_line_speed(self, speed_mps: float) -> None:
        self.commanded_mps = float(speed_mps)

    def read(self) -> WinchReading | None:
        reading, self._pending = self._pending, None
        return reading

    @property
    def filtered_load_n(self) -> float:
        """The low-passed tension the motor current sees (before sensing noise and bias)."""
        return self._load

    @property
    def tension_n(self) -> float:
        return float(self._sensordata[self._force_adr])

    def set_paid_out(self, paid_out_m: float) -> None:
        self.paid_out_m = _clip(float(paid_out_m), -PAST_STOW_M, self.p.max_paid_out_m)
        self._apply_length()

    def _apply_length(self) -> None:
        self._tendon_range[self._tendon, 1] = self.p.stowed_length_m + self.paid_out_m

    # --- faults ---------------------------------------------------------------------------------

    def set_faults(self, faults: list[ArmedFault]) -> None:
        """The winch and wire faults of the mission (armed or still to arm)."""
        self._faults = [f for f in faults if f.event.device in ("winch", "wire")]
        root = self.model.joint("spibot_root")
        self._root_z_dof = int(self.model.jnt_dofadr[root.id]) + 2
        self._root_z_qpos = int(self.model.jnt_qposadr[root.id]) + 2
        self._snag_z: float | None = None

    def _active(self, device: str, kind: str, t: float) -> ArmedFault | None:
        for fault in self._faults:
            if fault.event.device == device and fault.event.kind == kind and fault.active(t):
                return fault
        return None

    def _fault_step(self, t: float, dt: float, tension: float) -> bool:
        """Faults of this physics step; True when the drum is stalled (no line moves)."""
        if not self.snapped and self._active("wire", "snap", t) is not None:
            self.snapped = True
            self.model.tendon_limited[self._tendon] = 0  # nothing holds the robot any more
        snag = self._active("wire", "overload", t)
        qfrc = self.data.qfrc_applied
        if snag is None:
            if self._snag_z is not None:
                qfrc[self._root_z_dof] = 0.0
                self._snag_z = None
        else:
            z = float(self.data.qpos[self._root_z_qpos])
            if self._snag_z is None:
                self._snag_z = z
            pull = SNAG_STIFFNESS_N_PER_M * max(0.0, z - self._snag_z)
            qfrc[self._root_z_dof] = -min(pull, snag.event.level)
        slip = self._active("winch", "slip", t)
        if slip is not None and tension > SLIP_MIN_TENSION_N:
            step = slip.event.level * dt
            if self.paid_out_m + step <= self.p.max_paid_out_m:
                self.slipped_m += step
                self.paid_out_m += step
        return self._active("winch", "stall", t) is not None

    def _encoder_lost(self, t: float) -> bool:
        return bool(self._faults) and self._active("winch", "encoder_loss", t) is not None

    def update(self, dt: float) -> None:
        # Plain float math: this runs at every 2 ms physics step, numpy on scalars costs more
        # than the whole model.
        p = self.p
        tension = max(self.tension_n, 0.0)
        a = dt / (p.load_tau_s + dt)
        self._load += a * (tension - self._load)
        # Torque-speed line: reeling in against the load is slower; paying out is not helped.
        headroom = max(0.0, 1.0 - self._load / self.stall_tension_n)
        limit = self.no_load_speed_mps * (headroom if self.commanded_mps < 0 else 1.0)
        wanted = _clip(self.commanded_mps, -limit, limit)
        max_dv = p.max_accel_mps2 * dt
        self.line_speed_mps += _clip(wanted - self.line_speed_mps, -max_dv, max_dv)
        if self._faults and self._fault_step(float(self.data.time), dt, tension):
            self.line_speed_mps = 0.0  # the jammed drum holds whatever the load
        elif tension > self.stall_tension_n:
            # Past stall torque the servo is back-driven: the drum gives line until the wire
            # pulls no harder than the motor can (MuJoCo's tendon limit alone would hold any
            # force; a robot jammed in the cradle saw 1-4 kN, 15x what this winch can pull).
            self.line_speed_mps = max(self.line_speed_mps, p.backdrive_speed_mps)
        new = self.paid_out_m + self.line_speed_mps * dt
        if new < -PAST_STOW_M or new > p.max_paid_out_m:
            self.line_speed_mps = 0.0
        self.set_paid_out(new)
        t = float(self.data.time)
        if t >= self._t_next:
            self._t_next = t + 1.0 / p.rate_hz
            bias = p.friction_bias_n * _sign(-self.line_speed_mps)
            load = self._load + bias + p.load_noise_n * float(self.rng.standard_normal())
            if not self._encoder_lost(t):
                counted = self.paid_out_m - self.slipped_m  # the encoder counts drum turns
                self._pending = WinchReading(t, counted, self.line_speed_mps, load)


def _clip(x: float, lo: float, hi: float) -> float:
    """np.clip for one float (same result: the upper bound wins if lo > hi)."""
    return min(max(x, lo), hi)


def _sign(x: float) -> float:
    """np.sign for one float: -1, 0 or 1."""
    return float((x > 0.0) - (x < 0.0))
