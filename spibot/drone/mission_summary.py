"""What the drone's mission manager believes at the end (or at any moment) of a mission."""

from __future__ import annotations

from dataclasses import dataclass, field

from spibot.core.constants import GRAVITY_MPS2
from spibot.drone.phases import Outcome, Phase


@dataclass(frozen=True)
class MissionSummary:
    """The manager's view of the mission; `to_dict()` is the plain-JSON form in the report."""

    state: Phase | None
    outcome: Outcome | None
    claimed_success: bool
    attempts: int
    retries: int
    retry_reasons: tuple[str, ...]
    hanging_load_n: float | None  # calibrated in flight; None if the calibration failed
    verified_load_n: float | None  # the lift's median load, if it verified the target
    times: dict[str, tuple[float, ...]]  # event name -> times of that event, in order
    drop_points: tuple[tuple[float, float], ...]
    target_poses_sent: int
    max_line_speed_cmd_mps: float
    line_speed_limit_mps: float
    transitions: tuple[dict, ...]  # {"t", "from", "to", "reason"} per phase change
    mission_id: int = 0  # the id every command of this mission run carried
    link_losses: tuple[dict, ...] = ()  # LinkLossEvent.to_dict() per loss of the robot's link
    ignored_commands: dict[str, int] = field(default_factory=dict)  # out of scope, by type
    longest_link_silence_s: float = 0.0  # longest time nothing was heard from the robot

    @property
    def robot_mass_est_kg(self) -> float | None:
        return self.hanging_load_n / GRAVITY_MPS2 if self.hanging_load_n is not None else None

    @property
    def first_descent_start_t(self) -> float | None:
        descents = self.times["descent_start"]
        return descents[0] if descents else None

    def to_dict(self) -> dict:
        """Plain JSON-serialisable data, keys in the report's order."""
        return {
            "state": self.state.value if self.state else None,
            "outcome": self.outcome.value if self.outcome else None,
            "claimed_success": self.claimed_success,
            "attempts": self.attempts,
            "retries": self.retries,
            "retry_reasons": list(self.retry_reasons),
            "hanging_load_n": self.hanging_load_n,
            "robot_mass_est_kg": self.robot_mass_est_kg,
            "verified_load_n": self.verified_load_n,
            "first_descent_start_t": self.first_descent_start_t,
            "times": {key: list(values) for key, values in self.times.items()},
            "drop_points": [list(p) for p in self.drop_points],
            "target_poses_sent": self.target_poses_sent,
            "max_line_speed_cmd_mps": self.max_line_speed_cmd_mps,
            "line_speed_limit_mps": self.line_speed_limit_mps,
            "transitions": list(self.transitions),
            "mission_id": self.mission_id,
            "link_losses": [dict(event) for event in self.link_losses],
            "ignored_commands": dict(self.ignored_commands),
            "longest_link_silence_s": self.longest_link_silence_s,
        }
