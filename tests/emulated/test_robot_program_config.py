"""`spibot robot --config FILE.yaml`: the runtime and selection sections reach the robot program.

The real `spibot robot` command, in-process, on the emulated servo bus (pty) and the emulated
I2C/GPIO backends with a `loop://` radio: the values of its `--config` are what the loop ran
with (its summary's `params`), and a bad file is refused before any device opens, with the
field or the section named.
"""

from __future__ import annotations

import json

import pytest
import yaml
from emu_support import servo_line
from typer.testing import CliRunner

from spibot.cli import app
from spibot.config import ConfigError
from spibot.link.keys import generate_key
from spibot.robot.program_config import RobotProgramParams, load_robot_params


def _robot_args(tmp_path, port: str, *extra: str) -> list[str]:
    hardware = {
        "servo_bus": {"port": port},
        "servo_direction": None,
        "gpio_backend": "emulated",
        "i2c_backend": "emulated",
        "emulated": {"echo_timing": "edges"},
    }
    (tmp_path / "robot.yaml").write_text(yaml.safe_dump(hardware))
    generate_key(tmp_path / "link.key")
    return ["robot", "--hardware-config", str(tmp_path / "robot.yaml"), "--radio", "loop://",
            "--link-key", str(tmp_path / "link.key"), "--seconds", "0.3",
            "--log-dir", str(tmp_path / "logs"), *extra]  # fmt: skip


def test_a_changed_value_reaches_the_robot_program(tmp_path):
    params = {
        "runtime": {"link_failsafe_s": 4.25, "status_period_s": 0.25},
        "selection": {"C_a": 3.5},
    }
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    line = servo_line()
    try:
        args = _robot_args(tmp_path, line.slave_path, "--config", str(tmp_path / "params.yaml"))
        result = CliRunner().invoke(app, args)
    finally:
        line.close()
    assert result.exit_code == 0, result.output
    (summary_path,) = (tmp_path / "logs").glob("robot-*.summary.json")
    summary = json.loads(summary_path.read_text())
    ran = summary["params"]
    assert ran["source"] == str(tmp_path / "params.yaml")
    assert ran["runtime"]["link_failsafe_s"] == 4.25 and ran["runtime"]["status_period_s"] == 0.25
    assert ran["selection"]["C_a"] == 3.5
    assert ran["selection"]["C_d"] == RobotProgramParams().selection.C_d  # the rest: defaults
    assert summary["emulated_devices"]["ultrasonic_front"]["echo_timing"] == "edges"


def test_without_config_the_defaults_are_recorded(tmp_path):
    line = servo_line()
    try:
        result = CliRunner().invoke(app, _robot_args(tmp_path, line.slave_path))
    finally:
        line.close()
    assert result.exit_code == 0, result.output
    (summary_path,) = (tmp_path / "logs").glob("robot-*.summary.json")
    ran = json.loads(summary_path.read_text())["params"]
    assert ran["source"] is None
    assert ran == RobotProgramParams().summary(None)


@pytest.mark.parametrize(
    ("text", "needles"),
    [
        ("runtime: {link_failsafe_s: -1}\n", ["runtime.link_failsafe_s", "greater than 0"]),
        ("selection: {C_a: fast}\n", ["selection.C_a", "number"]),
        ("runtime: {gait_speed: 2}\n", ["runtime.gait_speed", "Extra inputs"]),
        ("drone: {max_attempts: 2}\n", ["drone", "not the robot's", "drone.yaml"]),
        ("- runtime\n", ["mapping"]),
    ],
)
def test_a_bad_config_is_refused_naming_the_field(tmp_path, text, needles):
    path = tmp_path / "params.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as error:
        load_robot_params(path)
    for needle in needles:
        assert needle in str(error.value)
    args = _robot_args(tmp_path, "/dev/null-no-bus", "--config", str(path))
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, result.output  # before any device is opened
    assert needles[0] in result.output and "Traceback" not in result.output
    assert not (tmp_path / "logs").exists()
