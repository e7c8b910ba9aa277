"""What a mission leaves behind for its report, recorded tick by tick.

The action timeline (one label per tick, merged into segments), the robot's ground-truth
trajectory and its own estimate sampled at `trajectory_rate_hz`, the messages it sent, the
action switches in the ground phase, and when each attempt started and grasped.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from spibot.robot.runtime import Mode, TickRecord
from spibot.sim.world import SimWorld, Truth


def timeline_label(mode: str, action: str) -> str:
    """The label of a tick on the action timeline: the mode when it overrides the planner."""
    if mode == Mode.RETRIEVING:
        return "retrieving"
    if mode == Mode.RETRY_WAIT:
        return "retry"
    return action


def action_segments(labels: list[tuple[float, str, int]], t_end: float) -> list[dict]:
    """(t, label, attempt) per tick -> runs of one label within one attempt."""
    out: list[dict] = []
    for t, label, attempt in labels:
        if out and out[-1]["action"] == label and out[-1]["attempt"] == attempt:
            continue
        if out:
            out[-1]["t_end"] = t
        out.append({"action": label, "t_start": t, "t_end": t_end, "attempt": attempt})
    return out


@dataclass
class MissionRecorder:
    """Call `on_tick` every tick, then `sample` (which says when it took a trajectory sample)."""

    trajectory_rate_hz: float
    labels: list[tuple[float, str, int]] = field(default_factory=list)
    trajectory: list[list[float]] = field(default_factory=list)
    estimate: list[list[float]] = field(default_factory=list)
    robot_events: list[dict] = field(default_factory=list)
    action_switches: int = 0
    ground_ticks: int = 0
    max_tilt_on_ground_rad: float = 0.0
    start_times: dict[int, float] = field(default_factory=dict)
    grasp_times: dict[int, float] = field(default_factory=dict)
    _last_ground_action: str | None = None
    _t_next_sample: float = 0.0

    def on_tick(self, t: float, record: TickRecord, attempt: int) -> str:
        """Record the tick's label, messages and ground-phase switches; returns the label."""
        label = timeline_label(record.mode, record.action)
        self.labels.append((t, label, attempt))
        if "StartMission" in record.received and attempt not in self.start_times:
            self.start_times[attempt] = t
        for name in record.sent:
            if name == "GraspConfirmed":
                self.grasp_times[attempt] = t
            if name != "RobotStatus":
                self.robot_events.append({"t": t, "sent": name, "attempt": attempt})
        if record.mode == Mode.GROUND:
            self.ground_ticks += 1
            if self._last_ground_action is not None and record.action != self._last_ground_action:
                self.action_switches += 1
            self._last_ground_action = record.action
        else:
            self._last_ground_action = None
        return label

    def sample(self, t: float, record: TickRecord, world: SimWorld) -> Truth | None:
        """At the trajectory rate: the truth and the estimate; returns the truth it sampled."""
        if t < self._t_next_sample:
            return None
        self._t_next_sample += 1.0 / self.trajectory_rate_hz
        truth = world.truth()
        x, y, yaw = truth.robot_in_target
        self.trajectory.append([round(t, 3), round(x, 4), round(y, 4), round(yaw, 4)])
        state = record.state
        if state["mission_started"]:
            self.estimate.append(
                [round(t, 3), round(state["distance_m"], 4), round(state["heading_error_rad"], 4)]
            )
            if record.mode == Mode.GROUND:
                self.max_tilt_on_ground_rad = max(self.max_tilt_on_ground_rad, truth.robot_tilt_rad)
        return truth

    def ground_time_s(self, attempt: int) -> float | None:
        """StartMission to GraspConfirmed of `attempt` (None if it did not get both)."""
        if attempt in self.grasp_times and attempt in self.start_times:
            return self.grasp_times[attempt] - self.start_times[attempt]
        return None
