"""What the tether carries: the one load classification the robot and the drone share."""

from __future__ import annotations

from enum import StrEnum


class LoadState(StrEnum):
    SLACK = "slack"  # robot resting on the surface (or the wire cut)
    HANGING = "hanging"  # robot alone on the wire
    HANGING_WITH_TARGET = "hanging_with_target"  # robot plus (most of) the target's weight
    UNKNOWN = "unknown"  # not yet calibrated, or the sensor is unhealthy
