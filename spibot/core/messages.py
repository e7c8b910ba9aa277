"""Mission-level messages between drone and robot, independent of their wire encoding.

The link layer (`spibot.link.codec`) turns these into MAVLink 2 frames and back; the robot
runtime and the drone mission manager only ever see these dataclasses.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum


class RetryReason(StrEnum):
    UNSTABLE = "unstable"
    GRASP_FAILED = "grasp_failed"
    TARGET_LOST = "target_lost"
    TIMEOUT = "timeout"
    DEVICE_FAULT = "device_fault"  # a robot device the mission needs failed (servo bus)
    TARGET_DROPPED = "target_dropped"  # lifted: the ultrasonics lost the held case


# --- drone -> robot -------------------------------------------------------------------------


@dataclass(frozen=True)
class StartMission:
    """The robot has landed (drone saw the tether go slack): begin the ground phase."""

    attempt: int
    mission_id: int = 0  # the drone's id of this mission run (0 = unscoped); see link_security


@dataclass(frozen=True)
class TargetPose:
    """Target pose in the robot frame measured at t_capture (drone clock = sim clock)."""

    t_capture: float
    x_m: float
    y_m: float
    yaw_rad: float


@dataclass(frozen=True)
class AbortMission:
    """Stop moving, fold legs (the drone is about to reel in or give up)."""

    reason: str
    mission_id: int = 0  # mission and attempt this abort belongs to (0 = unscoped)
    attempt: int = 0


# --- robot -> drone -------------------------------------------------------------------------


@dataclass(frozen=True)
class RetryRequest:
    """The robot asks to be lifted, repositioned and lowered again."""

    reason: RetryReason
    mission_id: int = 0  # mission and attempt this request belongs to (0 = unscoped)
    attempt: int = 0


@dataclass(frozen=True)
class GraspConfirmed:
    """The legs are closed on the target: reel in."""

    mission_id: int = 0  # mission and attempt this grasp belongs to (0 = unscoped)
    attempt: int = 0


@dataclass(frozen=True)
class RobotStatus:
    """Periodic robot status (a few Hz): current action and what the robot believes."""

    action: str
    load_state: str
    tilt_rad: float


AppMessage = StartMission | TargetPose | AbortMission | RetryRequest | GraspConfirmed | RobotStatus
