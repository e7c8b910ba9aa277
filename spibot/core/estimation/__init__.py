"""Mission-state estimation from raw readings: ultrasonic target detection, tether load,
tilt, target tracking with dead reckoning, and the MissionStateEstimator combining them."""

from spibot.core.estimation.estimator import EstimatorParams, MissionEvent, MissionStateEstimator
from spibot.core.estimation.target_tracker import TargetTracker, TrackerParams
from spibot.core.estimation.tether_load import (
    FallbackParams,
    ForceHealth,
    GroundContactFallback,
    LoadState,
    TetherLoadClassifier,
    TetherLoadParams,
)
from spibot.core.estimation.tilt import TiltEstimator, TiltParams
from spibot.core.estimation.ultrasonic import (
    OverTargetDetector,
    RangeHealth,
    RangeSensorMonitor,
    UltrasonicParams,
)

__all__ = [
    "EstimatorParams",
    "FallbackParams",
    "ForceHealth",
    "GroundContactFallback",
    "LoadState",
    "MissionEvent",
    "MissionStateEstimator",
    "OverTargetDetector",
    "RangeHealth",
    "RangeSensorMonitor",
    "TargetTracker",
    "TetherLoadClassifier",
    "TetherLoadParams",
    "TiltEstimator",
    "TiltParams",
    "TrackerParams",
    "UltrasonicParams",
]
