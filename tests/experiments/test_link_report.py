"""The report's `link` block: per-side verdict counters and each program's link-loss events."""

from __future__ import annotations

from types import SimpleNamespace

from spibot.experiments.mission.link_report import (
    SIDE_COUNTERS,
    failsafe_events,
    link_block,
    side_counters,
)


class _Endpoint:
    def __init__(self, **counts: int) -> None:
        self.stats = {"frames_ok": 9, "signing_enabled": 1, **counts}


class _Event:
    def to_dict(self) -> dict:
        return {"t_lost": 12.0, "response": "hold"}


def test_side_counters_pick_the_verdicts_and_default_to_zero():
    counts = side_counters({"frames_accepted": 5, "rejected_replay": 2, "frames_ok": 9})
    assert list(counts) == list(SIDE_COUNTERS)
    assert counts["frames_accepted"] == 5 and counts["rejected_replay"] == 2
    assert counts["rejected_v1"] == 0 and "frames_ok" not in counts


def test_link_block_keeps_the_old_keys_and_adds_sides_and_failsafes():
    channel = SimpleNamespace(stats={"drone_to_robot": {}, "robot_to_drone": {}})
    robot = SimpleNamespace(link_losses=[_Event()])
    drone_summary = SimpleNamespace(link_losses=({"t_lost": 30.0, "response": "wait"},))
    block = link_block(channel, _Endpoint(rejected_unsigned=3), _Endpoint(), robot, drone_summary)
    assert list(block) == [
        "channel",
        "robot_endpoint",
        "drone_endpoint",
        "robot",
        "drone",
        "robot_failsafes",
        "drone_failsafes",
    ]
    assert block["robot"]["rejected_unsigned"] == 3 and block["drone"]["rejected_unsigned"] == 0
    assert block["robot_endpoint"]["frames_ok"] == 9
    assert block["robot_failsafes"] == [{"t_lost": 12.0, "response": "hold"}]
    assert block["drone_failsafes"] == [{"t_lost": 30.0, "response": "wait"}]


def test_a_program_without_link_failsafes_has_no_block():
    assert failsafe_events(object()) is None
    channel = SimpleNamespace(stats={})
    block = link_block(channel, _Endpoint(), _Endpoint(), object(), None)
    assert "robot_failsafes" not in block and "drone_failsafes" not in block
