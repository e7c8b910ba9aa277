"""Config loading: bad files give a ConfigError that names the field and the reason."""

import pytest
from pydantic import BaseModel, ConfigDict, Field

from spibot.config import ConfigError, load_model


class Example(BaseModel):
    model_config = ConfigDict(extra="forbid")
    rate_hz: float = Field(50.0, gt=0)


def test_defaults_without_file():
    assert load_model(Example, None).rate_hz == 50.0


def test_bad_value_names_field(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("rate_hz: -3\n")
    with pytest.raises(ConfigError, match="rate_hz"):
        load_model(Example, path)


def test_unknown_field_rejected(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("rate_hzz: 3\n")
    with pytest.raises(ConfigError, match="rate_hzz"):
        load_model(Example, path)


def test_not_yaml_and_missing_file(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("a: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_model(Example, path)
    with pytest.raises(ConfigError, match="cannot read"):
        load_model(Example, tmp_path / "missing.yaml")
