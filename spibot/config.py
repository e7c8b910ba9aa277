"""Load validated parameter models from YAML, with errors that name the field and the reason."""

from __future__ import annotations

from pathlib import Path
from typing import TypeVar

import yaml
from pydantic import BaseModel, ValidationError

ModelT = TypeVar("ModelT", bound=BaseModel)


class ConfigError(ValueError):
    """A configuration file or value is wrong; the message says where and why."""


def format_validation_error(error: ValidationError, source: str) -> str:
    lines = [f"invalid configuration in {source}:"]
    for item in error.errors():
        field = ".".join(str(part) for part in item["loc"]) or "<root>"
        lines.append(f"  - {field}: {item['msg']}")
    return "\n".join(lines)


def validate_model(model: type[ModelT], data: object, source: str = "<data>") -> ModelT:
    try:
        return model.model_validate(data)
    except ValidationError as error:
        raise ConfigError(format_validation_error(error, source)) from None


def load_model(model: type[ModelT], path: str | Path | None) -> ModelT:
    """Read `path` (YAML) into `model`; no path gives the defaults."""
    if path is None:
        return model()
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise ConfigError(f"cannot read config file {path}: {error.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ConfigError(f"config file {path} is not valid YAML: {error}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(
            f"config file {path} must hold a mapping of fields, not {type(data).__name__}"
        )
    return validate_model(model, data, str(path))
