"""The robot's link failsafe: nothing heard from the drone for 3 s -> stop and hold.

Against the fake world and a fake link that can go silent both ways (`Rig.silence_for`):
the robot stops walking, holds its posture, never opens legs closed on a case, resumes when
the drone is heard again, says so (STATUSTEXT), and sends its last report again.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from runtime_rig import GRASP, STABILIZING, TICK_S, Rig

from spibot.core.messages import GraspConfirmed, RetryReason, RetryRequest, RobotStatus
from spibot.robot.behaviours import BehaviourParams
from spibot.robot.runtime import RuntimeParams

MISSION = 4711
FAILSAFE_S = RuntimeParams().link_failsafe_s
RAMP_S = BehaviourParams().gait.ramp_time_s


def walking_rig() -> Rig:
    rig = Rig()
    rig.hang_then_land()
    rig.start(1, rig.pose_now(3.0), mission_id=MISSION)
    rig.run_for(2.0)
    return rig


def test_a_walking_robot_stops_after_the_failsafe_time_and_holds_still():
    rig = walking_rig()
    t_silent = rig.t
    records = rig.silence_for(6.0)
    first = next(i for i, r in enumerate(records) if r.link_failsafe)
    assert records[first].t - t_silent == pytest.approx(FAILSAFE_S, abs=2 * TICK_S)
    assert all(r.v_mps > 0.1 for r in records[:first])  # it cannot know before
    stopped = first + round(RAMP_S / TICK_S) + 1
    held = records[stopped:]
    assert all(r.link_failsafe and r.mode == "ground" for r in held)
    assert all(r.v_mps == 0.0 and r.omega_radps == 0.0 for r in held)
    assert all(np.allclose(r.joints, held[0].joints) for r in held)
    assert len({round(r.state["distance_m"], 6) for r in held}) == 1  # no dead-reckoned walk
    lost_statuses = [m for _, m in rig.link.lost if isinstance(m, RobotStatus)]
    assert lost_statuses[-1].action == "link_failsafe"
    (event,) = rig.runtime.link_losses
    assert event.state_lost.startswith("ground/") and event.response == "stop_and_hold"
    assert event.t_restored is None and rig.runtime.link_failsafe


def test_the_robot_resumes_when_the_drone_is_heard_again_and_says_how_long_it_was_cut_off():
    rig = walking_rig()
    rig.silence_for(6.0)
    rig.link.deliver(rig.pose_now(2.0))
    records = rig.run_for(2.0)
    assert not any(r.link_failsafe for r in records)
    assert records[-1].v_mps > 0.15 and rig.runtime.mode == "ground"
    (event,) = rig.runtime.link_losses
    assert event.silence_s == pytest.approx(6.0, abs=2 * TICK_S)
    assert event.state_restored is not None and event.state_restored.startswith("ground/")
    ((t_text, text),) = rig.link.texts
    assert t_text == pytest.approx(event.t_restored)
    assert text.startswith("link lost 6.0 s (ground/") and len(text) <= 50
    assert "STATUSTEXT:link_lost" in records[0].sent
    assert rig.link.sent_of(RetryRequest) == []  # a stale pose is no reason to give up


def test_a_silence_shorter_than_the_failsafe_time_changes_nothing():
    rig = walking_rig()
    records = rig.silence_for(FAILSAFE_S - 0.5)
    rig.link.deliver(rig.pose_now(2.5))
    records += rig.run_for(1.0)
    assert not any(r.link_failsafe for r in records)
    assert all(r.v_mps > 0.1 for r in records)
    assert rig.runtime.link_losses == [] and rig.link.texts == []
    assert rig.runtime.link_watch.longest_silence_s == pytest.approx(FAILSAFE_S - 0.5, abs=0.05)


def test_the_target_lost_rule_counts_from_the_links_return():
    """Poses could not come while the link was down: its return counts as one, like the start."""
    rig = walking_rig()
    rig.silence_for(8.0)  # longer than the tracker's lost_s (5 s)
    lost_s = rig.runtime.estimator.tracker.p.lost_s
    rig.run_for(lost_s - 0.5)  # the link is back, but still no pose
    assert rig.link.sent_of(RetryRequest) == [] and rig.runtime.mode == "ground"
    rig.run_for(1.0)  # the normal rule: no pose for lost_s -> a new landing
    assert rig.link.sent_of(RetryRequest) == [RetryRequest(RetryReason.TARGET_LOST, MISSION, 1)]


def test_a_grasp_confirmation_lost_in_the_silence_is_sent_again_and_the_grip_held():
    rig = Rig()
    rig.land_over_case(mission_id=MISSION)
    rig.run_for(TICK_S)  # the start arrives
    records = rig.silence_for(5.0)  # the grasp completes in the silence
    assert [m for _, m in rig.link.lost if isinstance(m, GraspConfirmed)] == [
        GraspConfirmed(MISSION, 1)
    ]
    confirmed = next(i for i, r in enumerate(records) if "GraspConfirmed" in r.sent)
    records += rig.run_for(1.0)
    assert all(np.allclose(r.joints, GRASP) for r in records[confirmed:])
    assert rig.runtime.mode == "retrieving"
    assert rig.link.sent_of(GraspConfirmed) == [GraspConfirmed(MISSION, 1)]  # again, in scope
    assert "GraspConfirmed:again" in records[-round(1.0 / TICK_S)].sent
    (event,) = rig.runtime.link_losses
    assert event.response == "keep_grasp" and event.state_lost.startswith("retrieving/")


def test_a_retry_request_lost_in_the_silence_is_sent_again():
    rig = walking_rig()
    rig.link.silent = True
    rig.world.tilt_rad = math.radians(60.0)
    rig.run_for(4.0)
    rig.link.silent = False
    assert [m for _, m in rig.link.lost if isinstance(m, RetryRequest)] == [
        RetryRequest(RetryReason.UNSTABLE, MISSION, 1)
    ]
    rig.run_for(0.5)
    assert rig.link.sent_of(RetryRequest) == [RetryRequest(RetryReason.UNSTABLE, MISSION, 1)]
    assert rig.runtime.mode == "retry_wait"


@pytest.mark.parametrize("silent", [True, False])
def test_legs_closed_on_the_case_stay_closed_when_the_robot_is_lifted(silent):
    """The drone reels in while the legs close (after giving up on a lost link, say): the
    robot is lifted with the case between its legs and must not open them."""
    slow_close = BehaviourParams(grasp_settle_s=20.0)  # the closing stroke lasts the whole test
    rig = Rig(params=RuntimeParams(behaviours=slow_close))
    rig.land_over_case(mission_id=MISSION)
    rig.run_for(0.5)
    assert rig.runtime.behaviours.legs_closed_on_case
    rig.link.silent = silent
    records = rig.run_for(4.0)
    rig.lift()
    rig.link.silent = False
    records += rig.run_for(2.0)
    assert all(np.allclose(r.joints, GRASP) for r in records)
    assert rig.runtime.mode == "retrieving"
    assert rig.link.sent_of(GraspConfirmed) == []  # no grip was confirmed: the load will tell
    if silent:
        assert [e.response for e in rig.runtime.link_losses] == ["keep_grasp"]


def test_a_hanging_robot_without_a_mission_stays_folded():
    rig = Rig()
    rig.run_for(1.0)
    records = rig.silence_for(5.0)
    assert any(r.link_failsafe for r in records)
    assert all(np.allclose(r.joints, STABILIZING) and r.mode == "waiting" for r in records)
    (event,) = rig.runtime.link_losses
    assert event.response == "stay_folded"


def test_one_event_per_loss_however_long_or_often():
    rig = walking_rig()
    for _ in range(3):
        rig.silence_for(20.0)
        rig.run_for(1.0)
    assert [e.response for e in rig.runtime.link_losses] == ["stop_and_hold"] * 3
    assert rig.runtime.link_watch.losses == 3 and len(rig.link.texts) == 3
