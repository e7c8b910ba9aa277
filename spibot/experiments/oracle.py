"""Oracle lower bound on a mission's ground time: turn in place, walk straight, grasp.

With the tripod gait the forward and yaw strides share one coxa amplitude
(|v|/v_max + |omega|/omega_max <= 1, spibot.core.gait.clip_command): a differential drive with
bounded wheel speeds, for which turning in place and then driving straight is time-optimal to
reach a point (Balkcom & Mason 2002). So from a pose with heading error theta at distance d,
no controller can grasp sooner than |theta| / omega_max + d / v_max + grasp time, where the
grasp time is the behaviours' settle + close + judge waits. Stride ramps and perception delays
are ignored, which only makes the bound lower (still a bound).

`mission_oracle(report)` picks the pose the successful attempt really started from (see its
docstring) and returns the bound in seconds; `ground_time_s / oracle_s` is the ratio to the
physical limit reported by campaigns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from spibot.core.angles import wrap_angle
from spibot.core.gait import GaitParams, max_forward_speed_mps, max_yaw_rate_radps
from spibot.robot.behaviours import BehaviourParams


def grasp_time_s(behaviour: BehaviourParams | None = None) -> float:
    """Stop-and-settle + closing stroke + settle + confirming reads of the grasp behaviour."""
    b = behaviour or BehaviourParams()
    confirm = (b.grasp_confirm_reads - 1) * b.grasp_confirm_interval_s
    return b.stop_before_grasp_s + b.grasp_close_time_s + b.grasp_settle_s + confirm


@dataclass(frozen=True)
class OracleBound:
    """The bound and its parts (s); the pose it was computed from (target frame)."""

    total_s: float
    turn_s: float
    walk_s: float
    grasp_s: float
    distance_m: float
    heading_error_rad: float
    source: str

    def to_dict(self) -> dict:
        return {
            "oracle_s": round(self.total_s, 4),
            "turn_s": round(self.turn_s, 4),
            "walk_s": round(self.walk_s, 4),
            "grasp_s": round(self.grasp_s, 4),
            "distance_m": round(self.distance_m, 4),
            "heading_error_rad": round(self.heading_error_rad, 4),
            "source": self.source,
        }


def oracle_bound(
    robot_xy: tuple[float, float],
    robot_yaw: float,
    target_xy: tuple[float, float],
    behaviour: BehaviourParams | None = None,
    source: str = "pose",
) -> OracleBound:
    """Turn-then-walk-then-grasp time from a robot pose to the target centre (any frame)."""
    b = behaviour or BehaviourParams()
    dx, dy = target_xy[0] - robot_xy[0], target_xy[1] - robot_xy[1]
    distance = math.hypot(dx, dy)
    heading_error = wrap_angle(math.atan2(dy, dx) - robot_yaw) if distance > 0 else 0.0
    gait: GaitParams = b.gait
    turn = abs(heading_error) / max_yaw_rate_radps(gait)
    walk = distance / max_forward_speed_mps(gait)
    grasp = grasp_time_s(b)
    return OracleBound(turn + walk + grasp, turn, walk, grasp, distance, heading_error, source)


def _start_time(report: dict, attempt: int) -> float | None:
    times = (report.get("drone") or {}).get("times") or {}
    starts = times.get("start_sent") or []
    if 1 <= attempt <= len(starts):
        return float(starts[attempt - 1])
    return None


def mission_oracle(report: dict, behaviour: BehaviourParams | None = None) -> OracleBound | None:
    """The oracle bound of one mission report, from the pose its final attempt started at.

    Pose, in order of preference:
    1. `truth_at_start`: the simulation's true robot pose in the target frame (report
       `trajectory` rows [t, x, y, yaw]) at the first sample at or after the drone sent
       StartMission for the final attempt: where the robot really stood when its ground time
       began (after a retry it is elsewhere than the first landing).
    2. `drop_point`: the drone's drop point of that attempt (report drone.drop_points) with
       the episode's landing yaw for the first attempt; after a retry the relanded yaw is not
       in the report, so the heading error counts as 0 (the bound stays a lower bound).
    3. `first_landing`: the episode's first landing pose.
    None when the report has no episode (nothing to compute from).
    """
    episode = report.get("episode") or {}
    target = episode.get("target")
    landings = episode.get("landings") or []
    attempt = int(report.get("attempts") or 1)
    t0 = _start_time(report, attempt)
    trajectory = report.get("trajectory") or []
    if t0 is not None and trajectory:
        for row in trajectory:
            if row[0] >= t0:
                _, x, y, yaw = row[:4]
                # Target frame: the target centre is the origin.
                return oracle_bound((x, y), yaw, (0.0, 0.0), behaviour, "truth_at_start")
    if target is None:
        return None
    txy = (float(target["x"]), float(target["y"]))
    drops = (report.get("drone") or {}).get("drop_points") or []
    if 1 <= attempt <= len(drops):
        x, y = (float(v) for v in drops[attempt - 1][:2])
        if attempt == 1 and landings:
            return oracle_bound((x, y), float(landings[0]["yaw"]), txy, behaviour, "drop_point")
        # Unknown heading: face the target (zero turn) so the bound is still a lower bound.
        yaw = math.atan2(txy[1] - y, txy[0] - x)
        return oracle_bound((x, y), yaw, txy, behaviour, "drop_point_no_heading")
    if landings:
        first = landings[0]
        return oracle_bound(
            (float(first["x"]), float(first["y"])),
            float(first["yaw"]),
            txy,
            behaviour,
            "first_landing",
        )
    return None
