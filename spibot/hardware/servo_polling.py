"""PolledServoBus: the servo bus as the 50 Hz onboard loop sees it, with a bounded cost per tick.

The blocking `HiwonderServoBus.read_positions()` is 12 POS_READ round trips (~70 ms, HW) and,
with the bus silent, 12 reply timeouts (~0.26 s measured on a pty): one call ate 13 control
ticks, and a grasp waiting for positions called it every tick. This view keeps the ServoBus
protocol but spends at most one position read per call:

- `read_positions()` reads the next joint of a round-robin sweep (reply timeout
  `tick_reply_timeout_s`) and returns the 12 angles once a sweep is complete (NaN for joints
  that did not answer; None while the sweep is under way or if no joint answered). A sweep
  whose caller stopped asking for `sweep_stale_s` starts again, so one never mixes two moments;
- after `silent_after_timeouts` unanswered reads in a row the bus is *silent*: reads are then
  tried only once per `silent_probe_period_s` and `read_positions()` returns None at once;
- `read_supply_v()` returns the newest VIN, read from one servo (round-robin) at most once per
  `supply_read_period_s`, and not while the bus is silent;
- `health()` says what the bus is doing (ok, silent, garbage: bytes that decode to nothing)
  with the counters behind it, for the tick log and the STATUSTEXT the onboard loop sends.

`move()` is passed through (12 writes, ~10.4 ms on the wire at 115200 baud, HW).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from spibot.hardware.hiwonder_bus import JOINT_NAMES, HiwonderServoBus


@dataclass(frozen=True)
class BusHealth:
    """One look at the servo bus: `state` is ok | silent | garbage."""

    state: str
    replies: int
    timeouts: int
    garbage_bytes: int
    bad_checksums: int
    io_errors: int
    stalls: int
    answering: int  # joints that answered in the last complete sweep

    def to_dict(self) -> dict:
        return dict(self.__dict__)


class PolledServoBus:
    """spibot.devices.ServoBus over a HiwonderServoBus, one position read per call at most."""

    def __init__(self, bus: HiwonderServoBus, clock: Callable[[], float] = time.monotonic):
        self.bus = bus
        self.config = bus.config
        self._clock = clock
        n = len(JOINT_NAMES)
        self._sweep = np.full(n, np.nan)
        self._next = 0
        self._last_call: float | None = None
        self._consecutive_timeouts = 0
        self._last_probe = -math.inf
        self._answering = n
        self._garbage_mark = 0
        self._supply_v: float | None = None
        self._t_supply = -math.inf
        self._supply_index = 0

    # -- ServoBus ---------------------------------------------------------------------------

    def move(self, positions_rad: np.ndarray, move_time_s: float) -> None:
        self.bus.move(positions_rad, move_time_s)

    def read_positions(self) -> np.ndarray | None:
        """One POS_READ of the sweep; the 12 angles when the sweep completes, else None."""
        now = self._clock()
        if self._last_call is None or now - self._last_call > self.config.sweep_stale_s:
            self._restart_sweep()
        self._last_call = now
        if self.silent:
            if now - self._last_probe < self.config.silent_probe_period_s:
                return None
            self._last_probe = now
        index = self._next
        angle = self.bus.read_position(index, timeout_s=self.config.tick_reply_timeout_s)
        if angle is None:
            self._consecutive_timeouts += 1
        else:
            self._consecutive_timeouts = 0
            self._garbage_mark = self._junk()
        self._sweep[index] = math.nan if angle is None else angle
        self._next += 1
        if self._next < len(JOINT_NAMES):
            return None
        sweep = self._sweep.copy()
        self._restart_sweep()
        self._answering = int(np.isfinite(sweep).sum())
        return None if self._answering == 0 else sweep

    def read_supply_v(self) -> float | None:
        """The newest VIN (V); a fresh VIN_READ at most once per supply_read_period_s."""
        now = self._clock()
        if self.silent or now - self._t_supply < self.config.supply_read_period_s:
            return self._supply_v
        self._t_supply = now
        self._supply_v = self.bus.read_voltage_v(self._supply_index)
        self._supply_index = (self._supply_index + 1) % len(JOINT_NAMES)
        return self._supply_v

    # -- health -----------------------------------------------------------------------------

    @property
    def silent(self) -> bool:
        return self._consecutive_timeouts >= self.config.silent_after_timeouts

    def _junk(self) -> int:
        decoder = self.bus.decoder.stats
        return decoder.garbage_bytes + decoder.bad_checksums

    def health(self) -> BusHealth:
        """What the bus does now; `garbage` = no replies, but undecodable bytes since the last."""
        decoder = self.bus.decoder.stats
        state = "ok"
        if self.silent:
            state = "garbage" if self._junk() > self._garbage_mark else "silent"
        stats = self.bus.stats
        return BusHealth(
            state=state,
            replies=stats.replies,
            timeouts=stats.timeouts,
            garbage_bytes=decoder.garbage_bytes,
            bad_checksums=decoder.bad_checksums,
            io_errors=stats.io_errors,
            stalls=stats.stalls,
            answering=self._answering,
        )

    def close(self) -> None:
        self.bus.close()

    def _restart_sweep(self) -> None:
        self._sweep[:] = math.nan
        self._next = 0
