"""JSON schemas in the subset Foxglove reads: the checker, the builders, the derivation."""

from __future__ import annotations

from spibot.logs.json_schema import (
    array,
    foxglove_schema_problems,
    number,
    numbers,
    obj,
    schema_for,
    string,
)


def test_the_checker_refuses_what_foxglove_cannot_type():
    good = obj({"a": number(), "b": array(obj({"c": string()})), "d": numbers(["x", "y"])})
    assert foxglove_schema_problems(good) == []
    bad = {
        "type": "object",
        "properties": {
            "nullable": {"type": ["number", "null"]},
            "null": {"type": "null"},
            "untyped": {},
            "rows": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}},
            "nested": {"type": "object"},
            "any": {"anyOf": [{"type": "number"}, {"type": "string"}]},
        },
    }
    problems = foxglove_schema_problems(bad)
    assert [p.split(":")[0] for p in problems] == [
        "nullable",
        "null",
        "untyped",
        "rows",
        "nested",
        "any",
    ]
    enum = {"oneOf": [{"title": "A", "const": 0}, {"title": "B", "const": 1}]}
    assert foxglove_schema_problems(obj({"level": enum})) == []


def test_a_derived_schema_types_numbers_as_numbers_and_leaves_untypable_lists_out():
    schema = schema_for(
        {
            "ranges": [["front", 0.1, 0.8]],  # a list of lists: not typable, left out
            "force": [0.1, 27],
            "imu": None,  # null at first: typed number
            "ok": True,
            "name": "x",
            "nested": {"k": [1, 2], "empty": []},
        }
    )
    assert foxglove_schema_problems(schema) == []
    props = schema["properties"]
    assert "ranges" not in props
    assert props["force"] == {"type": "array", "items": {"type": "number"}}
    assert props["imu"] == {"type": "number"}
    assert props["ok"] == {"type": "boolean"} and props["name"] == {"type": "string"}
    assert props["nested"]["properties"] == {"k": {"type": "array", "items": {"type": "number"}}}
