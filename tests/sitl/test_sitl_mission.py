"""`spibot sitl` end to end: the world, `spibot robot` and `spibot drone` as three processes.

Each test is one seeded mission in lock-step (about a minute of wall time here): the programs
run their real drivers over ptys (servo bus, winch, radios), the emulated I2C/GPIO devices on
the world's sensor block, MAVLink over UDP to the vehicle emulator and the camera over a socket.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from spibot.experiments.mission.config import MissionConfig
from spibot.link.commands import new_mission_id
from spibot.sitl.orchestrator import SitlOptions, run_sitl
from spibot.world.scenarios import sample_episode

pytestmark = pytest.mark.slow

DEVICES = (
    "servo_bus",
    "winch",
    "robot_radio",
    "drone_radio",
    "autopilot",
    "camera",
    "i2c_bus_1",
)


def test_a_seeded_pontoon_mission_with_three_processes(tmp_path):
    report = run_sitl(SitlOptions("pontoon", 1, tmp_path))
    # Robust under CPU load (docs/sitl.md, "What is and is not deterministic"): the HC-SR04
    # echo is timed from stamped edges (emulated.echo_timing: edges), not by polling the wall
    # clock, and in lock-step the servo replies are waited for as long as the world needs.
    # Measured with two CPU hogs beside it (load 6-9 on 2 cores): 6 of 6 runs succeeded.
    assert report["success"], (report["failure_reason"], report["sitl"]["what_happened"])
    assert report["claimed_success"] and report["failure_reason"] is None
    assert report["attempts"] >= 1
    assert report["devices"]["ultrasonic_front"]["echo_timing"] == "edges"
    processes = {p["name"]: p for p in report["processes"]}
    assert set(processes) == {"world", "robot", "drone"}
    assert len({p["pid"] for p in processes.values()}) == 3
    assert processes["drone"]["exit_code"] == 0  # 0: the mission retrieved the case
    assert processes["drone"]["ended"] == "exited"
    assert processes["world"]["exit_code"] == 0
    assert processes["robot"]["ended"] == "stopped"  # SIGINT at the end: its clean stop
    devices = report["devices"]
    for name in DEVICES:
        counters = devices[name]
        assert counters.get("bytes_in", counters.get("bytes_read", 0)) > 0, (name, counters)
        assert counters.get("bytes_out", counters.get("bytes_written", 0)) > 0, (name, counters)
    for sensor in ("ultrasonic_front", "ultrasonic_rear"):
        assert devices[sensor]["echoes"] > 0
    assert devices["servo_bus"]["replies"] > 0  # the grasp was judged from position reads
    assert report["link"]["robot"]["frames_accepted"] > 100
    assert report["link"]["drone"]["frames_accepted"] > 100
    assert report["perception"]["detections"] > 0
    perception = report["perception"]  # the sent poses against the world's truth
    assert perception["evaluated"] > 10 and perception["unmatched"] == 0
    assert 0.0 < perception["position_error_m"]["median"] < 0.1
    assert perception["position_error_m"]["p90"] >= perception["position_error_m"]["median"]
    assert 0.0 <= perception["yaw_error_rad"]["median"] < 0.2
    assert report["link"]["robot_failsafes_source"] == "robot summary"
    # the drone's mission id: spibot mission's for the seed, and the robot acted on it
    spec = sample_episode("pontoon", 1)
    expected_id = new_mission_id(np.random.default_rng([spec.seeds.link, 0x1D]))
    assert report["drone"]["mission_id"] == expected_id
    (robot_summary,) = (tmp_path / "robot" / "logs").glob("robot-*.summary.json")
    assert json.loads(robot_summary.read_text())["mission_id"] == expected_id
    assert report["flight"]["vehicle"]["mode_path"][0] == "GUIDED"
    assert report["sitl"]["world_ended_by"] == "drone_exited"
    on_disk = json.loads((tmp_path / "report.json").read_text())
    assert on_disk["success"] == report["success"] and on_disk["processes"] == report["processes"]
    assert (tmp_path / "robot" / "robot.yaml").exists() and (tmp_path / "drone" / "drone.yaml")


def test_killing_the_robot_runs_the_drone_failsafe_and_the_report_says_so(tmp_path):
    # A shorter give-up than the 30 s default keeps the test short; the rule is the same.
    config = MissionConfig.model_validate(
        {"drone": {"link_attempt_giveup_s": 10.0, "link_recover_timeout_s": 5.0}}
    )
    report = run_sitl(SitlOptions("pontoon", 1, tmp_path, config=config, kill=("robot", 42.0)))
    processes = {p["name"]: p for p in report["processes"]}
    assert processes["robot"]["exit_code"] == -9
    assert processes["robot"]["ended"] == "killed (injected)"
    assert processes["drone"]["ended"] == "exited"  # it ended its mission on its own
    (injected,) = report["sitl"]["injected"]
    assert injected["name"] == "robot" and injected["signal"] == "SIGKILL"
    assert 42.0 <= injected["at_sim_s"] < 43.0  # the orchestrator looks every 50 ms of wall time
    failsafes = report["link"]["drone_failsafes"]
    assert failsafes and failsafes[0]["response"] == "hold_then_retract"
    assert failsafes[0]["t_last_heard"] >= 41.9 and failsafes[0]["state_lost"] == "ground"
    assert report["drone"]["outcome"] == "link_lost"
    assert not report["success"] and report["failure_reason"] == "link_lost"
    happened = "\n".join(report["sitl"]["what_happened"])
    assert f"SIGKILL to robot at t = {injected['at_sim_s']} s" in happened
    assert "drone link-loss failsafe" in happened and "hold_then_retract" in happened
    # no summary from a killed robot: its failsafes come from its log (none: the link was fine)
    assert report["link"]["robot_failsafes"] == []
    assert report["link"]["robot_failsafes_source"].startswith("robot log")


def test_a_seeded_grass_mission_with_three_processes(tmp_path):
    # `--config`'s robot sections reach the robot program (its params.yaml, its summary)
    config = MissionConfig.model_validate(
        {"runtime": {"link_failsafe_s": 3.5}, "selection": {"C_a": 3.25}}
    )
    report = run_sitl(SitlOptions("grass", 1, tmp_path, config=config))
    # Retrieved in 3 of 3 runs beside other campaigns at load 10-13 on 2 cores (edge-timed
    # echoes, lock-step reply timeouts: docs/sitl.md), first landing, ground 12.3 s.
    assert report["success"], (report["failure_reason"], report["sitl"]["what_happened"])
    assert report["claimed_success"]
    assert {p["name"] for p in report["processes"]} == {"world", "robot", "drone"}
    assert all(report["devices"][name]["bytes_out"] > 0 for name in ("servo_bus", "winch"))
    (robot_summary,) = (tmp_path / "robot" / "logs").glob("robot-*.summary.json")
    ran = json.loads(robot_summary.read_text())["params"]
    assert ran["source"] == "params.yaml"
    assert ran["runtime"]["link_failsafe_s"] == 3.5 and ran["selection"]["C_a"] == 3.25
    assert "--config params.yaml" in {p["name"]: p for p in report["processes"]}["robot"]["command"]
