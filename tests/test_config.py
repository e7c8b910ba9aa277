"""Config loading: bad files give a ConfigError that names the field and the reason."""

import pytest
from pydantic import BaseModel, ConfigDict, Field

from spibot.config import ConfigError, ParamsModel, load_model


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


class Inner(ParamsModel):
    gain: float = Field(1.0, gt=0)
    enabled: bool = True


class Outer(ParamsModel):
    inner: Inner = Field(default_factory=Inner)


@pytest.mark.parametrize(
    ("text", "field", "words"),
    [
        ("inner:\n  gain: true\n", "inner.gain", "not true"),
        ("inner:\n  gain: .inf\n", "inner.gain", "finite"),
        ("inner:\n  gain: .nan\n", "inner.gain", "finite"),
        ("inner:\n  gain: 1e400\n", "inner.gain", "finite"),
        ("inner:\n  enabled: 3\n", "inner.enabled", "bool"),
        ("inner:\n  enabled: 'off'\n", "inner.enabled", "bool"),
        ("inner:\n  gain: fast\n", "inner.gain", "not the text"),
        ("inner:\n  gain: 1e12\n", "inner.gain", "physical range"),
    ],
)
def test_params_models_refuse_booleans_and_non_finite_numbers(tmp_path, text, field, words):
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as caught:
        load_model(Outer, path)
    message = str(caught.value)
    assert f"  - {field}: " in message and words in message
    assert "Value error" not in message  # pydantic's wrapper is dropped


def test_yaml_and_encoding_errors_are_one_line(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("a: [1, 2\n")
    with pytest.raises(ConfigError) as caught:
        load_model(Example, path)
    assert "\n" not in str(caught.value) and "line 2" in str(caught.value)
    path.write_bytes("rate_hz: 3 # \xe9\n".encode("latin-1"))
    with pytest.raises(ConfigError, match="not UTF-8"):
        load_model(Example, path)
    path.write_text("- 1\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_model(Example, path)
