"""Sensor fault injection in the style of PX4's `failure <component> <type>` command.

A `FaultSpec` says what goes wrong with one sensor and when; a `FaultInjector` applies it to
the stream of readings that sensor produces. The injector is pure (no MuJoCo, no I/O) and
seeded, so a fault campaign is reproducible. Sensor adapters decide what a dropped reading
means for their device (an HC-SR04 driver sees "no echo", an I2C sensor delivers nothing).

Kinds (PX4 names in brackets):
- `ok`: readings pass unchanged.
- `dead` [off]: from `start_s` on every reading is dropped.
- `stuck` [stuck]: the last value seen before the onset is repeated forever.
- `garbage` [garbage]: values are replaced by random values from the adapter's generator.
- `intermittent` [intermittent]: readings are dropped at random, in bursts (a two-state
  Markov chain whose long-run drop fraction is `drop_probability`).
- `delayed` [delayed]: each reading carries the value the sensor measured `delay_s` earlier
  (stale data under a fresh timestamp, as a lagging driver would deliver it).
- `bias` [wrong]: a constant offset is added to every number of the reading (`offset`: one
  value for all, or one per number in reading order, e.g. 3 accel + 3 gyro for the IMU).
- `drift`: the offset grows linearly from the onset, `drift_rate` per second (per number),
  as a gyro bias that walks off with temperature.
- `slow` [slow]: the sensor delivers at most `rate_hz` readings per second (a driver stuck in
  a retry loop, an I2C bus clocked down); the others are dropped.
A fault is active on [start_s, end_s); `end_s=None` makes it permanent. A fault whose onset is
an event of the mission (spibot.world.fault_plan) is built unarmed and `arm(t)`ed when it
happens.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from spibot.config import ParamsModel

FaultKind = Literal[
    "ok", "dead", "stuck", "garbage", "intermittent", "delayed", "bias", "drift", "slow"
]
NEVER_S = 1e9  # the onset of a fault not armed yet (its event has not happened)


class _Dropped:
    """Marker for a reading the fault swallowed (distinct from a legitimate None value)."""

    _instance: _Dropped | None = None

    def __new__(cls) -> _Dropped:
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "DROPPED"


DROPPED = _Dropped()


class FaultSpec(ParamsModel):
    """One sensor's fault: its kind, when it starts and ends, and its knobs."""

    kind: FaultKind = Field("ok", description="Fault type (PX4 failure-injection vocabulary).")
    start_s: float = Field(0.0, ge=0.0, description="Sim time the fault begins (s).")
    end_s: float | None = Field(
        None, description="Sim time the fault ends (s); None = permanent (PX4 default)."
    )
    drop_probability: float = Field(
        0.3,
        ge=0.0,
        lt=1.0,
        description="intermittent: long-run fraction of readings dropped (est., a loose "
        "connector).",
    )
    mean_burst_len: float = Field(
        3.0,
        ge=1.0,
        description="intermittent: mean number of consecutive dropped readings (est.; "
        "connector faults come in bursts, 1 = independent drops).",
    )
    delay_s: float = Field(
        0.5, ge=0.0, description="delayed: age of the value delivered (s) (est.)."
    )
    offset: list[float] = Field(
        default_factory=lambda: [0.0],
        min_length=1,
        description="bias: offset added to each number of a reading (one value for all, or "
        "one per number: the IMU's 3 accel m/s^2 then 3 gyro rad/s).",
    )
    drift_rate: list[float] = Field(
        default_factory=lambda: [0.0],
        min_length=1,
        description="drift: offset growth per second since the onset (same layout as offset).",
    )
    rate_hz: float = Field(
        2.0, gt=0.0, le=1000.0, description="slow: most readings delivered per second."
    )

    @model_validator(mode="after")
    def _check_window(self) -> FaultSpec:
        if self.end_s is not None and self.end_s <= self.start_s:
            raise ValueError("end_s must be later than start_s")
        if self.drop_probability / (self.mean_burst_len * (1.0 - self.drop_probability)) > 1:
            raise ValueError("mean_burst_len too short for this drop_probability")
        return self

    def active(self, t: float) -> bool:
        if self.kind == "ok" or t < self.start_s:
            return False
        return self.end_s is None or t < self.end_s

    def arm(self, t: float, duration_s: float | None) -> None:
        """Set the onset of an event-triggered fault now (t) and its end (None: permanent).

        In place, so every injector holding this spec sees it (no validation: t >= 0 and a
        positive duration are checked by the fault plan).
        """
        object.__setattr__(self, "start_s", float(t))
        end = None if duration_s is None else float(t) + float(duration_s)
        object.__setattr__(self, "end_s", end)


class SensorFaults(ParamsModel):
    """Fault specs for every robot sensor (all `ok` by default)."""

    us_front: FaultSpec = Field(default_factory=FaultSpec, description="Front HC-SR04.")
    us_rear: FaultSpec = Field(default_factory=FaultSpec, description="Rear HC-SR04.")
    force: FaultSpec = Field(default_factory=FaultSpec, description="FSR402 + ADC chain.")
    imu: FaultSpec = Field(default_factory=FaultSpec, description="MPU6050 (accel and gyro).")


class FaultInjector:
    """Applies one `FaultSpec` to the readings of one sensor, in time order.

    `apply(t, value)` returns the value to deliver, or `DROPPED`. `garbage(rng)` makes a
    random value of the sensor's type; it is only called for the `garbage` kind.
    """

    def __init__(
        self,
        spec: FaultSpec | None,
        rng: np.random.Generator,
        garbage: Callable[[np.random.Generator], object] | None = None,
    ) -> None:
        self.spec = spec if spec is not None else FaultSpec()
        self._rng = rng
        self._garbage = garbage
        self._last_good: object = DROPPED  # newest value seen while the fault was inactive
        self._stuck_value: object = DROPPED
        self._history: deque[tuple[float, object]] = deque()
        self._in_burst = False
        self._t_slow: float | None = None  # when `slow` last let a reading through
        if self.spec.kind == "garbage" and garbage is None:
            raise ValueError("a garbage fault needs a garbage value generator")

    def apply(self, t: float, value: object) -> object:
        spec = self.spec
        if spec.kind == "delayed":
            # Keep the history even before onset, so the delay is real from its first instant.
            self._history.append((t, value))
            while len(self._history) > 1 and self._history[1][0] <= t - spec.delay_s:
                self._history.popleft()
        if not spec.active(t):
            self._last_good = value
            self._stuck_value = DROPPED
            self._in_burst = False
            return value
        if spec.kind == "dead":
            return DROPPED
        if spec.kind == "stuck":
            if self._stuck_value is DROPPED:
                # Latch at onset; a sensor that never produced a value sticks at its first one.
                self._stuck_value = value if self._last_good is DROPPED else self._last_good
            return self._stuck_value
        if spec.kind == "garbage":
            assert self._garbage is not None
            return self._garbage(self._rng)
        if spec.kind == "intermittent":
            return DROPPED if self._step_burst() else value
        if spec.kind == "delayed":
            t_old, old = self._history[0]
            return old if t_old <= t - spec.delay_s else DROPPED
        if spec.kind == "bias":
            return offset_numbers(value, spec.offset, 1.0)
        if spec.kind == "drift":
            return offset_numbers(value, spec.drift_rate, t - spec.start_s)
        if spec.kind == "slow":
            if self._t_slow is not None and t - self._t_slow < 1.0 / spec.rate_hz - 1e-9:
                return DROPPED
            self._t_slow = t
            return value
        return value

    def _step_burst(self) -> bool:
        """Gilbert-style two-state chain: stationary drop fraction p, mean burst length b."""
        p = self.spec.drop_probability
        p_exit = 1.0 / self.spec.mean_burst_len
        p_enter = p * p_exit / (1.0 - p)
        u = self._rng.random()
        self._in_burst = u >= p_exit if self._in_burst else u < p_enter
        return self._in_burst


def offset_numbers(value: object, offsets: list[float], scale: float) -> object:
    """`value` (a number, or a tuple of numbers or of tuples of numbers) + offsets * scale.

    One offset applies to every number; otherwise offsets[i] to the i-th number in reading
    order. None (no echo) and other values pass unchanged; ints stay ints (ADC counts).
    """
    if value is None or value is DROPPED:
        return value
    index = 0

    def shift(x: object) -> object:
        nonlocal index
        if isinstance(x, tuple):
            return tuple(shift(v) for v in x)
        if isinstance(x, bool) or not isinstance(x, int | float):
            return x
        k = offsets[0] if len(offsets) == 1 else offsets[min(index, len(offsets) - 1)]
        index += 1
        out = x + k * scale
        return int(round(out)) if isinstance(x, int) else float(out)

    return shift(value)
