"""The robot topics' schemas declare every field the three planners and the runtime write."""

from __future__ import annotations

from dataclasses import asdict

import pytest

from spibot.core.mission_state import MissionState
from spibot.core.planners import PLANNER_NAMES, make_planner
from spibot.logs.json_schema import dataclass_schema, foxglove_schema_problems
from spibot.logs.robot_schemas import (
    DECISION_SCHEMA,
    FIG5_SCHEMA,
    MISSION_STATE_SCHEMA,
    READINGS_SCHEMA,
    SELECTION_SCHEMA,
    SERVOS_SCHEMA,
    TICK_SCHEMA,
)

TYPES = {bool: "boolean", str: "string", float: "number", int: "number", dict: "object"}


def undeclared(value: dict, schema: dict, where: str = "") -> list[str]:
    """Fields of `value` its schema does not declare, or declares with another type."""
    missing = []
    for key, item in value.items():
        field = schema["properties"].get(key)
        path = f"{where}.{key}" if where else key
        kind = TYPES.get(type(item), "array")
        if field is None:
            missing.append(path)
        elif item is not None and field["type"] != kind:
            missing.append(f"{path}: {type(item).__name__} is not {field['type']}")
        elif isinstance(item, dict):
            missing += undeclared(item, field, path)
    return missing


@pytest.mark.parametrize("schema", [TICK_SCHEMA, READINGS_SCHEMA, SELECTION_SCHEMA, FIG5_SCHEMA])
def test_the_robot_schemas_are_foxglove_readable(schema):
    assert foxglove_schema_problems(schema) == []
    assert foxglove_schema_problems(SERVOS_SCHEMA) == []


@pytest.mark.parametrize("planner", PLANNER_NAMES)
def test_every_planner_record_field_is_declared(planner):
    state = MissionState(True, True, 0.4, 0.8, False, False)
    brain = make_planner(planner)
    for t in (0.0, 0.02, 5.0):
        record = brain.decide(state, t).record
        assert undeclared(record, DECISION_SCHEMA) == [], planner
    assert undeclared(asdict(state), MISSION_STATE_SCHEMA) == []


def test_a_dataclass_schema_follows_the_field_types():
    from spibot.sim.truth import Truth

    schema = dataclass_schema(Truth)
    props = schema["properties"]
    assert props["robot_xy"] == {"type": "array", "items": {"type": "number"}}
    assert props["target_touching_robot"] == {"type": "boolean"}
    assert props["t"] == {"type": "number"} and len(props) == len(Truth.__dataclass_fields__)
