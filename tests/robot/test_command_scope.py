"""Command scope on the robot: which StartMission / AbortMission it acts on, and what it sends.

`CommandScope` alone, then the runtime: the scope it adopts, the scope its reports carry, and
stale or out-of-scope commands that change nothing (a validly signed replay or a late copy).
"""

from __future__ import annotations

import math

import numpy as np
from runtime_rig import GRASP, STABILIZING, Rig

from spibot.core.messages import (
    AbortMission,
    GraspConfirmed,
    RetryReason,
    RetryRequest,
    StartMission,
)
from spibot.robot.command_scope import CommandScope, StartVerdict

MISSION = 4711
OTHER_MISSION = 815


def test_a_start_of_the_current_scope_is_a_repeat_and_not_counted():
    scope = CommandScope()
    start = StartMission(1, MISSION)
    assert scope.judge_start(start) is StartVerdict.NEW
    scope.adopt(start)
    assert scope.scope == (MISSION, 1)
    assert scope.judge_start(StartMission(1, MISSION)) is StartVerdict.REPEAT
    assert scope.ignored == {"StartMission": 0, "AbortMission": 0}


def test_a_later_attempt_is_new_an_earlier_one_is_stale():
    scope = CommandScope()
    scope.adopt(StartMission(2, MISSION))
    assert scope.judge_start(StartMission(3, MISSION)) is StartVerdict.NEW
    assert scope.judge_start(StartMission(1, MISSION)) is StartVerdict.STALE
    assert scope.ignored["StartMission"] == 1


def test_a_new_mission_is_new_a_mission_left_behind_is_stale():
    scope = CommandScope()
    scope.adopt(StartMission(3, OTHER_MISSION))
    assert scope.judge_start(StartMission(1, MISSION)) is StartVerdict.NEW  # never seen
    scope.adopt(StartMission(1, MISSION))
    assert scope.judge_start(StartMission(4, OTHER_MISSION)) is StartVerdict.STALE
    assert scope.judge_start(StartMission(1, 0)) is StartVerdict.STALE  # unscoped: left too
    assert scope.ignored["StartMission"] == 2


def test_an_abort_counts_only_for_the_current_scope():
    scope = CommandScope()
    scope.adopt(StartMission(2, MISSION))
    assert not scope.accepts_abort(AbortMission("operator", MISSION, 1))
    assert not scope.accepts_abort(AbortMission("operator", OTHER_MISSION, 2))
    assert not scope.accepts_abort(AbortMission("operator"))  # unscoped
    assert scope.accepts_abort(AbortMission("operator", MISSION, 2))
    assert scope.ignored == {"StartMission": 0, "AbortMission": 3}


# --- the runtime ------------------------------------------------------------------------------


def test_the_runtime_adopts_the_scope_and_its_grasp_confirmation_carries_it():
    rig = Rig()
    rig.land_over_case(mission_id=MISSION)
    rig.run_for(3.0)
    assert (rig.runtime.mission_id, rig.runtime.attempt) == (MISSION, 1)
    assert rig.link.sent_of(GraspConfirmed) == [GraspConfirmed(MISSION, 1)]


def test_a_retry_request_carries_the_scope():
    rig = Rig()
    rig.hang_then_land()
    rig.start(2, rig.pose_now(1.0), mission_id=MISSION)
    rig.run_for(0.5)
    rig.world.tilt_rad = math.radians(60.0)
    rig.run_for(3.0)
    assert rig.link.sent_of(RetryRequest) == [RetryRequest(RetryReason.UNSTABLE, MISSION, 2)]


def test_an_old_start_of_an_earlier_attempt_does_nothing():
    rig = Rig()
    rig.hang_then_land()
    rig.start(2, rig.pose_now(1.0), mission_id=MISSION)
    rig.run_for(1.5)
    rig.start(1, mission_id=MISSION)  # e.g. attempt 1's start, replayed with its signature
    records = rig.run_for(0.5)
    assert records[0].received == ["StartMission"]
    assert (rig.runtime.mission_id, rig.runtime.attempt) == (MISSION, 2)
    assert rig.runtime.estimator.attempt == 1  # no new start event
    assert records[0].v_mps > 0.1  # the gait was not reset: still walking at speed
    assert rig.runtime.ignored_commands["StartMission"] == 1


def test_a_start_of_a_mission_left_behind_does_nothing():
    rig = Rig()
    rig.hang_then_land()
    rig.start(1, rig.pose_now(1.0), mission_id=OTHER_MISSION)
    rig.run_for(0.5)
    rig.link.deliver(AbortMission("retrieved", OTHER_MISSION, 1))
    rig.run_for(0.5)
    rig.start(1, rig.pose_now(1.0), mission_id=MISSION)  # the next mission
    rig.run_for(1.0)
    rig.start(2, mission_id=OTHER_MISSION)  # the old mission's id
    records = rig.run_for(0.5)
    assert (rig.runtime.mission_id, rig.runtime.attempt) == (MISSION, 1)
    assert rig.runtime.mode == "ground" and records[0].v_mps > 0.1
    assert rig.runtime.ignored_commands["StartMission"] == 1


def test_a_repeated_start_does_not_bring_a_robot_waiting_for_its_retry_back():
    rig = Rig()
    rig.hang_then_land()
    rig.start(1, rig.pose_now(1.0), mission_id=MISSION)
    rig.run_for(0.5)
    rig.world.tilt_rad = math.radians(60.0)
    rig.run_for(3.0)
    assert rig.runtime.mode == "retry_wait"
    rig.start(1, mission_id=MISSION)
    records = rig.run_for(0.5)
    assert rig.runtime.mode == "retry_wait" and np.allclose(records[-1].joints, STABILIZING)
    assert rig.runtime.ignored_commands["StartMission"] == 0  # a repeat, not a stale start


def test_an_abort_of_another_attempt_or_mission_is_ignored_and_counted():
    rig = Rig()
    rig.hang_then_land()
    rig.start(2, rig.pose_now(1.0), mission_id=MISSION)
    rig.run_for(1.5)
    rig.link.deliver(
        AbortMission("link_lost", MISSION, 1),  # a late copy from attempt 1
        AbortMission("operator", OTHER_MISSION, 2),
        AbortMission("operator"),  # unscoped
    )
    records = rig.run_for(0.5)
    assert rig.runtime.mode == "ground" and records[-1].v_mps > 0.1
    assert rig.runtime.ignored_commands == {"StartMission": 0, "AbortMission": 3}
    rig.link.deliver(AbortMission("operator", MISSION, 2))
    records = rig.run_for(0.5)
    assert rig.runtime.mode == "waiting" and records[-1].v_mps == 0.0


def test_an_abort_while_the_legs_close_on_the_case_keeps_them_closed():
    """The drone gives up (a timeout, a lost link) as the legs close: they may hold the case,
    so they stay closed and the drone's load check decides; opening could drop it."""
    rig = Rig()
    rig.land_over_case(mission_id=MISSION)
    rig.run_for(0.6)  # settled, closing
    assert rig.runtime.behaviours.legs_closed_on_case
    rig.link.deliver(AbortMission("ground_timeout", MISSION, 1))
    records = rig.run_for(1.0)
    assert rig.runtime.mode == "retrieving"
    assert all(np.allclose(r.joints, GRASP) for r in records)
