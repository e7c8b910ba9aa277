"""The fault plan of a mission: which device fails, how, when and how badly (`faults:` in YAML).

A plan is a list of `FaultEvent`s, written by users in a `--config` file or a suite:

    faults:
      - {device: imu, kind: dead, start_s: 30}
      - {device: servo, leg: lf, kind: weak, after: ground, start_s: 2, severity: 0.4}
      - {device: wire, kind: snap, after: lift, start_s: 6}

Each event names a device and one of its kinds (`DEVICE_KINDS`), an onset (`start_s` after the
mission event `after`: `start` = t 0, `descent` the first lowering, `ground` the first
StartMission, `grasp` the robot's first closing stroke, `lift` and `stow` the drone's phases)
and an end (`duration_s`, or `end_s` with `after: start`; none = permanent). `severity` is the
kind's one knob (its meaning and default in `SEVERITY`); sensor kinds take the knobs of
`spibot.world.faults.FaultSpec` in `params`. What each kind models, and what the system is
expected to do about it: docs/faults.md. Everything here is pure data; the mission wires the
events to the simulated devices (spibot.experiments.mission.faults).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from spibot.config import FieldValueError, ParamsModel
from spibot.core.leg_geometry import LEG_NAMES
from spibot.world.faults import FaultSpec

FaultDevice = Literal[
    "us_front",
    "us_rear",
    "ultrasonics",
    "force",
    "imu",
    "servo",
    "servo_bus",
    "battery",
    "winch",
    "wire",
    "radio",
    "perception",
    "drone_position",
]
FaultTrigger = Literal["start", "descent", "ground", "grasp", "lift", "stow"]
TRIGGERS: tuple[str, ...] = ("start", "descent", "ground", "grasp", "lift", "stow")

SENSOR_KINDS = ("dead", "stuck", "garbage", "intermittent", "delayed", "bias", "drift", "slow")
SENSOR_DEVICES = ("us_front", "us_rear", "ultrasonics", "force", "imu")
DEVICE_KINDS: dict[str, tuple[str, ...]] = {
    **{device: SENSOR_KINDS for device in SENSOR_DEVICES},
    "servo": ("dead", "stalled", "weak", "slow"),
    "servo_bus": ("dead",),
    "battery": ("sag",),
    "winch": ("stall", "slip", "encoder_loss"),
    "wire": ("overload", "snap"),
    "radio": ("outage", "burst"),
    "perception": ("dead", "bias", "delayed"),
    "drone_position": ("gust", "glitch"),
}
# (device, kind) -> (default severity, what it means). Kinds not listed take no severity.
SEVERITY: dict[tuple[str, str], tuple[float, str]] = {
    ("servo", "weak"): (0.35, "fraction of the servo's stall torque left (0-1)"),
    ("servo", "slow"): (0.25, "fraction of the servo's no-load speed left (0-1)"),
    ("battery", "sag"): (0.6, "internal resistance of the 3S pack, ohm (healthy 0.05)"),
    ("winch", "slip"): (0.03, "speed the line slips out on the drum under load, m/s"),
    ("wire", "overload"): (400.0, "force the snag holds the robot down with, N"),
    ("radio", "burst"): (0.8, "packet loss during the burst (0-1)"),
    ("perception", "bias"): (0.15, "target position error, m (along the robot's y)"),
    ("perception", "delayed"): (1.0, "extra age of every detection, s"),
    ("drone_position", "gust"): (1.2, "peak horizontal push off station, m"),
    ("drone_position", "glitch"): (1.5, "position estimate jump, m (the drone flies it off)"),
}
SEVERITY_BOUNDS: dict[tuple[str, str], tuple[float, float]] = {
    ("servo", "weak"): (0.0, 1.0),
    ("servo", "slow"): (0.01, 1.0),
    ("battery", "sag"): (0.0, 5.0),
    ("winch", "slip"): (0.0, 0.5),
    ("wire", "overload"): (0.0, 5000.0),
    ("radio", "burst"): (0.0, 1.0),
    ("perception", "bias"): (0.0, 5.0),
    ("perception", "delayed"): (0.0, 10.0),
    ("drone_position", "gust"): (0.0, 10.0),
    ("drone_position", "glitch"): (0.0, 20.0),
}
UNARMED_S = 1e9  # onset of an event-triggered fault before its event


class FaultEvent(ParamsModel):
    """One fault of one device: its kind, onset, end and severity."""

    device: FaultDevice = Field(description="The device that fails (DEVICE_KINDS lists its kinds).")
    kind: str = Field(description="How it fails: one of DEVICE_KINDS[device].")
    leg: str | None = Field(
        None, description="device servo: the leg whose two servos fail (lf, lm, lr, rf, rm, rr)."
    )
    joint: Literal["coxa", "lift", "both"] = Field(
        "both", description="device servo: which of the leg's two servos fail."
    )
    after: FaultTrigger = Field(
        "start", description="Mission event the onset counts from (start = t 0)."
    )
    start_s: float = Field(0.0, ge=0.0, le=3600.0, description="Onset, s after `after`.")
    duration_s: float | None = Field(
        None, gt=0.0, le=3600.0, description="How long it lasts (s); None = until the end."
    )
    end_s: float | None = Field(
        None, gt=0.0, le=3600.0, description="End as a mission time (s); only with after: start."
    )
    severity: float | None = Field(
        None, description="The kind's knob (SEVERITY: meaning, default); None = the default."
    )
    params: dict[str, Any] = Field(
        default_factory=dict,
        description="Sensor kinds: FaultSpec knobs (drop_probability, mean_burst_len, delay_s, "
        "offset, drift_rate, rate_hz).",
    )

    @model_validator(mode="after")
    def _check(self) -> FaultEvent:
        kinds = DEVICE_KINDS[self.device]
        if self.kind not in kinds:
            raise FieldValueError(
                "kind", f"{self.kind!r} is not a fault of {self.device}; valid: {', '.join(kinds)}"
            )
        if self.device == "servo" and self.leg not in LEG_NAMES:
            raise FieldValueError("leg", f"a servo fault needs leg: one of {', '.join(LEG_NAMES)}")
        if self.device != "servo" and self.leg is not None:
            raise FieldValueError("leg", "only a servo fault names a leg")
        self._check_window()
        self._check_severity()
        if self.params and self.device not in SENSOR_DEVICES:
            raise FieldValueError("params", f"{self.device} takes no params (use severity)")
        if self.device in SENSOR_DEVICES:
            self.sensor_spec()  # a bad knob fails here, naming it
        return self

    def _check_window(self) -> None:
        if self.end_s is not None:
            if self.after != "start":
                raise FieldValueError("end_s", "end_s is a mission time: use duration_s with after")
            if self.duration_s is not None:
                raise FieldValueError("end_s", "give duration_s or end_s, not both")
            if self.end_s <= self.start_s:
                raise FieldValueError("end_s", "end_s must be later than start_s")

    def _check_severity(self) -> None:
        key = (self.device, self.kind)
        if self.severity is None:
            return
        if key not in SEVERITY:
            raise FieldValueError("severity", f"{self.device} {self.kind} takes no severity")
        lo, hi = SEVERITY_BOUNDS[key]
        if not lo <= self.severity <= hi:
            raise FieldValueError(
                "severity", f"{self.severity} outside [{lo}, {hi}] ({SEVERITY[key][1]})"
            )

    @property
    def level(self) -> float:
        """The severity, or the kind's default (0 for kinds without one)."""
        if self.severity is not None:
            return float(self.severity)
        return SEVERITY.get((self.device, self.kind), (0.0, ""))[0]

    @property
    def length_s(self) -> float | None:
        """How long the fault lasts once it begins (None: to the end of the mission)."""
        if self.end_s is not None:
            return self.end_s - self.start_s
        return self.duration_s

    @property
    def name(self) -> str:
        """device[:leg] kind, e.g. 'servo:lf weak' (reports, texts)."""
        device = f"servo:{self.leg}" if self.device == "servo" else self.device
        return f"{device} {self.kind}"

    def sensor_spec(self) -> FaultSpec:
        """The sensor FaultSpec of a sensor fault (unarmed if its onset is an event)."""
        start = self.start_s if self.after == "start" else UNARMED_S
        end = None
        if self.after == "start" and self.length_s is not None:
            end = self.start_s + self.length_s
        data = {"kind": self.kind, "start_s": start, "end_s": end, **self.params}
        try:
            return FaultSpec.model_validate(data)
        except ValueError as error:
            raise FieldValueError("params", str(error).splitlines()[-1].strip()) from None


def check_plan(events: list[FaultEvent]) -> list[FaultEvent]:
    """A plan whose events do not fight over one device (one fault per sensor, leg, device)."""
    seen: dict[str, int] = {}
    for i, event in enumerate(events):
        keys = [event.device if event.device != "servo" else f"servo:{event.leg}"]
        if event.device == "ultrasonics":
            keys = ["us_front", "us_rear"]
        if event.device in ("us_front", "us_rear"):
            keys = [event.device]
        for key in keys:
            if key in seen:
                raise FieldValueError(
                    f"faults.{i}.device",
                    f"{key} already fails in faults.{seen[key]} (one fault each)",
                )
            seen[key] = i
    return events


class ArmedFault:
    """A fault event with its onset resolved: `arm(t_event)` when its `after` event happens.

    Faults counted from `start` are armed at construction. `active(t)` on [t_on, t_off).
    """

    def __init__(self, event: FaultEvent) -> None:
        self.event = event
        self.t_on = UNARMED_S
        self.t_off: float | None = None
        if event.after == "start":
            self.arm(0.0)

    @property
    def armed(self) -> bool:
        return self.t_on < UNARMED_S

    def arm(self, t_event: float) -> None:
        """The `after` event happened at t_event: the fault begins start_s later."""
        self.t_on = t_event + self.event.start_s
        length = self.event.length_s
        self.t_off = None if length is None else self.t_on + length

    def active(self, t: float) -> bool:
        return self.t_on <= t and (self.t_off is None or t < self.t_off)

    def since(self, t: float) -> float:
        """Time since the onset (negative before it)."""
        return t - self.t_on
