"""Parameter models and loading them from YAML, with errors that name the field and the reason.

Every parameter model derives from `ParamsModel`: unknown fields are refused, numbers must be
finite (no `.inf` / `.nan` from YAML), and a boolean is never taken for a number (pydantic
would read `hysteresis: true` as 1.0). Bounds that make a value physical sit on each field.
"""

from __future__ import annotations

import math
import types
import typing
from pathlib import Path
from typing import Any, TypeVar, Union

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, model_validator


def _admits_bool(annotation: object) -> bool:
    if annotation is bool or annotation is Any or annotation is object:
        return True
    if typing.get_origin(annotation) in (Union, types.UnionType):
        return any(_admits_bool(arg) for arg in typing.get_args(annotation))
    if typing.get_origin(annotation) is typing.Literal:
        return any(isinstance(arg, bool) for arg in typing.get_args(annotation))
    return False


MAX_MAGNITUDE = 1e9
"""No parameter of this system is physical beyond this (the largest real one is an FSR's
~10 MOhm): a catch-all bound on every number; the fields carry their own tighter ones."""


def _is_number_type(annotation: object) -> bool:
    if annotation in (int, float):
        return True
    if typing.get_origin(annotation) in (Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return bool(args) and all(a in (int, float) for a in args)
    return False


def _check_kind(name: str, annotation: object, value: object) -> None:
    """Strict booleans, numbers that are numbers (not text, not booleans), within range."""
    if annotation is bool and not isinstance(value, bool):
        raise FieldValueError(name, f"expected a bool (true or false), not {value!r}")
    if isinstance(value, bool):
        if not _admits_bool(annotation):
            raise FieldValueError(name, f"expected a number or text, not {str(value).lower()}")
        return
    if _is_number_type(annotation):
        if isinstance(value, str):
            # PyYAML (YAML 1.1) reads 1e-3 or 1.0e6 as text: take text that spells a number.
            try:
                value = float(value)
            except ValueError:
                raise FieldValueError(name, f"expected a number, not the text {value!r}") from None
        # non-finite values are left to pydantic's own 'finite number' message
        if isinstance(value, int | float) and math.isfinite(value) and abs(value) > MAX_MAGNITUDE:
            raise FieldValueError(name, f"{value!r} is outside any physical range (|x| <= 1e9)")


class FieldValueError(ValueError):
    """A model-level check that blames one field: its name joins the error's location."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


class ParamsModel(BaseModel):
    """Base of every parameter model: strict about unknown fields, non-finite numbers, booleans."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    # A model validator, not a field one: pydantic refuses "before" field validators on the
    # discriminator fields of tagged unions (the terrain kinds).
    @model_validator(mode="before")
    @classmethod
    def _no_boolean_for_a_number(cls, data: object) -> object:
        if isinstance(data, dict):
            for name, value in data.items():
                field = cls.model_fields.get(name) if isinstance(name, str) else None
                if field is not None:
                    _check_kind(name, field.annotation, value)
        return data


ModelT = TypeVar("ModelT", bound=BaseModel)


class ConfigError(ValueError):
    """A configuration file or value is wrong; the message says where and why."""


def error_items(error: ValidationError) -> list[tuple[str, str]]:
    """(dotted field, message) of every problem in `error` ("" for the model as a whole)."""
    items = []
    for item in error.errors():
        loc = tuple(str(part) for part in item["loc"])
        message = item["msg"].removeprefix("Value error, ")  # pydantic's wrapper adds nothing
        cause = item.get("ctx", {}).get("error")
        if isinstance(cause, FieldValueError):
            loc, message = (*loc, cause.field), str(cause)
        items.append((".".join(loc), message))
    return items


def format_validation_error(error: ValidationError, source: str) -> str:
    lines = [f"invalid configuration in {source}:"]
    for field, message in error_items(error):
        lines.append(f"  - {field or '<root>'}: {message}")
    return "\n".join(lines)


def validate_model(model: type[ModelT], data: object, source: str = "<data>") -> ModelT:
    try:
        return model.model_validate(data)
    except ValidationError as error:
        raise ConfigError(format_validation_error(error, source)) from None


def _yaml_problem(error: yaml.YAMLError) -> str:
    """PyYAML's complaint on one line: the problem and where (its own text spans lines)."""
    problem = getattr(error, "problem", None) or str(error).splitlines()[0]
    mark = getattr(error, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return f"{problem}{where}"


def load_model(model: type[ModelT], path: str | Path | None) -> ModelT:
    """Read `path` (YAML) into `model`; no path gives the defaults."""
    if path is None:
        return model()
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ConfigError(f"cannot read config file {path}: {error.strerror}") from None
    except UnicodeDecodeError as error:
        raise ConfigError(f"config file {path} is not UTF-8 text: {error.reason}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ConfigError(f"config file {path} is not valid YAML: {_yaml_problem(error)}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(
            f"config file {path} must hold a mapping of fields, not {type(data).__name__}"
        )
    return validate_model(model, data, str(path))
