"""The named fault types of the faults campaign: one plan each, and what it is expected to do.

`FAULT_TYPES[name]` is a `FaultType`: the plan (a list of `FaultEvent`), whether the design is
meant to survive it (`tolerated`: the success goal applies; otherwise a safe abort is the
goal), whether it is a drone fault (then the ship deck joins the paper's sites) and the
devices whose report counts as its detection. docs/faults.md is the table of these.
"""

from __future__ import annotations

from dataclasses import dataclass

from spibot.world.fault_plan import FaultEvent

PAPER_SITES: tuple[str, ...] = ("pontoon", "grass", "coastal_mats")
DRONE_EXTRA_SITES: tuple[str, ...] = ("ship_deck",)


@dataclass(frozen=True)
class FaultType:
    """One row of the faults campaign."""

    name: str
    events: tuple[FaultEvent, ...]
    tolerated: bool  # the design should still retrieve the case
    drone_fault: bool = False  # drone-side: flown on the ship deck too
    detect_devices: tuple[str, ...] = ()  # reported devices that count as detecting it

    def sites(self) -> tuple[str, ...]:
        return PAPER_SITES + (DRONE_EXTRA_SITES if self.drone_fault else ())


def _ev(**kwargs: object) -> FaultEvent:
    return FaultEvent.model_validate(kwargs)


def _type(
    name: str, tolerated: bool, detect: tuple[str, ...], *events: FaultEvent, drone: bool = False
) -> FaultType:
    return FaultType(name, tuple(events), tolerated, drone, detect)


_IMU_BIAS = [0.6, -0.4, 0.0, 0.01, -0.01, 0.0]  # m/s^2 (~3.5 deg of tilt), rad/s
_IMU_DRIFT = [0.0, 0.0, 0.0, 0.002, 0.002, 0.004]  # rad/s per s (thermal walk, exaggerated)

FAULT_TYPES: dict[str, FaultType] = {
    t.name: t
    for t in (
        _type("us_front_dead", True, ("us_front",), _ev(device="us_front", kind="dead")),
        _type("us_rear_dead", True, ("us_rear",), _ev(device="us_rear", kind="dead")),
        _type(
            "ultrasonics_dead",
            False,
            ("ultrasonics", "us_front", "us_rear"),
            _ev(device="ultrasonics", kind="dead"),
        ),
        _type("fsr_dead", True, ("force",), _ev(device="force", kind="dead")),
        _type("fsr_stuck", True, ("force",), _ev(device="force", kind="stuck", start_s=20)),
        _type("imu_dead", False, ("imu",), _ev(device="imu", kind="dead", start_s=20)),
        _type(
            "imu_bias",
            True,
            ("imu",),
            _ev(device="imu", kind="bias", params={"offset": _IMU_BIAS}),
        ),
        _type(
            "imu_drift",
            True,
            ("imu",),
            _ev(device="imu", kind="drift", params={"drift_rate": _IMU_DRIFT}),
        ),
        _type("leg_dead", False, ("servo",), _ev(device="servo", leg="lm", kind="dead")),
        _type(
            "leg_stalled",
            False,
            ("servo",),
            _ev(device="servo", leg="rf", kind="stalled", after="ground", start_s=3),
        ),
        _type("leg_weak", True, ("servo",), _ev(device="servo", leg="lf", kind="weak")),
        _type("leg_slow", True, ("servo",), _ev(device="servo", leg="rr", kind="slow")),
        _type(
            "servo_bus_dead",
            False,
            ("servo_bus",),
            _ev(device="servo_bus", kind="dead", after="ground", start_s=4),
        ),
        _type("battery_sag", False, ("battery", "servo"), _ev(device="battery", kind="sag")),
        _type(
            "winch_stall_lowering",
            False,
            ("winch",),
            _ev(device="winch", kind="stall", after="descent", start_s=8),
            drone=True,
        ),
        _type("winch_slip", True, ("winch",), _ev(device="winch", kind="slip"), drone=True),
        _type(
            "winch_encoder_loss",
            False,
            ("winch",),
            _ev(device="winch", kind="encoder_loss", after="ground", start_s=5),
            drone=True,
        ),
        _type(
            "wire_overload",
            False,
            ("wire",),
            _ev(device="wire", kind="overload", after="lift", start_s=0),
            drone=True,
        ),
        _type(
            "wire_snap_lift",
            False,
            ("wire",),
            _ev(device="wire", kind="snap", after="lift", start_s=6),
            drone=True,
        ),
        _type(
            "radio_outage_grasp",
            True,
            ("radio",),
            _ev(device="radio", kind="outage", after="grasp", start_s=0, duration_s=10),
        ),
        _type(
            "radio_burst",
            True,
            ("radio",),
            _ev(device="radio", kind="burst", after="ground", start_s=0, duration_s=20),
        ),
        _type(
            "perception_dropout",
            True,
            ("perception",),
            _ev(device="perception", kind="dead", after="ground", start_s=2, duration_s=4),
            drone=True,
        ),
        _type(
            "perception_bias",
            True,
            ("perception",),
            _ev(device="perception", kind="bias", after="ground"),
            drone=True,
        ),
        _type(
            "perception_late",
            True,
            ("perception",),
            _ev(device="perception", kind="delayed", after="ground"),
            drone=True,
        ),
        _type(
            "drone_gust",
            False,
            ("drone_position",),
            _ev(device="drone_position", kind="gust", after="ground", start_s=4, duration_s=6),
            drone=True,
        ),
        _type(
            "drone_glitch",
            False,
            ("drone_position",),
            _ev(device="drone_position", kind="glitch", after="ground", start_s=4, duration_s=5),
            drone=True,
        ),
    )
}


def fault_type(name: str) -> FaultType:
    """The named fault type; KeyError listing the names."""
    try:
        return FAULT_TYPES[name]
    except KeyError:
        raise KeyError(f"unknown fault type {name!r}; known: {', '.join(FAULT_TYPES)}") from None
