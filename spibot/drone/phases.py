"""The mission manager's phases and the ways a mission can end."""

from __future__ import annotations

from enum import StrEnum


class Phase(StrEnum):
    """Where the drone's mission is (see spibot.drone.mission_manager for the transitions)."""

    GOTO_DROP = "goto_drop"
    CALIB_LOWER = "calib_lower"
    CALIBRATE = "calibrate"
    LOWER = "lower"
    PAY_SLACK = "pay_slack"
    GROUND = "ground"
    LIFT = "lift"
    STOW = "stow"
    RETRACT = "retract"
    LINK_WAIT = "link_wait"
    REPOSITION = "reposition"
    ABORT_STOW = "abort_stow"
    SUCCEEDED = "succeeded"
    FAILED = "failed"


TERMINAL = (Phase.SUCCEEDED, Phase.FAILED)


class Outcome(StrEnum):
    """Why the mission ended."""

    SUCCESS = "success"
    GAVE_UP_ATTEMPTS = "gave_up_attempts"
    GAVE_UP_TIME = "gave_up_time"
    LINK_LOST = "link_lost"
    CALIBRATION_FAILED = "calibration_failed"
    NO_TOUCHDOWN = "no_touchdown"
    TETHER_FAULT = "tether_fault"
    FLIGHT_TIMEOUT = "flight_timeout"
    WINCH_FAULT = "winch_fault"
    FLIGHT_CONTROL_LOST = "flight_control_lost"  # the autopilot stopped following us
    ROBOT_FAULT = "robot_fault"  # the robot reported a device fault it cannot go on with
    WIRE_SNAPPED = "wire_snapped"  # the load fell to nothing: no robot on the wire


# Phases in which the mission manager streams target poses to the robot: a camera detector is
# needed only then (frames start while the slack is paid out, so the pipeline is full when
# StartMission goes). Used by the drone program and by the simulated camera's scheduling.
DETECTION_PHASES = (Phase.PAY_SLACK, Phase.GROUND)
