"""`spibot mission` from the command line: outputs, errors, and a log that survives a kill."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink2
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
    assert {"/link/drone", "/link/frames"} <= topics
    link = report["link"]
    assert list(link)[:5] == ["channel", "robot_endpoint", "drone_endpoint", "robot", "drone"]
    for side in ("robot", "drone"):
        assert set(link[side]) == {
            "frames_accepted",
            "rejected_unsigned",
            "rejected_bad_signature",
            "rejected_replay",
            "rejected_v1",
            "rejected_other",
            "heartbeats_received",
            "link_losses",
        }
        assert link[side]["frames_accepted"] > 0


def test_mission_with_a_key_file_and_an_intruder(tmp_path):
    # The key file's .state keeps the signing timestamps from one run to the next: a second
    # run with the same key signs above the first, so none of its genuine frames look replayed.
    cfg = tmp_path / "short.yaml"
    cfg.write_text("max_sim_time_s: 20\n")
    key = tmp_path / "link.key"
    assert runner.invoke(app, ["keygen", "--out", str(key)]).exit_code == 0
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=191)  # the drone's address
    start = mavlink2.MAVLink_command_long_message(2, 25, 31010, 0, 1, 0, 0, 0, 0, 0, 0)
    unsigned_start = start.pack(mav).hex()
    intruder = tmp_path / "intruder.jsonl"
    intruder.write_text(f'{{"t": 5.0, "to": "robot", "hex": "{unsigned_start}"}}\n\n')
    reports = []
    for run, extra in enumerate(([], ["--intruder", str(intruder)])):
        out = tmp_path / f"run{run}"
        args = ["mission", "--scenario", "flat", "--seed", "2", "--out", str(out)]
        args += ["--config", str(cfg), "--link-key", str(key), *extra]
        result = runner.invoke(app, args)
        assert result.exit_code == 0, result.output
        reports.append(json.loads((out / "report.json").read_text()))
        assert (tmp_path / "link.key.state").exists()  # saved at the mission's end
    first, second = reports
    assert second["actions"] == first["actions"]
    for side in ("robot", "drone"):
        assert second["link"][side]["rejected_replay"] == 0
        assert second["link"][side]["frames_accepted"] == first["link"][side]["frames_accepted"]
    assert first["link"]["robot"]["rejected_unsigned"] == 0
    assert second["link"]["robot"]["rejected_unsigned"] == 1
    injected = second["link"]["channel"]["drone_to_robot"]["bytes_injected"]
    assert injected == len(unsigned_start) // 2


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
