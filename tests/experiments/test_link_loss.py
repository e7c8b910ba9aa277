"""Link-loss failsafes in whole seeded missions: the radio goes silent both ways for a while.

One pontoon mission that succeeds without an outage gives the times (its report's action
segments and the drone's transitions); the same seed then flies with the radio silent
(`LinkParams.outages`, every packet lost both ways, the rest of the random stream unchanged):

| silence | starting                      | expected                                          |
|---------|-------------------------------|---------------------------------------------------|
| 3 s     | mid-approach                  | the drone does not react (its timeout is 5 s)     |
| 10 s    | mid-approach                  | robot stops at 3 s; drone holds winch and station |
| 60 s    | mid-approach                  | ... drone gives the attempt up at 30 s, retracts, |
|         |                               | waits for the link, lands again                   |
| 60 s    | during the grasp              | robot keeps the grip; the drone's retract finds   |
|         |                               | the case on the wire and lifts it (load verified) |
| 10 s    | during the lift               | the lift goes on: the load tells, not the link    |

Every mission: it ends, nothing falls from height (the case is never in the air without the
robot), no false success (claimed implies true), and here all of them succeed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from spibot.drone.params import DroneMissionParams
from spibot.experiments.mission import MissionConfig, run_mission
from spibot.link.sik_channel import LinkParams
from spibot.robot.runtime import RuntimeParams, TickRecord
from spibot.sim.world import SimWorld

pytestmark = pytest.mark.slow

SCENARIO, SEED = "pontoon", 1000  # succeeds on the first landing without an outage
ROBOT_FAILSAFE_S = RuntimeParams().link_failsafe_s
DRONE = DroneMissionParams()
STOPPED_AFTER_S = 1.0  # the stride ramps down in 0.6 s once the robot's failsafe begins
TRUTH_EVERY = 5  # ticks between ground-truth samples (10 Hz)
WALKING = ("aligning", "approaching", "forward_approaching")


@dataclass
class Flight:
    """One mission: its report, what the robot did every tick, and sampled ground truth."""

    report: dict
    ticks: list[TickRecord] = field(default_factory=list)
    truth: list = field(default_factory=list)

    def on_step(self, world: SimWorld, record: TickRecord) -> None:
        self.ticks.append(record)
        if len(self.ticks) % TRUTH_EVERY == 0:
            self.truth.append(world.truth())

    @property
    def drone(self) -> dict:
        return self.report["drone"]

    def transitions_to(self, phase: str) -> list[dict]:
        return [tr for tr in self.drone["transitions"] if tr["to"] == phase]

    def failsafe_ticks(self) -> list[TickRecord]:
        return [r for r in self.ticks if r.link_failsafe]


def fly(outage: tuple[float, float] | None = None) -> Flight:
    cfg = MissionConfig(link=LinkParams(outages=[outage] if outage else []))
    flight = Flight(report={})
    result = run_mission(SCENARIO, SEED, config=cfg, on_step=flight.on_step)
    flight.report = result.report
    assert_safe_end(flight)
    return flight


def assert_safe_end(flight: Flight) -> None:
    """Whatever the link did: the mission ended, nothing fell, no false claim."""
    report = flight.report
    assert flight.drone["state"] in ("succeeded", "failed")
    assert report["sim_time_s"] < MissionConfig().max_sim_time_s
    assert not report["claimed_success"] or report["success"], report["failure_reason"]
    for truth in flight.truth:  # a case in the air away from the robot is falling
        assert truth.target_lift_m < 0.15 or truth.target_touching_robot, truth


@pytest.fixture(scope="module")
def baseline() -> Flight:
    flight = fly()
    assert flight.report["success"] and flight.report["attempts"] == 1
    return flight


def outage_start(baseline: Flight, phase: str) -> float:
    """When the silence begins: mid-approach, during the grasp or during the lift."""
    segments = [a for a in baseline.report["actions"] if a["attempt"] == 1]
    if phase == "approach":
        # 1.5 s into the walk, so the robot's 3 s failsafe comes before it reaches the case
        first_walk = next(a for a in segments if a["action"] in WALKING)
        return round(first_walk["t_start"] + 1.5, 2)
    if phase == "grasp":
        grasp = next(a for a in segments if a["action"] == "grasping")
        return round(grasp["t_start"] + 0.5, 2)  # the legs are closing
    assert phase == "lift"
    return round(baseline.transitions_to("lift")[0]["t"] + 5.0, 2)


def assert_robot_held_still(flight: Flight, t_from: float, t_to: float) -> None:
    """Commanded still, and the ground truth shows no walking (trajectory: robot in the
    target's frame, 10 Hz)."""
    held = [r for r in flight.ticks if t_from <= r.t < t_to]
    assert held and all(r.link_failsafe for r in held)
    assert all(r.v_mps == 0.0 and r.omega_radps == 0.0 for r in held)
    track = np.array([p for p in flight.report["trajectory"] if t_from <= p[0] < t_to])
    spread = track.max(axis=0) - track.min(axis=0)
    assert spread[1] < 0.03 and spread[2] < 0.03 and spread[3] < 0.05, spread


def assert_winch_still(flight: Flight, t_from: float, t_to: float) -> None:
    paid = [tr.paid_out_m for tr in flight.truth if t_from <= tr.t < t_to]
    assert paid and max(paid) - min(paid) < 0.01


def robot_failsafe_began(flight: Flight) -> float:
    return flight.failsafe_ticks()[0].t


def test_3_s_mid_approach_is_below_the_drones_timeout(baseline):
    t0 = outage_start(baseline, "approach")
    flight = fly((t0, 3.0))
    assert flight.report["success"] and flight.report["attempts"] == 1
    assert flight.drone["link_losses"] == [] and not flight.transitions_to("retract")
    # The robot's 3 s failsafe may just catch the end of the silence; it is over at once.
    assert len(flight.failsafe_ticks()) * 0.02 < 0.5


def test_10_s_mid_approach_robot_stops_and_drone_holds(baseline):
    t0 = outage_start(baseline, "approach")
    flight = fly((t0, 10.0))
    assert flight.report["success"] and flight.report["attempts"] == 1
    t_stop = robot_failsafe_began(flight)
    assert t_stop - t0 < ROBOT_FAILSAFE_S + 0.3  # the last frames were still in the air at t0
    assert flight.failsafe_ticks()[0].mode == "ground"
    assert_robot_held_still(flight, t_stop + STOPPED_AFTER_S, t0 + 10.0)
    (event,) = flight.drone["link_losses"]
    assert event["response"] == "hold" and event["state_restored"] == "ground"
    assert event["t_lost"] - event["t_last_heard"] == pytest.approx(DRONE.link_timeout_s, abs=0.05)
    assert_winch_still(flight, event["t_lost"], event["t_restored"])
    assert not flight.transitions_to("retract")
    # The robot told the drone how long it was cut off, and walked on to the case.
    assert any("STATUSTEXT:link_lost" in r.sent for r in flight.ticks)
    assert "grasping" in {a["action"] for a in flight.report["actions"]}


def test_60_s_mid_approach_drone_gives_the_attempt_up_and_lands_again(baseline):
    t0 = outage_start(baseline, "approach")
    flight = fly((t0, 60.0))
    (event,) = flight.drone["link_losses"]
    (retract,) = flight.transitions_to("retract")
    assert retract["reason"] == "link_lost" and event["response"] == "hold_then_retract"
    assert retract["t"] - event["t_last_heard"] == pytest.approx(
        DRONE.link_attempt_giveup_s, abs=0.05
    )
    assert_winch_still(flight, event["t_lost"], retract["t"])
    t_stop = robot_failsafe_began(flight)
    assert_robot_held_still(flight, t_stop + STOPPED_AFTER_S, retract["t"])
    phases = [tr["to"] for tr in flight.drone["transitions"]]
    after = phases[phases.index("retract") :]
    assert after[:4] == ["retract", "link_wait", "reposition", "lower"]
    starts = [tr["t"] for tr in flight.transitions_to("ground")]
    assert len(starts) == 2 and starts[1] > t0 + 60.0  # the next landing after the link is back
    assert flight.report["success"] and flight.report["attempts"] == 2


def test_60_s_during_the_grasp_the_grip_holds_and_the_load_verifies_it(baseline):
    t0 = outage_start(baseline, "grasp")
    flight = fly((t0, 60.0))
    first = flight.failsafe_ticks()[0]
    assert first.mode == "retrieving"  # the grasp completed in the silence
    confirmed = next(i for i, r in enumerate(flight.ticks) if "GraspConfirmed" in r.sent)
    assert {r.mode for r in flight.ticks[confirmed:]} == {"retrieving"}  # never let go
    (event,) = flight.drone["link_losses"]
    assert event["state_lost"] == "ground" and event["response"] == "hold_then_retract"
    phases = [(tr["to"], tr["reason"]) for tr in flight.drone["transitions"]]
    assert ("retract", "link_lost") in phases
    assert ("lift", "load says the target is on board") in phases
    assert flight.report["success"] and flight.report["claimed_success"]
    assert flight.report["attempts"] == 1


def test_10_s_during_the_lift_the_lift_goes_on(baseline):
    t0 = outage_start(baseline, "lift")
    flight = fly((t0, 10.0))
    (event,) = flight.drone["link_losses"]
    assert event["state_lost"] == "lift" and event["response"] == "lift_continues"
    assert {r.mode for r in flight.failsafe_ticks()} == {"retrieving"}
    assert not flight.transitions_to("retract")
    ends = [flight.transitions_to(p)[0]["t"] for p in ("stow", "succeeded")]
    expected = [baseline.transitions_to(p)[0]["t"] for p in ("stow", "succeeded")]
    assert ends == pytest.approx(expected, abs=0.5)  # the link played no part
    assert flight.report["success"] and flight.report["claimed_success"]
