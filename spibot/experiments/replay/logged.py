"""What a replay reads from a mission's log.mcap: which mission, its states, captions, truth.

- `/events` `mission_start`: the scenario and seed (the world is rebuilt from them) and the
  planner;
- `/sim/state`: the MuJoCo state about 30 times a second (`spibot.experiments.replay.state`);
- `/robot/tick` (mode, action) and `/drone/state` (phase, attempt): the caption of each frame;
- `/truth`: the ground truth at 10 Hz, to check a replay against.

A log cut short by a crash reads up to its last complete chunk (`spibot.logs.mcap_log.read_log`).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from spibot.config import ConfigError
from spibot.experiments.replay.state import SIM_STATE_TOPIC, SimState
from spibot.logs.mcap_log import EVENTS_TOPIC, read_log

TOPICS = [EVENTS_TOPIC, SIM_STATE_TOPIC, "/robot/tick", "/drone/state", "/truth"]


class ReplayError(ConfigError):
    """The log cannot be replayed (missing, not an MCAP, no /sim/state, ...): one line why."""


@dataclass
class Track:
    """A value that holds from its time stamp until the next one (captions)."""

    times: list[float] = field(default_factory=list)
    values: list[str] = field(default_factory=list)

    def add(self, t: float, value: str) -> None:
        if not self.values or self.values[-1] != value:
            self.times.append(t)
            self.values.append(value)

    def at(self, t: float) -> str | None:
        i = bisect.bisect_right(self.times, t) - 1
        return self.values[i] if i >= 0 else None


@dataclass
class LoggedMission:
    """The parts of one mission log a replay uses, in time order."""

    path: Path
    scenario: str
    seed: int
    planner: str | None
    states: list[SimState]
    truth: list[dict[str, Any]]
    robot: Track = field(default_factory=Track)
    drone: Track = field(default_factory=Track)
    _times: list[float] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.states.sort(key=lambda s: s.t)
        self._times = [s.t for s in self.states]

    @property
    def t_first(self) -> float:
        return self.states[0].t

    @property
    def t_last(self) -> float:
        return self.states[-1].t

    def state_at(self, t: float) -> SimState:
        """The last logged state at or before t (the first one before the log starts)."""
        i = bisect.bisect_right(self._times, t + 1e-9) - 1
        return self.states[max(i, 0)]

    def caption(self, t: float) -> list[str]:
        """The frame caption at t: time, the drone's phase, the robot's mode and action."""
        parts = [f"t {t:6.2f} s"]
        if (drone := self.drone.at(t)) is not None:
            parts.append(f"drone: {drone}")
        if (robot := self.robot.at(t)) is not None:
            parts.append(f"robot: {robot}")
        return ["   ".join(parts)]


def _mission_start(path: Path, payload: dict[str, Any]) -> tuple[str, int, str | None]:
    try:
        return str(payload["scenario"]), int(payload["seed"]), payload.get("planner")
    except (KeyError, TypeError, ValueError) as error:
        raise ReplayError(f"{path}: its mission_start event has no scenario and seed") from error


def read_logged_mission(path: Path) -> LoggedMission:
    """Read a mission log; ReplayError when it is missing, unreadable or lacks /sim/state."""
    path = Path(path)
    if not path.is_file():
        raise ReplayError(f"{path}: no such log file")
    start: tuple[str, int, str | None] | None = None
    states: list[SimState] = []
    truth: list[dict[str, Any]] = []
    robot, drone = Track(), Track()
    try:
        for topic, t, payload in read_log(path, topics=TOPICS):
            if topic == SIM_STATE_TOPIC:
                states.append(SimState.from_message(payload, t))
            elif topic == "/robot/tick":
                robot.add(t, f"{payload.get('mode')} / {payload.get('action')}")
            elif topic == "/drone/state":
                drone.add(t, f"{payload.get('phase')} (attempt {payload.get('attempt')})")
            elif topic == "/truth":
                truth.append({"t": t, **payload})
            elif payload.get("kind") == "mission_start" and start is None:
                start = _mission_start(path, payload)
    except (OSError, ValueError, KeyError) as error:
        raise ReplayError(f"{path}: not a readable mission log ({error})") from error
    if start is None:
        raise ReplayError(f"{path}: no mission_start event (is it a spibot mission log?)")
    if not states:
        raise ReplayError(
            f"{path}: no {SIM_STATE_TOPIC} messages; the log predates replay support "
            "(run the mission again to record them)"
        )
    return LoggedMission(path, *start, states=states, truth=truth, robot=robot, drone=drone)
