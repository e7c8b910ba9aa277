"""Oracle lower bound: hand-computed cases and the choice of starting pose from a report."""

from __future__ import annotations

import math

import pytest

from spibot.core.gait import GaitParams, max_forward_speed_mps, max_yaw_rate_radps
from spibot.experiments.oracle import grasp_time_s, mission_oracle, oracle_bound
from spibot.robot.behaviours import BehaviourParams

V = max_forward_speed_mps(GaitParams())
W = max_yaw_rate_radps(GaitParams())


def test_grasp_time_is_the_behaviour_waits():
    b = BehaviourParams()
    assert grasp_time_s(b) == pytest.approx(0.3 + 0.6 + 0.5 + 0.2)
    assert grasp_time_s(b) == pytest.approx(
        b.stop_before_grasp_s
        + b.grasp_close_time_s
        + b.grasp_settle_s
        + (b.grasp_confirm_reads - 1) * b.grasp_confirm_interval_s
    )


def test_gait_speeds_are_credible():
    # reference/hardware.md: ~0.21 m/s at T = 0.6 s, ~57 deg/s turning; never above 0.3 m/s.
    assert 0.15 < V < 0.3
    assert math.radians(30) < W < math.radians(90)


def test_hand_computed_case():
    # Robot 1 m east of the target, facing east (away): turn pi, walk 1 m, grasp 1.6 s.
    o = oracle_bound((1.0, 0.0), 0.0, (0.0, 0.0))
    assert o.heading_error_rad == pytest.approx(math.pi)
    assert o.distance_m == pytest.approx(1.0)
    assert o.total_s == pytest.approx(math.pi / W + 1.0 / V + 1.6)
    # Facing the target: no turn.
    o = oracle_bound((0.6, 0.8), math.atan2(-0.8, -0.6), (0.0, 0.0))
    assert o.turn_s == pytest.approx(0.0, abs=1e-12)
    assert o.total_s == pytest.approx(1.0 / V + 1.6)
    # Target to the left by 90 deg, 0.5 m: quarter turn.
    o = oracle_bound((2.0, 1.0), 0.0, (2.0, 1.5))
    assert o.heading_error_rad == pytest.approx(math.pi / 2)
    assert o.total_s == pytest.approx(math.pi / 2 / W + 0.5 / V + 1.6)


def test_slower_gait_gives_longer_bound():
    slow = BehaviourParams(gait=GaitParams(period_s=1.0))
    assert oracle_bound((1, 0), 0, (0, 0), slow).total_s > oracle_bound((1, 0), 0, (0, 0)).total_s


def _report(**extra):
    base = {
        "attempts": 1,
        "episode": {
            "target": {"x": 0.0, "y": 0.0, "yaw": 0.3},
            "landings": [{"x": 0.0, "y": 1.0, "yaw": -math.pi / 2}],
        },
    }
    base.update(extra)
    return base


def test_report_first_landing():
    o = mission_oracle(_report())
    assert o.source == "first_landing"
    assert o.total_s == pytest.approx(1.0 / V + 1.6)  # already facing the target


def test_report_uses_drop_point_of_the_successful_attempt():
    drone = {"drop_points": [[0.0, 1.0], [2.0, 0.0]]}
    o = mission_oracle(_report(attempts=2, drone=drone))
    # Relanded 2 m away with an unknown heading: walk only (still a lower bound).
    assert o.source == "drop_point_no_heading"
    assert o.total_s == pytest.approx(2.0 / V + 1.6)
    o1 = mission_oracle(_report(attempts=1, drone=drone))
    assert o1.source == "drop_point" and o1.total_s == pytest.approx(1.0 / V + 1.6)


def test_report_prefers_true_pose_at_start_of_final_attempt():
    drone = {"drop_points": [[0.0, 1.0], [2.0, 0.0]], "times": {"start_sent": [5.0, 40.0]}}
    # Trajectory rows [t, x, y, yaw] in the target frame; at t >= 40 the robot is 0.5 m
    # along +x of the target, facing +y (target is at -90 deg).
    trajectory = [[39.9, 3.0, 3.0, 0.0], [40.0, 0.5, 0.0, math.pi / 2], [41.0, 0.4, 0.0, 0.0]]
    o = mission_oracle(_report(attempts=2, drone=drone, trajectory=trajectory))
    assert o.source == "truth_at_start"
    assert o.heading_error_rad == pytest.approx(math.pi / 2)
    assert o.total_s == pytest.approx(math.pi / 2 / W + 0.5 / V + 1.6)


def test_report_without_episode():
    assert mission_oracle({"attempts": 1}) is None
