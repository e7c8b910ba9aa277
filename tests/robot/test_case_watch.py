"""The robot's watch on the held case while it is reeled up (spibot.robot.case_watch)."""

from __future__ import annotations

import numpy as np
from runtime_rig import GRASP, Rig

from spibot.core.messages import GraspConfirmed, RetryReason, RetryRequest
from spibot.devices import RangeReading
from spibot.robot.case_watch import CaseWatch, CaseWatchParams


def _feed(watch: CaseWatch, t0: float, t1: float, front, rear, period_s: float = 0.1) -> None:
    for t in np.arange(t0, t1, period_s):
        watch.on_range(RangeReading(float(t), "front", front))
        watch.on_range(RangeReading(float(t) + period_s / 2, "rear", rear))


def test_a_case_under_either_sensor_is_held():
    watch = CaseWatch()
    watch.start(0.0)
    _feed(watch, 0.0, 5.0, front=2.4, rear=0.05)  # off-centre: only the rear sees it
    assert not watch.lost(5.0)
    _feed(watch, 5.0, 10.0, front=2.4, rear=None)  # the lid inside the rear's blind zone
    assert not watch.lost(10.0)


def test_far_echoes_from_both_for_lost_s_are_a_lost_case_a_near_one_restarts_the_wait():
    p = CaseWatchParams()
    watch = CaseWatch(p)
    watch.start(0.0)
    _feed(watch, 0.0, 2.0, front=0.05, rear=0.05)
    _feed(watch, 2.0, 2.0 + p.lost_s - 0.2, front=2.5, rear=2.6)
    t_stray = 2.0 + p.lost_s - 0.15
    watch.on_range(RangeReading(t_stray, "rear", 0.06))  # a stray near echo
    _feed(watch, t_stray + 0.05, t_stray + p.lost_s - 0.05, front=2.5, rear=2.6)
    assert not watch.lost(t_stray + p.lost_s - 0.05)
    _feed(watch, t_stray + p.lost_s - 0.05, t_stray + p.lost_s + 0.1, front=2.5, rear=2.6)
    assert watch.lost(t_stray + p.lost_s + 0.1)


def test_silent_or_echoless_sensors_say_nothing_and_an_unstarted_watch_never_fires():
    watch = CaseWatch()
    assert not watch.lost(100.0)  # not started
    watch.start(0.0)
    assert not watch.lost(10.0)  # started, but no reading came in
    _feed(watch, 0.0, 10.0, front=None, rear=2.5)  # the front hears nothing
    assert not watch.lost(10.0)
    watch.stop()
    _feed(watch, 10.0, 20.0, front=2.5, rear=2.5)
    assert not watch.lost(20.0)


def test_dragging_the_case_over_the_ground_is_not_a_loss():
    # Lifting, before the case leaves the ground: one sensor past the case edge sees the
    # ground 0.13-0.4 m away, the other has the lid in its blind zone (grass seed 160061).
    watch = CaseWatch()
    watch.start(0.0)
    _feed(watch, 0.0, 5.0, front=0.4, rear=None)
    assert not watch.lost(5.0)


def test_sensors_that_never_saw_the_case_say_nothing():
    # An off-centre grip with the lid under neither cone: both read the ground beside the
    # case at the grasp, and it falls away as the robot is lifted (pontoon seed 1000).
    watch = CaseWatch()
    _feed(watch, -1.0, 0.0, front=0.15, rear=0.15)
    watch.start(0.0)
    for k, t in enumerate(np.arange(0.0, 3.0, 0.1)):
        _feed(
            watch, float(t), float(t) + 0.1, front=0.15 + 0.3 * k * 0.1, rear=0.16 + 0.3 * k * 0.1
        )
    assert not watch.lost(3.0)
    # A missing echo now and then is a dropout, not the lid in the blind zone.
    watch = CaseWatch()
    watch.start(0.0)
    _feed(watch, 0.0, 1.0, front=0.15, rear=0.15)
    watch.on_range(RangeReading(1.0, "rear", None))
    _feed(watch, 1.0, 4.0, front=2.0, rear=2.0)
    assert not watch.lost(4.0)
    # One that saw the lid just before the grasp does watch: the case falls away from it.
    watch = CaseWatch()
    _feed(watch, -1.0, 0.0, front=0.05, rear=0.15)
    watch.start(0.0)
    _feed(watch, 0.0, 2.0, front=2.0, rear=2.0)
    assert watch.lost(2.0)


def test_a_drop_seen_through_dropouts_is_a_loss():
    # After a drop the deck 3 m down echoes now and then: far echoes alternate with none.
    watch = CaseWatch()
    _feed(watch, -1.0, 0.0, front=0.05, rear=0.05)
    watch.start(0.0)
    for k, t in enumerate(np.arange(0.0, 2.0, 0.1)):
        far = 3.3 if k % 3 != 1 else None
        _feed(watch, float(t), float(t) + 0.1, front=far, rear=far)
    assert watch.lost(2.0)


def _grasped_rig() -> Rig:
    rig = Rig()
    rig.land_over_case()
    rig.run_for(3.0)
    assert len(rig.link.sent_of(GraspConfirmed)) == 1
    return rig


def test_the_runtime_reports_a_case_lost_on_the_way_up_once_and_keeps_squeezing():
    rig = _grasped_rig()
    rig.set_ground_under(front=0.05, rear=0.05)  # lifted, the lid just under the sensors
    rig.run_for(4.0)
    assert rig.link.sent_of(RetryRequest) == []
    rig.set_ground_under(front=2.6, rear=2.7)  # the case fell: the deck far below
    records = rig.run_for(3.0)
    (request,) = rig.link.sent_of(RetryRequest)
    assert request.reason is RetryReason.TARGET_DROPPED and request.attempt == 1
    sent_at = next(i for i, r in enumerate(records) if any("target_dropped" in s for s in r.sent))
    lost_s = CaseWatchParams().lost_s
    assert lost_s - 0.05 <= sent_at * 0.02 <= lost_s + 0.25
    assert rig.runtime.mode == "retrieving"
    assert all(np.allclose(r.joints, GRASP) for r in records)  # a wrong verdict drops nothing


def test_a_case_held_off_centre_all_the_way_up_is_never_reported():
    rig = _grasped_rig()
    rig.set_ground_under(front=2.6, rear=0.06)
    rig.run_for(10.0)
    assert rig.link.sent_of(RetryRequest) == []
