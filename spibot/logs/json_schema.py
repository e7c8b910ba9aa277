"""JSON schemas of the log's JSON topics, in the subset Foxglove reads.

Foxglove turns a channel's JSON schema into field types for its Plot, Raw Messages and
State Transitions panels, and refuses the whole schema (the topic then shows no fields) if a
field is not one of: `boolean`, `string`, `number`, `integer`, `object` (with `properties`),
or `array` whose `items` are one of the first five (no arrays of arrays, no `null`, no type
lists, no `anyOf`). A value may still be `null` at run time; the schema names its type when
there is one. `foxglove_schema_problems` checks a schema against these rules, the builders
below write schemas that pass, and `schema_for` derives one from a first message.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Iterable, Mapping
from typing import Any

SCALAR_TYPES = ("boolean", "string", "number", "integer")


def _typed(kind: str, description: str | None) -> dict:
    schema: dict[str, Any] = {"type": kind}
    if description:
        schema["description"] = description
    return schema


def number(description: str | None = None) -> dict:
    """A float (null when there is no value)."""
    return _typed("number", description)


def integer(description: str | None = None) -> dict:
    """A count or an id (Foxglove reads it as uint32: never negative)."""
    return _typed("integer", description)


def string(description: str | None = None) -> dict:
    return _typed("string", description)


def boolean(description: str | None = None) -> dict:
    return _typed("boolean", description)


def array(items: dict, description: str | None = None) -> dict:
    """A list of scalars or objects (not of lists)."""
    return _typed("array", description) | {"items": items}


def obj(properties: Mapping[str, dict], description: str | None = None) -> dict:
    return _typed("object", description) | {"properties": dict(properties)}


def numbers(names: Iterable[str], description: str | None = None) -> dict:
    """An object of named floats (e.g. one per action or per joint)."""
    return obj({name: number() for name in names}, description)


def _derive(value: Any) -> dict | None:
    """The schema of one value, or None when it cannot be typed (a list of lists, an empty
    list)."""
    if isinstance(value, bool):
        return boolean()
    if value is None or isinstance(value, int | float):
        return number()  # null: no type seen yet; the status fields that start null are numbers
    if isinstance(value, str):
        return string()
    if isinstance(value, Mapping):
        properties = {str(k): _derive(v) for k, v in value.items()}
        return obj({k: v for k, v in properties.items() if v is not None})
    if isinstance(value, list | tuple):
        if not value:
            return None  # items of unknown type (they may even be lists)
        item = _derive(value[0])
        if item is None or item["type"] == "array":
            return None
        return array(item)
    return None


def schema_for(value: Any) -> dict:
    """A Foxglove-readable schema derived from a first message (an object).

    Fields it cannot type (lists of lists, empty lists) are left out of the schema, not of
    the messages; a null is typed as a number.
    """
    derived = _derive(value) if isinstance(value, Mapping) else None
    return derived if derived is not None else obj({})


def _annotation_schema(annotation: Any) -> dict | None:
    origin = typing.get_origin(annotation)
    if annotation is bool:
        return boolean()
    if annotation in (int, float):
        return number()
    if annotation is str:
        return string()
    if origin in (tuple, list):
        items = [a for a in typing.get_args(annotation) if a is not Ellipsis]
        item = _annotation_schema(items[0]) if items else None
        return array(item) if item is not None and item["type"] != "array" else None
    if origin in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(annotation) if a is not type(None)]
        return _annotation_schema(options[0]) if len(options) == 1 else None
    return None


def dataclass_schema(cls: type) -> dict:
    """The schema of a dataclass's `asdict()` from its field types (untypable fields left out)."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: _annotation_schema(hints[f.name]) for f in dataclasses.fields(cls)}
    return obj({name: schema for name, schema in fields.items() if schema is not None})


def _field_problems(schema: Any, where: str) -> list[str]:
    if not isinstance(schema, Mapping):
        return [f"{where}: not a schema object"]
    one_of = schema.get("oneOf")
    if isinstance(one_of, list):
        ok = all(isinstance(alt, Mapping) and isinstance(alt.get("const"), int) for alt in one_of)
        return [] if ok else [f"{where}: oneOf alternatives must be number constants"]
    kind = schema.get("type")
    if kind in SCALAR_TYPES:
        encoding = schema.get("contentEncoding")
        if encoding is not None and (kind != "string" or encoding != "base64"):
            return [f"{where}: unsupported contentEncoding {encoding!r}"]
        return []
    if kind == "object":
        return object_problems(schema, where)
    if kind == "array":
        items = schema.get("items")
        if not isinstance(items, Mapping) or items.get("type") not in (*SCALAR_TYPES, "object"):
            return [f"{where}: array items must be scalars or objects"]
        return _field_problems(items, f"{where}[]")
    return [f"{where}: unsupported type {kind!r}"]


def object_problems(schema: Mapping, where: str = "") -> list[str]:
    """What Foxglove would refuse in an object schema (empty: it reads all of it)."""
    if schema.get("type") != "object":
        return [f"{where or 'root'}: expected type object"]
    properties = schema.get("properties")
    if not isinstance(properties, Mapping):
        return [f"{where or 'root'}: object without properties"]
    problems: list[str] = []
    for name, field in properties.items():
        problems += _field_problems(field, f"{where}.{name}" if where else str(name))
    return problems


def foxglove_schema_problems(schema: Mapping) -> list[str]:
    """Why Foxglove would not read this message schema; empty when it would."""
    return object_problems(schema)
