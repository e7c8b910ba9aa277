"""`/log` (`foxglove.Log`): the mission's events and the link's STATUSTEXT as log lines.

Foxglove's Log panel lists them with their level and source (`name`): `events` for the
records `McapLog.mark_event` also writes to `/events`, `robot` / `drone` for STATUSTEXT
texts a side sent (received by the other side).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from foxglove.messages import Log, LogLevel

from spibot.logs.log_clock import LogClock

LOG_TOPIC = "/log"
EVENTS_SOURCE = "events"

# Events that mean something went wrong; every other event is Info.
EVENT_LEVELS: dict[str, LogLevel] = {
    "sim_diverged": LogLevel.Error,
    "abort": LogLevel.Warning,
}


def mavlink_level(severity: int) -> LogLevel:
    """MAV_SEVERITY (0 emergency ... 7 debug) as a Foxglove log level."""
    if severity <= 2:
        return LogLevel.Fatal
    if severity == 3:
        return LogLevel.Error
    if severity == 4:
        return LogLevel.Warning
    return LogLevel.Info if severity <= 6 else LogLevel.Debug


def _value_text(value: Any) -> str:
    return f"{value:.3f}".rstrip("0").rstrip(".") if isinstance(value, float) else str(value)


def event_text(record: Mapping[str, Any]) -> str:
    """`kind key=value ...` of one event record (its time left out: the log line has it)."""
    fields = " ".join(f"{k}={_value_text(v)}" for k, v in record.items() if k not in ("t", "kind"))
    return f"{record.get('kind', 'event')} {fields}".rstrip()


def event_log(clock: LogClock, record: Mapping[str, Any]) -> Log:
    """The `/log` line of an `/events` record."""
    kind = str(record.get("kind", ""))
    return Log(
        timestamp=clock.timestamp(float(record.get("t", 0.0))),
        level=EVENT_LEVELS.get(kind, LogLevel.Info),
        message=event_text(record),
        name=EVENTS_SOURCE,
    )


def text_log(clock: LogClock, t: float, source: str, severity: int, text: str) -> Log:
    """The `/log` line of a STATUSTEXT `source` sent."""
    return Log(
        timestamp=clock.timestamp(t), level=mavlink_level(severity), message=text, name=source
    )
