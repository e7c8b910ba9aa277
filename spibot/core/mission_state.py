"""The mission state S_t that every planner reads (the estimator's output)."""

from dataclasses import dataclass


@dataclass(frozen=True)
class MissionState:
    """What the robot believes right now.

    heading_error_rad is signed (positive: target to the left); planners use |theta|.
    distance_m is the distance from the robot's centre to the target's centre.
    """

    mission_started: bool
    landed: bool
    heading_error_rad: float
    distance_m: float
    over_target: bool
    unstable: bool

    def to_dict(self) -> dict:
        # By hand: dataclasses.asdict deep-copies field by field (~1/10 of a tick's cost).
        return {
            "mission_started": self.mission_started,
            "landed": self.landed,
            "heading_error_rad": self.heading_error_rad,
            "distance_m": self.distance_m,
            "over_target": self.over_target,
            "unstable": self.unstable,
        }

    @classmethod
    def from_dict(cls, data: dict) -> "MissionState":
        return cls(
            mission_started=bool(data["mission_started"]),
            landed=bool(data["landed"]),
            heading_error_rad=float(data["heading_error_rad"]),
            distance_m=float(data["distance_m"]),
            over_target=bool(data["over_target"]),
            unstable=bool(data["unstable"]),
        )
