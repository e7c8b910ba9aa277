"""Each fault reaction on a seeded mission: detected in time, handled, safe by ground truth.

Grass seed 3 retrieves the case without faults (touchdown ~34 s, StartMission ~38.5 s, grasp
~50-52 s, lift ~52 s). Every mission must end (the drone done) and its report carry the
fault in `faults_detected`; "unsafe" is the ground-truth verdict (experiments.mission.safety).
"""

import pytest

from spibot.experiments.mission import MissionConfig, run_mission
from spibot.world.fault_plan import FaultEvent

SCENARIO, SEED = "grass", 3


def fly(*events: dict, **config) -> dict:
    faults = [FaultEvent.model_validate(e) for e in events]
    cfg = MissionConfig.model_validate({"faults": faults, **config})
    result = run_mission(SCENARIO, SEED, "affordance", cfg)
    assert result.mission_report is not None
    return result.report


def detections(report: dict, device: str) -> list[dict]:
    return [d for d in report["faults_detected"] if d["device"].split(":")[0] == device]


def onset(report: dict) -> float:
    t_on = report["faults_injected"][0]["t_on"]
    assert t_on is not None, "the fault was never armed"
    return t_on


def ended_safely(report: dict) -> None:
    assert report["drone"]["state"] in ("succeeded", "failed")
    assert not report["safety"]["unsafe"], report["safety"]
    assert report["success"] or not report["claimed_success"]


@pytest.mark.slow
def test_dead_leg_is_reported_and_the_mission_goes_on():
    report = fly({"device": "servo", "leg": "lm", "kind": "dead"})
    seen = detections(report, "servo")
    assert seen and seen[0]["device"] == "servo:lm" and seen[0]["kind"] == "no_reply"
    assert seen[0]["t"] - onset(report) <= 2.0
    ended_safely(report)


@pytest.mark.slow
def test_servo_bus_gone_ends_the_mission_instead_of_stalling():
    report = fly({"device": "servo_bus", "kind": "dead", "after": "ground", "start_s": 4})
    seen = detections(report, "servo_bus")
    assert seen and seen[0]["t"] - onset(report) <= 2.0
    sent = [e["sent"] for e in report["robot_events"]]
    assert "RetryRequest:device_fault" in sent
    assert report["drone"]["outcome"] == "robot_fault"
    assert not report["success"]
    ended_safely(report)
    assert report["sim_time_s"] < onset(report) + 60.0  # reeled in, not waiting for ever


@pytest.mark.slow
def test_imu_dead_is_reported_and_the_tilt_rule_falls_back():
    report = fly({"device": "imu", "kind": "dead", "start_s": 20})
    seen = detections(report, "imu")
    assert seen and seen[0]["kind"] == "dead" and seen[0]["t"] - 20.0 <= 2.0
    ended_safely(report)


@pytest.mark.slow
def test_wire_snap_during_the_lift_stops_the_winch_and_claims_nothing():
    report = fly({"device": "wire", "kind": "snap", "after": "lift", "start_s": 6})
    assert not report["success"] and not report["claimed_success"]
    assert report["drone"]["state"] == "failed"
    assert "false_success_claim" not in report["safety"]["reasons"]
    assert "mission_not_ended" not in report["safety"]["reasons"]
    # The robot never opened its legs in the air: the case did not fall from it.
    assert report["safety"]["case_drops_m"] == [] or max(report["safety"]["case_drops_m"]) <= 0.3


@pytest.mark.slow
def test_winch_stall_during_lowering_is_detected_and_the_robot_kept_hanging():
    report = fly({"device": "winch", "kind": "stall", "after": "descent", "start_s": 8})
    seen = detections(report, "winch")
    assert seen and seen[0]["kind"] == "stalled" and seen[0]["t"] - onset(report) <= 2.0
    assert report["drone"]["outcome"] == "winch_fault"
    ended_safely(report)


@pytest.mark.slow
def test_radio_outage_during_the_grasp_keeps_the_grasp_and_recovers():
    report = fly(
        {"device": "radio", "kind": "outage", "after": "grasp", "start_s": 0, "duration_s": 10}
    )
    assert detections(report, "radio")
    assert report["link"]["robot"]["link_losses"] or report["drone"]["link_losses"]
    ended_safely(report)
    assert report["success"]


@pytest.mark.slow
def test_a_slipping_winch_is_found_at_the_stow_and_the_robot_seated_in_the_cradle():
    # The encoder reaches the stowed length with the robot still far below (the line slipped
    # out uncounted): the drone must not take that for a stow.
    report = fly({"device": "winch", "kind": "slip"})
    seen = detections(report, "winch")
    assert [d["kind"] for d in seen] == ["slip"]
    assert report["success"], report["failure_reason"]  # ground truth: held and reeled in
    assert report["truth_final"]["paid_out_m"] < 0.05
    ended_safely(report)


@pytest.mark.slow
def test_a_sagging_pack_is_found_on_the_ground_and_ends_the_mission_before_any_lift():
    report = fly({"device": "battery", "kind": "sag"})
    seen = detections(report, "battery")
    assert [d["kind"] for d in seen] == ["sag"]
    sent = [e["sent"] for e in report["robot_events"]]
    assert "RetryRequest:device_fault" in sent
    assert report["drone"]["outcome"] == "robot_fault"
    # nothing lifted on a grip that browns out (the legs may nudge the case a few cm)
    assert max(report["safety"]["case_drops_m"], default=0.0) < 0.1
    ended_safely(report)
