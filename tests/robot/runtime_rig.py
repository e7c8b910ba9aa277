"""A RobotRuntime wired to the fake world and link of `robot_fakes`, ticked at 50 Hz.

Shared by the runtime tests: `Rig` boots hanging, lands, starts missions, lifts, and can make
the link silent for a while (`silence_for`).
"""

from __future__ import annotations

import numpy as np
from robot_fakes import (
    GROUND_RANGE_M,
    HANGING_COUNTS,
    SLACK_COUNTS,
    FakeForceSensor,
    FakeImu,
    FakeLink,
    FakeRangefinder,
    FakeServoBus,
    FakeWorld,
)

from spibot.core.messages import RetryReason, RetryRequest, StartMission, TargetPose
from spibot.core.postures import Posture, posture_joints
from spibot.robot.runtime import RobotDevices, RobotLink, RobotRuntime, RuntimeParams

TICK_S = RuntimeParams().tick_s
CASE_HEIGHT_M = 0.098
STABILIZING = posture_joints(Posture.STABILIZING)
GRASP = posture_joints(Posture.GRASP)
OPEN = posture_joints(Posture.OPEN)
TEST_KEY = bytes(range(1, 33))  # a fixed signing key for the loopback link


class Rig:
    """One runtime wired to a fake world; `run_for` ticks it at 50 Hz."""

    def __init__(
        self,
        planner: str = "affordance",
        link: RobotLink | None = None,
        params: RuntimeParams | None = None,
    ) -> None:
        self.world = FakeWorld()
        self.servos = FakeServoBus(self.world)
        self.link = FakeLink()
        devices = RobotDevices(
            servos=self.servos,
            ranges=[FakeRangefinder(self.world, "front"), FakeRangefinder(self.world, "rear")],
            force=FakeForceSensor(self.world),
            imu=FakeImu(self.world),
        )
        self.runtime = RobotRuntime(devices, link or self.link, planner, params or RuntimeParams())
        self.n_ticks = 0

    @property
    def t(self) -> float:
        return self.n_ticks * TICK_S

    def run_for(self, duration_s: float) -> list:
        records = []
        for _ in range(round(duration_s / TICK_S)):
            self.world.t = self.t
            records.append(self.runtime.tick(self.t))
            self.n_ticks += 1
        return records

    def hang_then_land(self) -> None:
        """Boot hanging under the drone (the FSR calibrates), then stand on the deck."""
        self.world.force_counts = HANGING_COUNTS
        self.run_for(1.0)
        self.land()

    def land(self) -> None:
        self.world.force_counts = SLACK_COUNTS
        self.set_ground_under(front=GROUND_RANGE_M, rear=GROUND_RANGE_M)
        self.run_for(1.5)  # slack dwell + ultrasonic baseline

    def lift(self) -> None:
        self.world.force_counts = HANGING_COUNTS
        self.set_ground_under(front=2.0, rear=2.0)
        self.run_for(2.0)

    def set_ground_under(self, front: float, rear: float) -> None:
        self.world.range_m = {"front": front, "rear": rear}

    def put_case_under_body(self) -> None:
        below = GROUND_RANGE_M - CASE_HEIGHT_M
        self.set_ground_under(front=below, rear=below)

    def land_over_case(self, mission_id: int = 0) -> None:
        """Landed and started on attempt 1 with the case under the body; closing legs
        stall on it at -0.6 rad (0.4 rad short of the grasp posture)."""
        self.hang_then_land()
        self.start(1, self.pose_now(0.0), mission_id=mission_id)
        self.put_case_under_body()
        self.world.case_stops_lift_rad = -0.6

    def start(self, attempt: int, *poses: TargetPose, mission_id: int = 0) -> None:
        self.link.deliver(StartMission(attempt, mission_id), *poses)

    def silence_for(self, duration_s: float) -> list:
        """The radio silent both ways for duration_s (everything sent meanwhile is lost)."""
        self.link.silent = True
        records = self.run_for(duration_s)
        self.link.silent = False
        return records

    def pose_now(self, x_m: float, y_m: float = 0.0, age_s: float = 0.0) -> TargetPose:
        return TargetPose(self.t - age_s, x_m, y_m, 0.0)

    def retry_reasons(self) -> list[RetryReason]:
        return [msg.reason for msg in self.link.sent_of(RetryRequest)]


def closing_strokes(servos: FakeServoBus) -> int:
    """Moves that start a closing stroke (a grasp-posture move right after a non-grasp one)."""
    strokes, previous = 0, None
    for _, joints, _ in servos.moves:
        is_grasp = np.allclose(joints, GRASP)
        if is_grasp and not previous:
            strokes += 1
        previous = is_grasp
    return strokes
