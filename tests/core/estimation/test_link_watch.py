"""LinkWatch (spibot.core.estimation.link_watch): silence -> loss -> restore, one event each.

Used by the robot runtime and the drone's mission manager alike; tested here beside the
robot's failsafe that relies on it.
"""

from __future__ import annotations

import json

import pytest

from spibot.core.estimation.link_watch import LinkChange, LinkWatch


def test_silence_longer_than_the_timeout_is_a_loss_and_the_next_frame_restores():
    watch = LinkWatch(3.0)
    changes = []
    for k in range(0, 200):
        t = k * 0.1
        if t < 5.0 or t >= 12.0:
            watch.heard(t)
        change = watch.update(t, "ground" if t < 10 else "retract")
        if change is not None:
            changes.append((round(t, 1), change))
    assert changes == [(8.0, LinkChange.LOST), (12.0, LinkChange.RESTORED)]
    (event,) = watch.events
    assert event.t_last_heard == pytest.approx(4.9) and event.t_lost == pytest.approx(8.0)
    assert event.t_restored == pytest.approx(12.0)
    assert event.silence_s == pytest.approx(7.1)
    assert (event.state_lost, event.state_restored) == ("ground", "retract")
    assert not watch.lost and watch.losses == 1
    assert watch.longest_silence_s == pytest.approx(7.1)
    json.dumps(event.to_dict())


def test_never_heard_counts_from_the_first_update():
    watch = LinkWatch(3.0)
    assert watch.update(10.0, "boot") is None
    assert watch.update(13.0, "boot") is None
    assert watch.update(13.1, "boot") is LinkChange.LOST
    assert watch.events[0].t_last_heard == 10.0 and watch.silent_for(14.0) == pytest.approx(4.0)


def test_an_old_heartbeat_time_heard_again_does_not_restore():
    watch = LinkWatch(1.0)
    watch.heard(0.0)
    watch.update(0.0, "a")
    assert watch.update(1.5, "a") is LinkChange.LOST
    watch.heard(0.0)  # the same last heartbeat, polled again
    assert watch.update(1.6, "a") is None and watch.lost


def test_memory_is_bounded_however_often_the_link_flaps():
    watch = LinkWatch(0.5, max_events=4)
    t = 0.0
    for _ in range(50):
        watch.heard(t)
        watch.update(t, "x")
        t += 1.0
        watch.update(t, "x")  # 1 s of silence: lost
    assert watch.losses == 50 and len(watch.events) == 4


def test_timeout_must_be_positive():
    with pytest.raises(ValueError):
        LinkWatch(0.0)
