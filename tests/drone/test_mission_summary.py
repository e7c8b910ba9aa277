"""MissionSummary: typed attributes and the plain dict the mission report stores."""

from __future__ import annotations

import json

import pytest

from spibot.core.constants import GRAVITY_MPS2
from spibot.drone.mission_summary import MissionSummary
from spibot.drone.phases import Outcome, Phase

REPORT_KEYS = [
    "state",
    "outcome",
    "claimed_success",
    "attempts",
    "retries",
    "retry_reasons",
    "hanging_load_n",
    "robot_mass_est_kg",
    "verified_load_n",
    "first_descent_start_t",
    "times",
    "drop_points",
    "target_poses_sent",
    "max_line_speed_cmd_mps",
    "line_speed_limit_mps",
    "transitions",
    "mission_id",
    "link_losses",
    "ignored_commands",
    "longest_link_silence_s",
]


def _summary(**changes) -> MissionSummary:
    fields = dict(
        state=Phase.SUCCEEDED,
        outcome=Outcome.SUCCESS,
        claimed_success=True,
        attempts=2,
        retries=1,
        retry_reasons=("retry_request:unstable",),
        hanging_load_n=21.5,
        verified_load_n=31.0,
        times={"descent_start": (12.0, 60.0), "touchdown": (30.0,)},
        drop_points=((0.0, 0.0), (1.5, 0.8)),
        target_poses_sent=140,
        max_line_speed_cmd_mps=0.09,
        line_speed_limit_mps=0.0987,
        transitions=({"t": 0.0, "from": None, "to": "goto_drop", "reason": "mission start"},),
    )
    fields.update(changes)
    return MissionSummary(**fields)


def test_to_dict_keys_order_and_plain_values():
    d = _summary().to_dict()
    assert list(d) == REPORT_KEYS
    assert d["state"] == "succeeded" and type(d["state"]) is str
    assert d["outcome"] == "success" and type(d["outcome"]) is str
    assert d["retry_reasons"] == ["retry_request:unstable"]
    assert d["times"] == {"descent_start": [12.0, 60.0], "touchdown": [30.0]}
    assert d["drop_points"] == [[0.0, 0.0], [1.5, 0.8]]
    assert d["robot_mass_est_kg"] == 21.5 / GRAVITY_MPS2
    assert d["first_descent_start_t"] == 12.0
    assert isinstance(d["transitions"], list)
    json.dumps(d)


def test_derived_attributes_when_nothing_happened():
    s = _summary(
        state=None, outcome=None, hanging_load_n=None, times={"descent_start": ()}, attempts=0
    )
    assert s.robot_mass_est_kg is None and s.first_descent_start_t is None
    d = s.to_dict()
    assert d["state"] is None and d["outcome"] is None and d["robot_mass_est_kg"] is None


def test_frozen():
    with pytest.raises(AttributeError):
        _summary().attempts = 3  # type: ignore[misc]
