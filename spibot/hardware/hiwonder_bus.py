"""HiwonderServoBus: the 12 HX-35H servos on one half-duplex serial line (spibot.devices.ServoBus).

Writes are cheap and reads are dear on this bus (reference/hardware.md): one MOVE_TIME_WRITE is
10 bytes = 0.87 ms at 115200 baud, so all 12 go out back to back in ~10.4 ms per tick; one
POS_READ round trip is ~6 ms with the servo's turn-around, so `read_positions()` for all 12
costs ~70 ms (3.5 control ticks at 50 Hz). The runtime should poll with `read_position(i)` a
joint or two per tick and call `read_positions()` only when it can afford to block.

Half duplex: either a direction callback switches a transceiver (two GPIOs on a Jetson UART),
or TX and RX share the wire and everything we send comes back on RX. Both are handled: the
callback is optional, and echoes are recognised (a request never has its reply's LEN) and
dropped. Garbage and bad checksums are counted and dropped; a reply that does not come within
the timeout gives None. Nothing here blocks longer than the configured timeout per read.

Faults: the HX-35H has no live fault register. LED_ERROR_READ (`read_led_error_alarms`) returns
which alarms are *armed* to flash the LED, not what is wrong now, so a stall is found from the
position error instead: every position read taken after a move's time is up is compared with
the command (`hiwonder_protocol.stalled_by_position`; every MOVE_TIME_WRITE restarts the
servo's ramp, so a target re-sent each tick is judged only once the writes stop changing
the deadline); `stats.stalls` counts them and
`stalled` holds the latest verdict per joint. The onboard loop does not use this class's
blocking `read_positions()` (12 round trips) but the one-read-per-tick view of
`spibot.hardware.servo_polling`.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
from pydantic import Field, field_validator

from spibot.config import ParamsModel
from spibot.core.leg_geometry import JOINT_NAMES
from spibot.hardware import hiwonder_protocol as hp

SERVO_TRAVEL_RAD = math.radians(120.0)  # +-120 deg = units 0..1000 about the centre 500


class SerialPortLike(Protocol):
    """The part of pyserial's `Serial` this driver uses (a fake implements it in tests)."""

    @property
    def in_waiting(self) -> int: ...

    def write(self, data: bytes) -> int | None: ...

    def read(self, size: int = 1) -> bytes: ...

    def flush(self) -> None: ...

    def close(self) -> None: ...


class JointServoConfig(ParamsModel):
    """How one joint maps onto its servo: units = 500 + offset + direction * (q - zero) / 0.24deg."""

    servo_id: int = Field(ge=0, le=253, description="Bus ID (HW: 0-253; 254 is broadcast).")
    direction: Literal[1, -1] = Field(
        1, description="+1 if servo units grow with the joint angle, -1 if mounted mirrored."
    )
    offset_units: int = Field(
        0,
        ge=hp.ANGLE_OFFSET_MIN,
        le=hp.ANGLE_OFFSET_MAX,
        description="Calibration trim in servo units added to the centre 500 (0.24 deg/unit); "
        "kept to the servo's own trim range +-125 (+-30 deg, HW): more means re-spline the horn.",
    )
    zero_rad: float = Field(
        0.0, description="Joint angle (from the joint zero) at which the servo sits at 500+offset."
    )
    min_rad: float = Field(
        -SERVO_TRAVEL_RAD,
        description="Lower joint limit; default = full servo travel (-120 deg, HW). Set from the "
        "robot's mechanical stops.",
    )
    max_rad: float = Field(
        SERVO_TRAVEL_RAD, description="Upper joint limit; default = full servo travel (+120 deg)."
    )


def _default_joints() -> dict[str, JointServoConfig]:
    return {name: JointServoConfig(servo_id=i + 1) for i, name in enumerate(JOINT_NAMES)}


class HiwonderBusConfig(ParamsModel):
    """Serial line and per-joint servo mapping of the leg bus."""

    port: str = Field(
        "/dev/ttyTHS1",
        description="Jetson UART on header pins 8/10 (HW); a USB servo board is /dev/ttyUSB0.",
    )
    baud: int = Field(hp.BAUD_RATE, gt=0, description="HW: 115200 8N1.")
    reply_timeout_s: float = Field(
        0.02,
        gt=0.0,
        le=0.5,
        description="Give up on a reply after this long; a POS_READ round trip is ~6 ms (HW), "
        "so 20 ms is >3x margin (est.) and bounds the worst case read_positions() at 0.24 s.",
    )
    serial_timeout_s: float = Field(
        0.002, gt=0.0, description="pyserial read timeout used while polling for a reply (est.)."
    )
    tick_reply_timeout_s: float = Field(
        0.008,
        gt=0.0,
        le=0.5,
        description="Reply timeout of the one position read per control tick (servo_polling): "
        "~1.3x the ~6 ms POS_READ round trip (HW), so a silent servo costs <= 8 ms of a "
        "20 ms tick (est.).",
    )
    silent_after_timeouts: int = Field(
        3,
        ge=1,
        description="Consecutive unanswered reads (any servos) after which the bus counts as "
        "silent: reads are then only tried once per silent_probe_period_s (est.).",
    )
    silent_probe_period_s: float = Field(
        1.0,
        gt=0.0,
        description="While the bus is silent one read a second checks whether it came back: at "
        "most one late tick in 50 (est.).",
    )
    supply_read_period_s: float = Field(
        0.5,
        gt=0.0,
        description="The polled bus reads one servo's VIN this often (one ~6 ms round trip; "
        "the robot's supply watch needs a few readings a second) (est.).",
    )
    sweep_stale_s: float = Field(
        0.1,
        gt=0.0,
        description="A round-robin sweep of the 12 positions restarts if the runtime stopped "
        "asking for this long (5 ticks): a sweep never mixes reads from two moments (est.).",
    )
    stall_threshold_units: float = Field(
        33.0,
        gt=0.0,
        description="Position error (servo units) that counts as a stall once the move time is "
        "up: 8 deg = grasp_check's stall threshold (0.24 deg/unit, HW).",
    )
    vin_limit_mv: tuple[int, int] = Field(
        (9000, 12900),
        description="VIN_LIMIT the bring-up tools set: 9.0 V = 3S at 3.0 V/cell (the pack is "
        "spent) and 12.9 V = a fresh 3S pack (12.6 V, HW battery 11.1 V 3S) + 0.3 V for the "
        "servo's reading error, so a full pack does not raise the over-voltage alarm.",
    )
    joints: dict[str, JointServoConfig] = Field(
        default_factory=_default_joints,
        description="One entry per canonical joint (lf_coxa ... rr_lift); default IDs 1..12 "
        "in canonical order (project choice).",
    )

    @field_validator("joints")
    @classmethod
    def _all_joints(cls, joints: dict[str, JointServoConfig]) -> dict[str, JointServoConfig]:
        missing = [n for n in JOINT_NAMES if n not in joints]
        extra = [n for n in joints if n not in JOINT_NAMES]
        if missing or extra:
            raise ValueError(
                f"joints must be exactly {JOINT_NAMES}; missing {missing}, extra {extra}"
            )
        ids = [joints[n].servo_id for n in JOINT_NAMES]
        if len(set(ids)) != len(ids):
            raise ValueError(f"servo ids must be distinct, got {ids}")
        for name in JOINT_NAMES:
            if joints[name].min_rad >= joints[name].max_rad:
                raise ValueError(f"{name}: min_rad must be below max_rad")
        return joints


# --- pure conversions ---------------------------------------------------------------------------


@dataclass(frozen=True)
class JointCalibration:
    """The joint <-> unit mapping as arrays in canonical order (built from the config)."""

    ids: tuple[int, ...]
    direction: np.ndarray
    offset_units: np.ndarray
    zero_rad: np.ndarray
    min_units: np.ndarray
    max_units: np.ndarray

    @classmethod
    def from_config(cls, config: HiwonderBusConfig) -> JointCalibration:
        joints = [config.joints[n] for n in JOINT_NAMES]
        direction = np.array([j.direction for j in joints], dtype=float)
        offset = np.array([j.offset_units for j in joints], dtype=float)
        zero = np.array([j.zero_rad for j in joints], dtype=float)
        lo = np.array([j.min_rad for j in joints], dtype=float)
        hi = np.array([j.max_rad for j in joints], dtype=float)
        u_lo = _raw_units(lo, direction, offset, zero)
        u_hi = _raw_units(hi, direction, offset, zero)
        # A mirrored servo (direction -1) swaps which joint limit is the low unit limit; the
        # servo's own travel 0..1000 bounds both.
        min_units = np.clip(np.ceil(np.minimum(u_lo, u_hi) - 1e-9), hp.UNITS_MIN, hp.UNITS_MAX)
        max_units = np.clip(np.floor(np.maximum(u_lo, u_hi) + 1e-9), hp.UNITS_MIN, hp.UNITS_MAX)
        return cls(tuple(j.servo_id for j in joints), direction, offset, zero, min_units, max_units)


def _raw_units(q: np.ndarray, direction: np.ndarray, offset: np.ndarray, zero: np.ndarray):
    return hp.UNITS_CENTRE + offset + direction * (q - zero) / hp.RAD_PER_UNIT


def joints_to_units(q_rad: np.ndarray, cal: JointCalibration) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (12,) -> integer servo units clipped to each joint's limits.

    Returns (units, clipped_mask). Non-finite inputs come back as -1 (caller skips them).
    """
    q = np.asarray(q_rad, dtype=float)
    raw = _raw_units(q, cal.direction, cal.offset_units, cal.zero_rad)
    finite = np.isfinite(raw)
    safe = np.where(finite, raw, hp.UNITS_CENTRE)
    rounded = np.rint(safe)
    units = np.clip(rounded, cal.min_units, cal.max_units)
    clipped = finite & (units != rounded)
    units = np.where(finite, units, -1).astype(int)
    return units, clipped


def units_to_joints(units: np.ndarray, cal: JointCalibration) -> np.ndarray:
    """Servo units (12,) -> joint angles in radians (NaN stays NaN)."""
    u = np.asarray(units, dtype=float)
    return cal.zero_rad + cal.direction * (u - hp.UNITS_CENTRE - cal.offset_units) * hp.RAD_PER_UNIT


def unit_to_joint(units: float, cal: JointCalibration, index: int) -> float:
    return float(
        cal.zero_rad[index]
        + cal.direction[index]
        * (units - hp.UNITS_CENTRE - cal.offset_units[index])
        * hp.RAD_PER_UNIT
    )


# --- the bus ---------------------------------------------------------------------------------


@dataclass
class BusStats:
    frames_sent: int = 0
    replies: int = 0
    timeouts: int = 0
    echoes: int = 0  # our own transmissions read back on a single-wire bus
    unexpected_frames: int = 0  # valid frames that were neither an echo nor the awaited reply
    clipped_commands: int = 0  # joint commands limited to the joint's range
    skipped_commands: int = 0  # non-finite joint commands not sent
    io_errors: int = 0  # OSError from the port (unplugged USB adapter etc.)
    stalls: int = 0  # position reads far from a command whose move time was up


class HiwonderServoBus:
    """spibot.devices.ServoBus over a Hiwonder bus-servo serial line."""

    def __init__(
        self,
        port: SerialPortLike,
        config: HiwonderBusConfig | None = None,
        direction: Callable[[bool], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        """`direction(True)` before transmitting and `direction(False)` after (optional)."""
        self.config = config or HiwonderBusConfig()
        self.calibration = JointCalibration.from_config(self.config)
        self.stats = BusStats()
        self.decoder = hp.FrameDecoder()
        self._port = port
        self._direction = direction
        self._clock = clock
        self._recent_tx: deque[bytes] = deque(maxlen=64)
        n = len(JOINT_NAMES)
        self._commanded_units = np.full(n, np.nan)  # last MOVE_TIME_WRITE per joint
        self._move_done_t = np.zeros(n)  # when that move's time is up
        self.stalled = np.zeros(n, dtype=bool)  # latest position-error verdict per joint
        if direction is not None:
            direction(False)

    @classmethod
    def open(
        cls,
        config: HiwonderBusConfig | None = None,
        direction: Callable[[bool], None] | None = None,
    ) -> HiwonderServoBus:
        """Open the configured serial port with pyserial (also takes URLs such as loop://)."""
        import serial

        config = config or HiwonderBusConfig()
        port = serial.serial_for_url(
            config.port, baudrate=config.baud, timeout=config.serial_timeout_s
        )
        return cls(port, config, direction)

    def close(self) -> None:
        try:
            self._port.close()
        except OSError:
            self.stats.io_errors += 1

    # -- ServoBus ----------------------------------------------------------------------------

    def move(self, positions_rad: np.ndarray, move_time_s: float) -> None:
        """Send all 12 joints one MOVE_TIME_WRITE each, back to back (~10.4 ms on the wire)."""
        q = np.asarray(positions_rad, dtype=float)
        if q.shape != (len(JOINT_NAMES),):
            raise ValueError(f"positions_rad must have shape (12,), got {q.shape}")
        time_ms = int(np.clip(round(move_time_s * 1000.0), 0, hp.MOVE_TIME_MAX_MS))
        units, clipped = joints_to_units(q, self.calibration)
        self.stats.clipped_commands += int(clipped.sum())
        frames = []
        now = self._clock()
        for index, (servo_id, unit) in enumerate(zip(self.calibration.ids, units, strict=True)):
            if unit < 0:
                self.stats.skipped_commands += 1
                continue
            frames.append(hp.move_time_write(servo_id, int(unit), time_ms))
            # Every MOVE_TIME_WRITE restarts the servo's ramp from where it is (the same target
            # re-sent each tick never "finishes"), and it never beats its no-load speed.
            previous = self._commanded_units[index]
            travel = hp.UNITS_MAX if math.isnan(previous) else abs(unit - previous)
            duration = max(time_ms / 1000.0, travel / hp.MAX_SPEED_UNITS_PER_S)
            self._move_done_t[index] = now + duration
            self._commanded_units[index] = unit
        self._send(b"".join(frames), frames)

    def read_positions(self) -> np.ndarray | None:
        """All 12 joints (radians), ~70 ms: NaN where a servo did not answer, None if none did."""
        values = np.array([self._read_units(i) for i in range(len(JOINT_NAMES))], dtype=float)
        if np.all(np.isnan(values)):
            return None
        return units_to_joints(values, self.calibration)

    # -- cheaper / diagnostic reads ----------------------------------------------------------

    def read_position(self, index: int, timeout_s: float | None = None) -> float | None:
        """One joint's angle (radians), one ~6 ms round trip; None on timeout."""
        units = self._read_units(index, timeout_s)
        return None if math.isnan(units) else unit_to_joint(units, self.calibration, index)

    def read_voltage_v(self, index: int) -> float | None:
        frame = self._transact(self.calibration.ids[index], hp.Command.VIN_READ)
        return None if frame is None else hp.parse_vin_mv(frame) / 1000.0

    def read_supply_v(self) -> float | None:
        """spibot.devices.ServoBus: VIN_READ of the first servo (all share the pack)."""
        return self.read_voltage_v(0)

    def read_temperature_c(self, index: int) -> float | None:
        frame = self._transact(self.calibration.ids[index], hp.Command.TEMP_READ)
        return None if frame is None else float(hp.parse_temperature_c(frame))

    def read_led_error_alarms(self, index: int) -> hp.ServoError | None:
        """Which alarms flash the servo's LED (LED_ERROR_READ): its *configuration*.

        Not a live fault: the reply is the same whether or not the servo is stalled or hot
        (the protocol has no fault register). Use `stalled` / `stats.stalls` (position error),
        `read_temperature_c` and `read_voltage_v` for what is happening now.
        """
        frame = self._transact(self.calibration.ids[index], hp.Command.LED_ERROR_READ)
        return None if frame is None else hp.parse_led_error_alarms(frame)

    def read_vin_limit_mv(self, index: int) -> tuple[int, int] | None:
        """The servo's supply window (VIN_LIMIT_READ), mV."""
        frame = self._transact(self.calibration.ids[index], hp.Command.VIN_LIMIT_READ)
        return None if frame is None else hp.parse_vin_limit_mv(frame)

    def ensure_vin_limit(self, index: int, window_mv: tuple[int, int] | None = None) -> bool:
        """Write VIN_LIMIT (EEPROM) only if it differs from `window_mv`; True if it reads back."""
        window = window_mv or self.config.vin_limit_mv
        if self.read_vin_limit_mv(index) == tuple(window):
            return True
        servo_id = self.calibration.ids[index]
        request = hp.vin_limit_write(servo_id, window[0], window[1])
        self._send(request, [request])
        return self.read_vin_limit_mv(index) == tuple(window)

    def query(
        self, servo_id: int, command: hp.Command, timeout_s: float | None = None
    ) -> hp.Frame | None:
        """One parameterless read to any ID (the bring-up tools scan IDs with it)."""
        return self._transact(servo_id, command, timeout_s)

    def send_frames(self, frames: list[bytes]) -> None:
        """Write ready-made frames back to back (ID_WRITE, ANGLE_OFFSET_*, ...)."""
        self._send(b"".join(frames), frames)

    def set_torque(self, on: bool) -> None:
        """Torque on/off for all 12 (off = limp legs, e.g. before being lifted)."""
        frames = [hp.load_or_unload_write(i, on) for i in self.calibration.ids]
        self._send(b"".join(frames), frames)

    def stop(self) -> None:
        frames = [hp.move_stop(i) for i in self.calibration.ids]
        self._send(b"".join(frames), frames)

    # -- wire -------------------------------------------------------------------------------

    def _read_units(self, index: int, timeout_s: float | None = None) -> float:
        frame = self._transact(self.calibration.ids[index], hp.Command.POS_READ, timeout_s)
        if frame is None:
            return math.nan
        units = float(hp.parse_position(frame))
        stalled = hp.stalled_by_position(
            self._commanded_units[index],
            units,
            self._clock() >= self._move_done_t[index],
            self.config.stall_threshold_units,
        )
        self.stalled[index] = stalled
        self.stats.stalls += int(stalled)
        return units

    def _send(self, data: bytes, frames: list[bytes]) -> None:
        if not data:
            return
        try:
            if self._direction is not None:
                self._direction(True)
            self._port.write(data)
            # Wait until the bytes are on the wire before releasing the line to the servos.
            self._port.flush()
        except OSError:
            self.stats.io_errors += 1
            return
        finally:
            if self._direction is not None:
                self._direction(False)
        self.stats.frames_sent += len(frames)
        self._recent_tx.extend(frames)

    def _drain(self) -> None:
        """Decode and drop whatever is waiting (echoes of earlier writes, stray bytes)."""
        try:
            waiting = self._port.in_waiting
            data = self._port.read(waiting) if waiting else b""
        except OSError:
            self.stats.io_errors += 1
            return
        for frame in self.decoder.feed(data):
            self._classify_stray(frame)

    def _classify_stray(self, frame: hp.Frame) -> None:
        if frame.encode() in self._recent_tx:
            self.stats.echoes += 1
        else:
            self.stats.unexpected_frames += 1

    def _transact(
        self, servo_id: int, command: hp.Command, timeout_s: float | None = None
    ) -> hp.Frame | None:
        self._drain()
        request = hp.read_request(servo_id, command)
        self._send(request, [request])
        deadline = self._clock() + (self.config.reply_timeout_s if timeout_s is None else timeout_s)
        while True:
            try:
                waiting = self._port.in_waiting
                data = self._port.read(max(1, waiting))
            except OSError:
                self.stats.io_errors += 1
                return None
            reply = None
            for frame in self.decoder.feed(data):
                if reply is None and hp.is_reply_to(frame, servo_id, command):
                    reply = frame
                else:
                    self._classify_stray(frame)
            if reply is not None:
                self.stats.replies += 1
                return reply
            if self._clock() >= deadline:
                self.stats.timeouts += 1
                return None
