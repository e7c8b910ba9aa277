"""`spibot mission` from the command line: outputs, errors, and a log that survives a kill."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from typer.testing import CliRunner

from spibot.cli import app
from spibot.logs.mcap_log import read_log

runner = CliRunner()


def test_bad_scenario_and_planner_exit_nonzero_with_message(tmp_path):
    result = runner.invoke(app, ["mission", "--scenario", "moon", "--out", str(tmp_path)])
    assert result.exit_code != 0
    assert "moon" in result.output and "pontoon" in result.output
    result = runner.invoke(app, ["mission", "--planner", "magic", "--out", str(tmp_path)])
    assert result.exit_code != 0 and "--planner" in result.output


def test_bad_config_names_the_field(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("selection:\n  T_d_m: 3.0\n")
    result = runner.invoke(app, ["mission", "--config", str(cfg), "--out", str(tmp_path)])
    assert result.exit_code != 0
    assert "selection.T_d_m" in result.output


def test_mission_command_writes_report_pictures_and_log(tmp_path):
    cfg = tmp_path / "short.yaml"
    cfg.write_text("max_sim_time_s: 42\n")  # stops in the ground phase: a failed mission
    out = tmp_path / "run"
    result = runner.invoke(
        app,
        ["mission", "--scenario", "flat", "--seed", "2", "--out", str(out), "--config", str(cfg)],
    )
    assert result.exit_code == 0, result.output
    report = json.loads((out / "report.json").read_text())
    assert report["success"] is False and report["claimed_success"] is False
    for name in ("timeline.png", "trajectory.png", "log.mcap"):
        assert (out / name).stat().st_size > 1000
    topics = {topic for topic, _, _ in read_log(out / "log.mcap")}
    assert {"/robot/tick", "/robot/readings", "/truth", "/link/robot", "/events"} <= topics


def test_log_of_a_killed_mission_is_readable(tmp_path):
    out = tmp_path / "killed"
    env = {**os.environ, "MUJOCO_GL": "egl"}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "spibot.cli",
            "mission",
            "--scenario",
            "flat",
            "--seed",
            "1",
            "--out",
            str(out),
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    log = out / "log.mcap"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (log.exists() and log.stat().st_size > 200_000):
        time.sleep(0.2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not (out / "report.json").exists()  # it really died mid-mission
    messages = list(read_log(log))
    ticks = [t for topic, t, _ in messages if topic == "/robot/tick"]
    assert len(ticks) > 100 and ticks == sorted(ticks)
    assert Path(str(log).replace(".mcap", ".events.jsonl")).exists()
