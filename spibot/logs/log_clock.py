"""Log time: mission seconds written as Unix nanoseconds from a chosen epoch.

Every message's log_time = publish_time = epoch + t, so Foxglove shows wall-clock dates (a
simulated mission starts at the run's wall-clock time unless `--log-epoch` fixes it) while
readers get the mission's own seconds back with `seconds()`. Epoch 0 keeps the plain
t-in-nanoseconds of earlier files. The file records its epoch (MCAP metadata `spibot.log`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

from foxglove.messages import Timestamp

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class LogClock:
    """Converts mission time t (s) to log stamps (Unix ns) and back."""

    epoch_ns: int = 0

    @classmethod
    def from_unix_s(cls, epoch_unix_s: float) -> LogClock:
        """An epoch given in Unix seconds (e.g. time.time()); whole nanoseconds, no float drift."""
        if not math.isfinite(epoch_unix_s) or epoch_unix_s < 0:
            raise ValueError(f"log epoch must be a finite Unix time >= 0, got {epoch_unix_s!r}")
        whole = math.floor(epoch_unix_s)
        return cls(whole * NS_PER_S + round((epoch_unix_s - whole) * NS_PER_S))

    @classmethod
    def from_datetime(cls, epoch: datetime) -> LogClock:
        """An epoch given as a zone-aware datetime (exact to its microsecond)."""
        if epoch.tzinfo is None:
            raise ValueError("log epoch needs a time zone (e.g. 2025-06-01T12:00:00Z)")
        micros = (epoch - datetime(1970, 1, 1, tzinfo=UTC)) // timedelta(microseconds=1)
        if micros < 0:
            raise ValueError(f"log epoch must not be before 1970, got {epoch.isoformat()}")
        return cls(micros * 1000)

    def stamp_ns(self, t: float) -> int:
        """The log time of mission time t (never before the epoch)."""
        return self.epoch_ns + max(0, int(t * 1e9))

    def seconds(self, stamp_ns: int) -> float:
        """Mission seconds of a log stamp."""
        return (stamp_ns - self.epoch_ns) / 1e9

    def timestamp(self, t: float) -> Timestamp:
        """The Foxglove `Timestamp` of mission time t (for the messages' own stamp fields)."""
        sec, nsec = divmod(self.stamp_ns(t), NS_PER_S)
        return Timestamp(sec, nsec)
