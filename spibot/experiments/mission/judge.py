"""The ground-truth success rule of a mission, in one place.

Success is decided by simulation ground truth, never by what the robot or the drone believe:
after the drone says it is done, the judge stops the winch and watches the world for a short
hold. The case must stay lifted >= `lift_m` above the surface under it the whole time and touch
the robot at some point in it (a single instant can miss the leg contacts of a case that is
held, or catch one that is falling out), and at most `reeled_in_m` of line may still be paid
out. A simulation that diverged never succeeds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from spibot.core.constants import CONTROL_PERIOD_S
from spibot.devices import Winch
from spibot.sim.world import Truth

DRONE_SUCCESS = "success"


class JudgedWorld(Protocol):
    """What the judge needs of the world: stop the winch, step, read the truth."""

    winch: Winch

    def step(self) -> float: ...

    def truth(self) -> Truth: ...


@dataclass(frozen=True)
class Verdict:
    """The judge's decision and the truth it rests on."""

    success: bool
    held: bool  # touching the robot at some point of the hold, and lifted throughout
    lifted: bool
    reeled_in: bool
    failure_reason: str | None
    final_truth: Truth


@dataclass(frozen=True)
class SuccessJudge:
    """Watches the world after the drone is done; decides success and the failure reason."""

    lift_m: float
    hold_s: float
    reeled_in_m: float

    def judge(self, world: JudgedWorld, drone_outcome: str | None, diverged: str | None) -> Verdict:
        """Watch the hold, then judge (`drone_outcome`: what the drone's mission ended as)."""
        held, lifted = self._watch_hold(world)
        truth = world.truth()
        reeled_in = truth.paid_out_m <= self.reeled_in_m
        success = bool(held and lifted and reeled_in) and diverged is None
        reason = None
        if not success:
            reason = self._failure_reason(held, lifted, drone_outcome, diverged)
        return Verdict(success, held, lifted, reeled_in, reason, truth)

    def _watch_hold(self, world: JudgedWorld) -> tuple[bool, bool]:
        touching = False
        lifted = True
        for _ in range(round(self.hold_s / CONTROL_PERIOD_S)):
            world.winch.set_line_speed(0.0)
            world.step()
            truth = world.truth()
            touching = touching or truth.target_touching_robot
            lifted = lifted and truth.target_lift_m >= self.lift_m
        return touching and lifted, lifted

    @staticmethod
    def _failure_reason(
        held: bool, lifted: bool, drone_outcome: str | None, diverged: str | None
    ) -> str:
        # The most basic cause wins: a diverged simulation, then the drone's own failure, then
        # what the truth shows missing (with the drone's outcome beside it).
        if diverged is not None:
            return "sim_diverged"
        if drone_outcome not in (None, DRONE_SUCCESS):
            return str(drone_outcome)
        if not held:
            return f"target not held ({drone_outcome})"
        if not lifted:
            return f"target not lifted ({drone_outcome})"
        return f"robot not reeled in ({drone_outcome})"
