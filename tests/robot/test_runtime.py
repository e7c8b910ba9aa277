"""RobotRuntime tick by tick against fake devices and a fake link (no MuJoCo, no radio).

Each test scripts a small world (tether load, ranges, tilt, a case that stops the legs), feeds
drone messages through the fake link and asserts what the runtime sends and commands.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from robot_fakes import FakeRadioPort
from runtime_rig import GRASP, STABILIZING, TEST_KEY, TICK_S, Rig, closing_strokes

from spibot.core.messages import (
    AbortMission,
    GraspConfirmed,
    RetryReason,
    RetryRequest,
    RobotStatus,
    StartMission,
)
from spibot.link.endpoint import LinkEndpoint

# --- waiting, start ---------------------------------------------------------------------------


def test_hanging_before_a_mission_stays_folded_and_reports_status_at_2_hz():
    rig = Rig()
    records = rig.run_for(2.0)
    assert {r.mode for r in records} == {"waiting"}
    assert {r.action for r in records} == {"idle"}
    assert all(np.allclose(r.joints, STABILIZING) for r in records)
    assert all(r.v_mps == 0.0 and r.omega_radps == 0.0 for r in records)
    statuses = rig.link.sent_of(RobotStatus)
    assert len(statuses) == 4  # t = 0, 0.5, 1.0, 1.5
    assert statuses[-1].load_state == "hanging"
    assert rig.link.sent_of(RetryRequest) == [] and rig.link.ticks == len(records)
    assert len(rig.servos.moves) == len(records)


def test_start_mission_walks_toward_a_target_straight_ahead():
    rig = Rig()
    rig.hang_then_land()
    rig.start(1, rig.pose_now(1.0))
    records = rig.run_for(3.0)
    assert records[0].received == ["StartMission", "TargetPose"]
    assert rig.runtime.mode == "ground" and rig.runtime.attempt == 1
    assert records[0].state["landed"] and records[0].state["mission_started"]
    assert {r.action for r in records} <= {"approaching", "forward_approaching"}
    assert records[-1].v_mps > 0.15  # at full stride after the ramp
    assert all(r.omega_radps == pytest.approx(0.0, abs=1e-3) for r in records)
    # Odometry: the target comes nearer as the robot walks (speed efficiency 0.9).
    walked = sum(r.v_mps for r in records[:-1]) * TICK_S * 0.9
    assert records[-1].state["distance_m"] == pytest.approx(1.0 - walked, abs=0.01)


def test_turns_toward_a_target_on_the_left():
    rig = Rig()
    rig.hang_then_land()
    rig.start(1, rig.pose_now(1.0, 0.5))
    records = rig.run_for(1.0)
    assert records[0].state["heading_error_rad"] == pytest.approx(math.atan2(0.5, 1.0), abs=1e-3)
    assert {r.action for r in records} == {"aligning"}
    assert all(r.v_mps == 0.0 for r in records)
    assert records[-1].omega_radps > 0.5  # positive = left, toward the target


def test_a_repeated_start_for_the_same_attempt_is_ignored():
    rig = Rig()
    rig.hang_then_land()
    rig.start(1, rig.pose_now(1.0))
    rig.run_for(1.0)
    rig.start(1)
    records = rig.run_for(0.5)
    assert records[0].received == ["StartMission"]
    assert rig.runtime.attempt == 1 and rig.runtime.estimator.attempt == 1
    assert records[0].v_mps > 0.1  # the gait was not reset: still at speed


# --- stale and late poses -------------------------------------------------------------------


def test_a_pose_older_than_the_history_is_not_steered_on_and_the_target_is_lost():
    """A pose captured 3 s ago (> 2 s of pose history) cannot be placed, so it is dropped.

    The robot does not turn toward its bearing (0.46 rad left); with no accepted pose it
    requests a new landing once `lost_s` has passed since the start.
    """
    rig = Rig()
    rig.hang_then_land()
    rig.start(1, rig.pose_now(1.0, 0.5, age_s=3.0))
    records = rig.run_for(4.9)
    assert rig.runtime.estimator.status(rig.t)["target"]["known"] is False
    assert all(r.state["heading_error_rad"] == 0.0 for r in records)
    assert all(r.omega_radps == pytest.approx(0.0, abs=1e-3) for r in records)
    assert "aligning" not in {r.action for r in records}
    assert rig.link.sent_of(RetryRequest) == []
    records = rig.run_for(0.3)
    assert rig.retry_reasons() == [RetryReason.TARGET_LOST]
    assert rig.runtime.mode == "retry_wait"
    assert np.allclose(records[-1].joints, STABILIZING) and records[-1].v_mps == 0.0


def test_a_late_pose_is_placed_where_the_robot_was_when_it_was_captured():
    """A pose 1 s old arriving while walking: the distance walked since capture is taken off."""
    rig = Rig()
    rig.hang_then_land()
    rig.start(1)  # no pose yet: the robot walks on the unknown-target default (ahead)
    walking = rig.run_for(3.0)
    assert walking[-1].v_mps > 0.15
    rig.link.deliver(rig.pose_now(1.5, age_s=1.0))
    record = rig.run_for(TICK_S)[0]
    last_second = walking[-round(1.0 / TICK_S) :]
    walked_since_capture = sum(r.v_mps for r in last_second) * TICK_S * 0.9
    assert walked_since_capture > 0.15
    assert record.state["distance_m"] == pytest.approx(1.5 - walked_since_capture, abs=0.01)


# --- grasp ----------------------------------------------------------------------------------


def test_a_grasp_that_closes_on_nothing_is_tried_twice_then_a_retry_is_requested():
    rig = Rig()
    rig.hang_then_land()
    rig.start(1, rig.pose_now(0.0))
    rig.put_case_under_body()
    rig.world.case_stops_lift_rad = None  # the legs close on nothing
    records = rig.run_for(8.0)
    assert "grasping" in {r.action for r in records}
    assert any(r.v_mps < -0.1 for r in records)  # backed off between the two strokes
    assert closing_strokes(rig.servos) == 2
    assert rig.servos.position_reads >= 2  # each stroke judged from measured joints
    assert rig.link.sent_of(GraspConfirmed) == []
    assert rig.retry_reasons() == [RetryReason.GRASP_FAILED]
    assert rig.runtime.mode == "retry_wait"
    assert np.allclose(records[-1].joints, STABILIZING)  # folded for the next landing


def test_a_grasp_that_stalls_on_the_case_is_confirmed_and_the_legs_keep_squeezing():
    rig = Rig()
    rig.land_over_case()
    records = rig.run_for(3.0)
    assert len(rig.link.sent_of(GraspConfirmed)) == 1
    assert rig.runtime.mode == "retrieving" and rig.link.sent_of(RetryRequest) == []
    confirmed_at = next(i for i, r in enumerate(records) if "GraspConfirmed" in r.sent)
    assert all(np.allclose(r.joints, GRASP) for r in records[confirmed_at:])
    # Whatever the planner says next (a target far away), the legs stay closed.
    rig.link.deliver(rig.pose_now(2.0, 1.0))
    later = rig.run_for(1.0)
    assert all(np.allclose(r.joints, GRASP) and r.v_mps == 0.0 for r in later)
    assert len(rig.link.sent_of(GraspConfirmed)) == 1
    assert rig.link.sent_of(RobotStatus)[-1].action == "retrieving"


# --- tilt -----------------------------------------------------------------------------------


@pytest.mark.parametrize(("tilt_deg", "retries"), [(45.0, 1), (15.0, 0)])
def test_tilt_beyond_the_threshold_requests_a_retry_a_deck_roll_does_not(tilt_deg, retries):
    rig = Rig()
    rig.hang_then_land()
    rig.start(1, rig.pose_now(1.0))
    rig.run_for(0.5)
    rig.world.tilt_rad = math.radians(tilt_deg)  # threshold 30 deg for 0.75 s
    records = rig.run_for(4.0)
    assert rig.retry_reasons() == [RetryReason.UNSTABLE] * retries
    if retries:
        assert rig.runtime.mode == "retry_wait"
        assert records[-1].action == "idle" and np.allclose(records[-1].joints, STABILIZING)
    else:
        assert rig.runtime.mode == "ground" and records[-1].v_mps > 0.1


# --- retry round trip, abort ----------------------------------------------------------------


def test_retry_round_trip_a_new_start_begins_attempt_two():
    rig = Rig()
    rig.hang_then_land()
    rig.start(1, rig.pose_now(1.0))
    rig.run_for(0.5)
    rig.world.tilt_rad = math.radians(60.0)
    rig.run_for(3.0)
    assert rig.retry_reasons() == [RetryReason.UNSTABLE]
    # Waiting for the drone: upright again, lifted and lowered; no second request meanwhile.
    rig.world.tilt_rad = 0.0
    waiting = rig.run_for(1.0)
    assert {r.mode for r in waiting} == {"retry_wait"}
    rig.lift()
    rig.land()
    assert rig.retry_reasons() == [RetryReason.UNSTABLE]
    rig.start(2, rig.pose_now(1.0))
    records = rig.run_for(2.0)
    assert rig.runtime.attempt == 2 and rig.runtime.estimator.attempt == 2
    assert rig.runtime.mode == "ground"
    assert records[0].state["mission_started"] and not records[0].state["unstable"]
    assert records[-1].v_mps > 0.15  # walking again
    assert rig.retry_reasons() == [RetryReason.UNSTABLE]


def test_abort_mission_stops_and_folds():
    rig = Rig()
    rig.hang_then_land()
    rig.start(1, rig.pose_now(1.0))
    rig.run_for(1.5)
    rig.link.deliver(AbortMission("operator", mission_id=0, attempt=1))
    records = rig.run_for(0.5)
    assert records[0].received == ["AbortMission"]
    assert rig.runtime.mode == "waiting"
    assert {r.action for r in records} == {"idle"}
    assert records[0].v_mps == 0.0 and np.allclose(records[0].joints, STABILIZING)
    assert rig.link.sent_of(RetryRequest) == []


# --- over a real MAVLink endpoint -----------------------------------------------------------


@pytest.mark.parametrize("planner", ["affordance", "fsm", "bt"])
def test_start_and_status_cross_a_real_mavlink_endpoint(planner):
    """The drone's StartMission and poses arrive as MAVLink frames; RobotStatus goes back."""
    robot_port, drone_port = FakeRadioPort.pair()
    drone = LinkEndpoint(drone_port, "drone", key=TEST_KEY)
    rig = Rig(planner, link=LinkEndpoint(robot_port, "robot", key=TEST_KEY))
    rig.hang_then_land()
    drone.send(StartMission(1), rig.t)
    drone.send(rig.pose_now(1.0), rig.t)
    records = rig.run_for(1.0)
    assert records[0].received == ["StartMission", "TargetPose"]
    assert rig.runtime.mode == "ground" and rig.runtime.attempt == 1
    assert records[-1].v_mps > 0.05
    from_robot = drone.poll(rig.t)
    statuses = [msg for msg in from_robot if isinstance(msg, RobotStatus)]
    assert statuses and statuses[-1].load_state == "slack"
    assert statuses[-1].action in {"approaching", "forward_approaching"}


# --- the pack -------------------------------------------------------------------------------


def test_a_pack_sagging_under_the_squeeze_opens_the_legs_on_the_ground_and_ends_the_attempt():
    rig = Rig()
    rig.land_over_case()
    rig.run_for(0.5)
    rig.world.supply_v = 8.2  # 3S under the stall current of the closing legs
    records = rig.run_for(3.0)
    assert rig.link.sent_of(GraspConfirmed) == []
    assert rig.retry_reasons() == [RetryReason.DEVICE_FAULT]
    assert [(r.device, r.kind) for r in rig.runtime.fault_watch.detected] == [("battery", "sag")]
    assert np.allclose(records[-1].joints, STABILIZING)  # let go on the ground


def test_a_healthy_pack_and_a_single_dip_end_nothing():
    rig = Rig()
    rig.land_over_case()
    rig.world.supply_v = 8.2
    rig.run_for(TICK_S)  # one tick's dip
    rig.world.supply_v = 10.9
    rig.run_for(3.0)
    assert len(rig.link.sent_of(GraspConfirmed)) == 1
    assert rig.runtime.fault_watch.detected == []
