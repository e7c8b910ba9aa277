"""`spibot export-model` writes complete scenes for every scenario (assets beside them)."""

from __future__ import annotations

import mujoco
import pytest
from typer.testing import CliRunner

from spibot.cli import app
from spibot.sim.scene import all_scenario_names

runner = CliRunner()


@pytest.mark.parametrize("scenario", all_scenario_names())
def test_exported_scene_loads_from_its_folder(tmp_path, scenario):
    out = tmp_path / scenario / "scene.xml"
    result = runner.invoke(
        app, ["export-model", "--scenario", scenario, "--seed", "3", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    model = mujoco.MjModel.from_xml_path(str(out))
    for name in ("spibot", "target", "drone"):
        model.body(name)
    assert model.sensor("tether_force") is not None


def test_unknown_scenario_is_a_clear_error(tmp_path):
    result = runner.invoke(
        app, ["export-model", "--scenario", "moon", "--out", str(tmp_path / "x.xml")]
    )
    assert result.exit_code != 0
    assert "moon" in result.output and "ship_deck" in result.output
