"""The ground-truth success rule, against a scripted world (no MuJoCo)."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from spibot.experiments.mission.judge import SuccessJudge
from spibot.sim.world import Truth

JUDGE = SuccessJudge(lift_m=0.3, hold_s=0.1, reeled_in_m=0.3)  # a 5-tick hold


def _truth(lift: float, touching: bool, paid_out: float) -> Truth:
    return Truth(
        t=0.0,
        robot_xy=(0.0, 0.0),
        robot_yaw=0.0,
        robot_in_target=(0.0, 0.0, 0.0),
        robot_tilt_rad=0.0,
        target_xyz=(0.0, 0.0, lift),
        target_lift_m=lift,
        target_touching_robot=touching,
        tether_tension_n=0.0,
        paid_out_m=paid_out,
        drone_xyz=(0.0, 0.0, 5.0),
    )


@dataclass
class Winch:
    speeds: list[float] = field(default_factory=list)

    def set_line_speed(self, speed_mps: float) -> None:
        self.speeds.append(speed_mps)

    def read(self) -> None:
        return None


@dataclass
class ScriptedWorld:
    """Each step moves to the next truth; the last one stays."""

    truths: list[Truth]
    winch: Winch = field(default_factory=Winch)
    steps: int = 0

    def step(self) -> float:
        self.steps += 1
        return 0.02 * self.steps

    def truth(self) -> Truth:
        return self.truths[min(self.steps, len(self.truths) - 1)]


def test_case_held_lifted_and_reeled_in_is_a_success():
    world = ScriptedWorld([_truth(0.5, False, 0.1), _truth(0.5, True, 0.1)])
    verdict = JUDGE.judge(world, "success", None)
    assert verdict.success and verdict.held and verdict.failure_reason is None
    assert world.steps == 5 and world.winch.speeds == [0.0] * 5  # winch stopped for the hold


@pytest.mark.parametrize(
    ("truths", "outcome", "diverged", "reason"),
    [
        ([_truth(0.5, False, 0.1)], "success", None, "target not held (success)"),
        ([_truth(0.5, True, 0.1), _truth(0.2, True, 0.1)], None, None, "target not held (None)"),
        ([_truth(0.5, True, 0.8)], "success", None, "robot not reeled in (success)"),
        ([_truth(0.0, False, 2.0)], "gave_up_time", None, "gave_up_time"),
        ([_truth(0.5, True, 0.1)], "success", "qacc warning", "sim_diverged"),
    ],
)
def test_failure_reason_names_the_most_basic_cause(truths, outcome, diverged, reason):
    verdict = JUDGE.judge(ScriptedWorld(truths), outcome, diverged)
    assert not verdict.success
    assert verdict.failure_reason == reason
