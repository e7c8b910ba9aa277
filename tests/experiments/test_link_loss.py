"""Link-loss failsafes in whole seeded missions: the radio goes silent both ways for a while.

One pontoon mission that succeeds without an outage gives the times (its report's action
segments and the drone's transitions); the same seed then flies with the radio silent
(`LinkParams.outages`, every packet lost both ways, the rest of the random stream unchanged),
3 s, 10 s or 60 s from mid-approach, during the grasp or during the lift (robot failsafe 3 s,
drone 5 s, the drone gives an attempt up at 30 s):

| silence | starting     | expected                                                          |
|---------|--------------|-------------------------------------------------------------------|
| 3 s     | mid-approach | the drone does not react; the robot's failsafe, if any, is brief  |
| 3 s     | the grasp    | the drone does not react; the grasp completes in the silence and   |
|         |              | its confirmation gets through afterwards (retransmitted): lift     |
| 3 s     | the lift     | nothing changes: the drone does not react, the robot holds on      |
| 10 s    | mid-approach | robot stops at 3 s; drone holds winch and station; both go on      |
| 10 s    | the grasp    | the robot keeps the grip; the drone holds in GROUND; when the link |
|         |              | returns the robot confirms the grasp again and the drone lifts     |
| 10 s    | the lift     | the lift goes on: the load tells, not the link                     |
| 60 s    | mid-approach | ... the drone gives the attempt up at 30 s, retracts, waits for    |
|         |              | the link, lands again                                              |
| 60 s    | the grasp    | robot keeps the grip; the drone's retract finds the case on the    |
|         |              | wire and lifts it (load verified)                                  |
| 60 s    | the lift     | the lift goes on; the mission succeeds before the radio is back    |

Every mission: it ends, nothing falls from height (the case is never in the air without the
robot), no false success (claimed implies true), and here all of them succeed. Every loss the
drone saw and saw end it reports to the robot once, "link lost X s (phase)", as the robot does.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pytest

from spibot.drone.params import DroneMissionParams
from spibot.experiments.mission import MissionConfig, run_mission
from spibot.link.endpoint import EndpointParams, LinkEndpoint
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
# Off the ground phase the drone sends only its 1 Hz HEARTBEAT: the robot hears it again at
# most a period (and the radio's latency) after the silence ends.
HEARD_AGAIN_S = EndpointParams().heartbeat_period_s + LinkParams().latency_max_s
SILENCES_S = (3.0, 10.0, 60.0)
PHASES = ("approach", "grasp", "lift")


@dataclass
class Flight:
    """One mission: its report, what the robot did every tick, sampled ground truth, and
    every STATUSTEXT either side sent as (role, t, text)."""

    report: dict
    ticks: list[TickRecord] = field(default_factory=list)
    truth: list = field(default_factory=list)
    texts: list[tuple[str, float, str]] = field(default_factory=list)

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

    def texts_of(self, role: str) -> list[tuple[float, str]]:
        return [(t, text) for sender, t, text in self.texts if sender == role]


def fly(outage: tuple[float, float] | None = None) -> Flight:
    """The seed's mission with the radio silent for `outage` = (start, duration)."""
    cfg = MissionConfig(link=LinkParams(outages=[outage] if outage else []))
    flight = Flight(report={})
    send_text = LinkEndpoint.send_text

    def spy(endpoint: LinkEndpoint, text: str, t: float, *args: object) -> None:
        flight.texts.append((endpoint.me.role, t, text))
        send_text(endpoint, text, t, *args)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(LinkEndpoint, "send_text", spy)
        result = run_mission(SCENARIO, SEED, config=cfg, on_step=flight.on_step)
    flight.report = result.report
    assert_safe_end(flight)
    assert_drone_reported_its_losses(flight)
    return flight


def assert_safe_end(flight: Flight) -> None:
    """Whatever the link did: the mission ended, nothing fell, no false claim."""
    report = flight.report
    assert flight.drone["state"] in ("succeeded", "failed")
    assert report["sim_time_s"] < MissionConfig().max_sim_time_s
    assert not report["claimed_success"] or report["success"], report["failure_reason"]
    for truth in flight.truth:  # a case in the air away from the robot is falling
        assert truth.target_lift_m < 0.15 or truth.target_touching_robot, truth


def assert_drone_reported_its_losses(flight: Flight) -> None:
    """One STATUSTEXT per loss that ended, when it ended; none for a loss still under way."""
    ended = [e for e in flight.drone["link_losses"] if e["t_restored"] is not None]
    reports = [(t, text) for t, text in flight.texts_of("drone") if text.startswith("link lost")]
    assert [text for _, text in reports] == [
        f"link lost {e['silence_s']:.1f} s ({e['state_lost']})" for e in ended
    ]
    for (t, _), event in zip(reports, ended, strict=True):
        assert t == pytest.approx(event["t_restored"], abs=0.1)  # at the first frame back
    if ended:  # the radio is back: the robot's endpoint received it
        assert flight.report["link"]["robot_endpoint"]["texts_received"] >= len(ended)


@pytest.fixture(scope="module")
def baseline() -> Flight:
    flight = fly()
    assert flight.report["success"] and flight.report["attempts"] == 1
    assert flight.drone["link_losses"] == [] and flight.texts == []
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


# --- what the robot and the drone did ------------------------------------------------------


def assert_robot_held_still(flight: Flight, t_from: float, t_to: float) -> None:
    """Commanded still, and the ground truth shows no walking (trajectory: robot in the
    target's frame, 10 Hz)."""
    held = [r for r in flight.ticks if t_from <= r.t < t_to]
    assert held and all(r.link_failsafe for r in held)
    assert all(r.v_mps == 0.0 and r.omega_radps == 0.0 for r in held)
    track = np.array([p for p in flight.report["trajectory"] if t_from <= p[0] < t_to])
    spread = track.max(axis=0) - track.min(axis=0)
    # Standing on the rocking pontoon the feet creep: under MuJoCo 4.2 the robot turns ~0.1
    # deg/s (0.053 rad in the 27 s hold of approach-60s, 2.4 cm; with the drone's smooth
    # station keeping 3.5 cm in 26 s, the wire slack all the while), which is not walking (the
    # slowest gait covers > 0.3 rad/s, ~0.1 m/s: metres in such a hold).
    assert spread[1] < 0.05 and spread[2] < 0.05 and spread[3] < 0.08, spread


def assert_winch_still(flight: Flight, t_from: float, t_to: float) -> None:
    paid = [tr.paid_out_m for tr in flight.truth if t_from <= tr.t < t_to]
    assert paid and max(paid) - min(paid) < 0.01


def robot_failsafe_began(flight: Flight) -> float:
    return flight.failsafe_ticks()[0].t


def assert_grip_never_let_go(flight: Flight) -> None:
    """From the grasp's confirmation on the robot holds the case, whatever the link did."""
    confirmed = next(i for i, r in enumerate(flight.ticks) if "GraspConfirmed" in r.sent)
    assert {r.mode for r in flight.ticks[confirmed:]} == {"retrieving"}


def assert_drone_did_not_react(flight: Flight) -> None:
    """A silence shorter than the drone's timeout: no loss, no retract, one landing."""
    assert flight.report["success"] and flight.report["claimed_success"]
    assert flight.report["attempts"] == 1
    assert flight.drone["link_losses"] == [] and not flight.transitions_to("retract")


def assert_brief_robot_failsafe(flight: Flight, t0: float, silence_s: float) -> None:
    """The robot's failsafe (off the ground phase: keep the grip) ends once it hears the
    drone's next heartbeat after the silence."""
    events = flight.report["link"]["robot_failsafes"]
    assert all(e["t_restored"] < t0 + silence_s + HEARD_AGAIN_S for e in events), events
    assert {r.mode for r in flight.failsafe_ticks()} <= {"retrieving"}


def assert_ends_as_the_baseline(baseline: Flight, flight: Flight) -> None:
    """The lift went on as without the outage: stowed and done at the same times."""
    ends = [flight.transitions_to(p)[0]["t"] for p in ("stow", "succeeded")]
    expected = [baseline.transitions_to(p)[0]["t"] for p in ("stow", "succeeded")]
    assert ends == pytest.approx(expected, abs=0.5)  # the link played no part
    assert flight.report["success"] and flight.report["claimed_success"]


# --- the matrix: one function per row of the table ------------------------------------------


def approach_3_s_is_below_the_drones_timeout(baseline: Flight, flight: Flight, t0: float) -> None:
    assert flight.report["success"] and flight.report["attempts"] == 1
    assert flight.drone["link_losses"] == [] and not flight.transitions_to("retract")
    # The robot's 3 s failsafe may just catch the end of the silence; it is over at once.
    assert len(flight.failsafe_ticks()) * 0.02 < 0.5


def grasp_3_s_the_confirmation_gets_through_afterwards(
    baseline: Flight, flight: Flight, t0: float
) -> None:
    assert_drone_did_not_react(flight)
    assert_grip_never_let_go(flight)
    assert_brief_robot_failsafe(flight, t0, 3.0)
    (lift,) = flight.transitions_to("lift")
    assert lift["reason"] == "GraspConfirmed" and lift["t"] > t0 + 3.0  # sent in the silence


def lift_3_s_changes_nothing(baseline: Flight, flight: Flight, t0: float) -> None:
    assert_drone_did_not_react(flight)
    assert_brief_robot_failsafe(flight, t0, 3.0)
    assert_ends_as_the_baseline(baseline, flight)


def approach_10_s_robot_stops_and_drone_holds(baseline: Flight, flight: Flight, t0: float) -> None:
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


def grasp_10_s_the_grip_holds_and_the_repeated_confirmation_lifts(
    baseline: Flight, flight: Flight, t0: float
) -> None:
    first = flight.failsafe_ticks()[0]
    assert first.t - t0 < ROBOT_FAILSAFE_S + 0.3
    assert first.mode == "retrieving"  # the grasp completed in the silence
    assert_grip_never_let_go(flight)
    (event,) = flight.drone["link_losses"]
    assert event["state_lost"] == "ground" and event["response"] == "hold"
    assert event["state_restored"] == "ground"
    assert_winch_still(flight, event["t_lost"], event["t_restored"])
    assert not flight.transitions_to("retract")
    # Back in touch, the robot sends its confirmation again (the first died in the silence).
    again = next(r for r in flight.ticks if "GraspConfirmed:again" in r.sent)
    (lift,) = flight.transitions_to("lift")
    assert lift["reason"] == "GraspConfirmed" and again.t <= lift["t"] < again.t + 1.0
    assert flight.report["success"] and flight.report["claimed_success"]
    assert flight.report["attempts"] == 1


def lift_10_s_the_lift_goes_on(baseline: Flight, flight: Flight, t0: float) -> None:
    (event,) = flight.drone["link_losses"]
    assert event["state_lost"] == "lift" and event["response"] == "lift_continues"
    assert {r.mode for r in flight.failsafe_ticks()} == {"retrieving"}
    assert not flight.transitions_to("retract")
    assert_ends_as_the_baseline(baseline, flight)


def approach_60_s_drone_gives_the_attempt_up_and_lands_again(
    baseline: Flight, flight: Flight, t0: float
) -> None:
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


def grasp_60_s_the_grip_holds_and_the_load_verifies_it(
    baseline: Flight, flight: Flight, t0: float
) -> None:
    first = flight.failsafe_ticks()[0]
    assert first.mode == "retrieving"  # the grasp completed in the silence
    assert_grip_never_let_go(flight)
    (event,) = flight.drone["link_losses"]
    assert event["state_lost"] == "ground" and event["response"] == "hold_then_retract"
    phases = [(tr["to"], tr["reason"]) for tr in flight.drone["transitions"]]
    assert ("retract", "link_lost") in phases
    assert ("lift", "load says the target is on board") in phases
    assert flight.report["success"] and flight.report["claimed_success"]
    assert flight.report["attempts"] == 1


def lift_60_s_the_mission_succeeds_in_the_silence(
    baseline: Flight, flight: Flight, t0: float
) -> None:
    (event,) = flight.drone["link_losses"]
    assert event["state_lost"] == "lift" and event["response"] == "lift_continues"
    assert event["t_restored"] is None  # stowed and done before the radio came back
    assert flight.transitions_to("succeeded")[0]["t"] < t0 + 60.0
    assert {r.mode for r in flight.failsafe_ticks()} == {"retrieving"}
    assert not flight.transitions_to("retract")
    assert_ends_as_the_baseline(baseline, flight)


Expectation = Callable[[Flight, Flight, float], None]
EXPECTED: dict[tuple[str, float], Expectation] = {
    ("approach", 3.0): approach_3_s_is_below_the_drones_timeout,
    ("grasp", 3.0): grasp_3_s_the_confirmation_gets_through_afterwards,
    ("lift", 3.0): lift_3_s_changes_nothing,
    ("approach", 10.0): approach_10_s_robot_stops_and_drone_holds,
    ("grasp", 10.0): grasp_10_s_the_grip_holds_and_the_repeated_confirmation_lifts,
    ("lift", 10.0): lift_10_s_the_lift_goes_on,
    ("approach", 60.0): approach_60_s_drone_gives_the_attempt_up_and_lands_again,
    ("grasp", 60.0): grasp_60_s_the_grip_holds_and_the_load_verifies_it,
    ("lift", 60.0): lift_60_s_the_mission_succeeds_in_the_silence,
}


def test_the_matrix_has_every_combination():
    assert set(EXPECTED) == {(phase, s) for phase in PHASES for s in SILENCES_S}


@pytest.mark.parametrize("silence_s", SILENCES_S, ids=lambda s: f"{s:g}s")
@pytest.mark.parametrize("phase", PHASES)
def test_link_loss(baseline: Flight, phase: str, silence_s: float) -> None:
    """The radio silent for `silence_s` from `phase` on: the row's failsafe, a safe end."""
    t0 = outage_start(baseline, phase)
    flight = fly((t0, silence_s))
    EXPECTED[(phase, silence_s)](baseline, flight, t0)
