"""The mission report's contract: keys and their order, timeline segments, recorder counts."""

from __future__ import annotations

import dataclasses

from spibot.experiments.mission import MissionReport
from spibot.experiments.mission.recorder import MissionRecorder, action_segments, timeline_label
from spibot.experiments.mission.report import FinalTruth
from spibot.robot.runtime import TickRecord

REPORT_KEYS = [
    "scenario",
    "seed",
    "planner",
    "success",
    "claimed_success",
    "attempts",
    "retries",
    "ground_time_s",
    "mission_time_s",
    "failure_reason",
    "actions",
    "trajectory",
    "estimate",
    "action_switches",
    "action_switches_per_s",
    "ground_phase_s",
    "truth_final",
    "robot_events",
    "drone",
    "link",
    "perception",
    "episode",
    "sim_time_s",
    "wall_time_s",
]
OPTIONAL = ["flight", "faults_detected", "faults_injected", "safety"]  # appended at the end


def test_report_dict_keeps_the_keys_in_order():
    names = [f.name for f in dataclasses.fields(MissionReport)]
    assert names == [*REPORT_KEYS, *OPTIONAL]  # `flight` only with --flight mavlink
    final = FinalTruth(0.41, True, 0.05, 3.2)
    values = {name: None for name in names} | {"truth_final": final}
    report = MissionReport(**values).to_dict()
    assert list(report) == [*REPORT_KEYS, "faults_detected", "safety"]
    with_flight = MissionReport(**values | {"flight": {"interface": "mavlink"}}).to_dict()
    assert list(with_flight) == [*REPORT_KEYS, "flight", "faults_detected", "safety"]
    planned = MissionReport(**values | {"faults_injected": []}).to_dict()
    assert "faults_injected" in planned
    assert list(report["truth_final"]) == [
        "target_lift_m",
        "target_touching_robot",
        "paid_out_m",
        "max_tilt_on_ground_deg",
    ]


def test_segments_split_on_label_and_attempt():
    labels = [(0.0, "idle", 0), (0.1, "idle", 0), (0.2, "idle", 1), (0.3, "grasping", 1)]
    assert action_segments(labels, 0.5) == [
        {"action": "idle", "t_start": 0.0, "t_end": 0.2, "attempt": 0},
        {"action": "idle", "t_start": 0.2, "t_end": 0.3, "attempt": 1},
        {"action": "grasping", "t_start": 0.3, "t_end": 0.5, "attempt": 1},
    ]
    assert timeline_label("retrieving", "grasping") == "retrieving"
    assert timeline_label("retry_wait", "idle") == "retry"
    assert timeline_label("ground", "aligning") == "aligning"


def _tick(t: float, mode: str, action: str, sent=(), received=()) -> TickRecord:
    return TickRecord(t, mode, action, {}, {}, [], 0.0, 0.0, list(sent), list(received), {})


def test_recorder_counts_ground_switches_and_times_the_ground_phase():
    recorder = MissionRecorder(trajectory_rate_hz=10.0)
    recorder.on_tick(1.0, _tick(1.0, "ground", "aligning", received=["StartMission"]), 1)
    recorder.on_tick(1.02, _tick(1.02, "ground", "approaching", sent=["RobotStatus"]), 1)
    recorder.on_tick(1.04, _tick(1.04, "ground", "approaching"), 1)
    recorder.on_tick(5.0, _tick(5.0, "ground", "grasping", sent=["GraspConfirmed"]), 1)
    recorder.on_tick(5.02, _tick(5.02, "retrieving", "grasping"), 1)
    assert recorder.ground_ticks == 4 and recorder.action_switches == 2
    assert recorder.robot_events == [{"t": 5.0, "sent": "GraspConfirmed", "attempt": 1}]
    assert recorder.ground_time_s(1) == 4.0
    assert recorder.ground_time_s(2) is None
