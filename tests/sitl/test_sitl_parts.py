"""The SITL pieces on their own, in one process: clock lock-step, frame splitting, sensor block.

No physics here (fast): the clock server and a program's `SitlClock` in two threads, the radio's
MAVLink frame splitter, the world's sensor block read by the real ADS1115 / MPU6050 drivers
through the emulated I2C bus, and the `spibot sitl` argument checks.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from spibot.commands.sitl import parse_kill
from spibot.config import ConfigError
from spibot.emulators.bench import bench_smbus_factory, device_stats
from spibot.emulators.shared_state import (
    MANIFEST_VERSION,
    SensorBlock,
    SensorValues,
    SharedBenchState,
    read_manifest,
    sitl_path,
)
from spibot.hardware.ads1115_fsr import Ads1115Fsr
from spibot.hardware.mpu6050 import Mpu6050
from spibot.hardware.robot_devices import HardwareConfig
from spibot.sitl.clock import ClockServer, SitlClock
from spibot.sitl.lines import FrameSplitter

TICK = 0.02


def write_manifest(tmp_path, **entries):
    path = tmp_path / "sitl.json"
    path.write_text(json.dumps({"version": MANIFEST_VERSION, **entries}))
    return path


def test_lockstep_the_world_waits_for_the_program_and_the_program_for_the_world(tmp_path):
    server = ClockServer(tmp_path / "clock.bin", TICK)
    manifest = write_manifest(
        tmp_path, clock_file=str(server.path), clock_socket=server.socket_name
    )
    seen: list[float] = []

    def program() -> None:
        clock = SitlClock(f"sitl:{manifest}", "robot")
        for _ in range(5):
            seen.append(clock.now())
            time.sleep(0.01)  # a slow tick: the world must not run ahead
            clock.sleep(TICK)
        clock.close()

    thread = threading.Thread(target=program)
    thread.start()
    steps = 0
    deadline = time.monotonic() + 10.0
    while thread.is_alive() and time.monotonic() < deadline:
        for sock in select_ready(server):
            server.on_readable(sock)
        if server.connected() and server.acked():
            steps += 1
            server.publish(steps, steps * TICK)
    thread.join(1.0)
    for sock in select_ready(server):  # the program's EOF
        server.on_readable(sock)
    assert seen == pytest.approx([0.0, 0.02, 0.04, 0.06, 0.08])
    events = [(e["event"], e["name"]) for e in server.events]
    assert events == [("connected", "robot"), ("disconnected", "robot")]
    server.close()


def select_ready(server):
    import select

    ready, _, _ = select.select(server.sockets(), [], [], 0.05)
    return ready


def test_a_waiting_program_sees_the_world_go_away_and_stops(tmp_path):
    server = ClockServer(tmp_path / "clock.bin", TICK)
    manifest = write_manifest(
        tmp_path, clock_file=str(server.path), clock_socket=server.socket_name
    )
    stopped = threading.Event()
    clock = SitlClock(manifest, "drone", on_stopped=stopped.set)
    for sock in select_ready(server):
        server.on_readable(sock)
    server.close()  # the world ends while the program waits for its next tick
    clock.sleep(TICK)
    assert clock.stopped and stopped.is_set()
    clock.close()


def test_the_splitter_cuts_mavlink_frames_and_passes_other_bytes():
    mav = mavlink2.MAVLink(None, 1, 1)
    frames = [mavlink2.MAVLink_heartbeat_message(2, 3, 0, 0, 4, 3).pack(mav) for _ in range(3)]
    stream = b"noise" + b"".join(frames)
    splitter = FrameSplitter()
    out = splitter.feed(stream[:20]) + splitter.feed(stream[20:])
    assert out == [b"noise", *frames]
    assert splitter.frames == 3


def test_the_drivers_read_the_world_sensor_block(tmp_path):
    values = SensorValues(7, 0.14, (0.21, None), 1.25, (0.1, -0.2, 9.7), (0.01, 0.0, -0.02), 30.0)
    block = SensorBlock.create(tmp_path / "sensors.bin", values)
    manifest = write_manifest(tmp_path, sensors_file=str(block.path))
    assert sitl_path(f"sitl:{manifest}") == manifest and sitl_path("monotonic") is None
    assert read_manifest(f"sitl:{manifest}")["sensors_file"] == str(block.path)
    state = SharedBenchState.from_spec(f"sitl:{manifest}")
    assert state.distances_m["front"] == 0.21 and state.distances_m.get("rear") is None
    config = HardwareConfig(gpio_backend="emulated", i2c_backend="emulated")
    bus = bench_smbus_factory(config, state)(1)
    adc = Ads1115Fsr(bus, config.force, clock=state.chip_clock)
    imu = Mpu6050(bus, config.imu, clock=state.chip_clock)
    assert adc.configure() and imu.initialise()
    force, sample = adc.read(), imu.read()
    assert force is not None and force.t == pytest.approx(0.14)
    assert force.adc_counts == round(1.25 / 6.144 * 32768)
    assert sample is not None and sample.accel_mps2 == pytest.approx((0.1, -0.2, 9.7), abs=0.01)
    block.write(SensorValues(8, 0.16, (0.2, 0.3), 2.5, (0.0, 0.0, 9.8), (0.0, 0.0, 0.0), 30.0))
    assert adc.read().adc_counts == round(2.5 / 6.144 * 32768)  # 20 ms later: due again
    stats = device_stats(state)["i2c_bus_1"]
    assert stats["bytes_read"] > 0 and stats["bytes_written"] > 0


def test_kill_option():
    assert parse_kill("robot@40") == ("robot", 40.0)
    assert parse_kill(None) is None
    for bad in ("robot", "world@3", "drone@x", "drone@-1"):
        with pytest.raises(ConfigError, match="--kill"):
            parse_kill(bad)


def _write_ticks(path, n, ready):  # a writer in another process, as the world is
    block = SensorBlock.create(path, SensorValues(0, 0.0, (0.0, 0.0), 0.0, (0,) * 3, (0,) * 3, 0))
    ready.set()
    for tick in range(1, n):
        t = tick * TICK
        block.write(SensorValues(tick, t, (t, t), t, (t, t, t), (t, t, t), t))


def test_a_reader_in_another_process_never_sees_half_a_write(tmp_path):
    import multiprocessing

    context = multiprocessing.get_context("fork")
    path, ready = tmp_path / "sensors.bin", context.Event()
    writer = context.Process(target=_write_ticks, args=(path, 200_000, ready))
    writer.start()
    assert ready.wait(10.0)
    reader = SensorBlock.open(path)
    torn = reads = last = 0
    while writer.is_alive() or reads == 0:
        v = reader.read()
        reads += 1
        torn += v.tick < last  # a block caught zeroed reads as tick 0
        last = v.tick
        expected = v.tick * TICK
        values = (v.t, *v.distances_m, v.fsr_volts, *v.accel_mps2, *v.gyro_radps, v.temperature_c)
        torn += any(x != expected for x in values if x is not None) or None in v.distances_m
    writer.join()
    assert reads > 1000 and torn == 0


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--kill", "robot"], "--kill"),
        (["--target", "gps"], "--target"),
        (["--planner", "nope"], "--planner"),
        (["--scenario", "moon"], "moon"),
        (["--speed", "0"], "--speed"),
    ],
)
def test_bad_sitl_arguments_exit_2_before_anything_starts(tmp_path, args, needle):
    from typer.testing import CliRunner

    from spibot.cli import app

    result = CliRunner().invoke(app, ["sitl", "--out", str(tmp_path / "run"), *args])
    assert result.exit_code == 2, result.output
    assert needle in result.output and "Traceback" not in result.output
    assert not (tmp_path / "run" / "world").exists()


def test_the_robot_program_refuses_a_clock_it_does_not_know(tmp_path):
    from typer.testing import CliRunner

    from spibot.cli import app

    args = ["robot", "--log-dir", str(tmp_path), "--link-key", "k", "--clock", "gps"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2 and "--clock" in result.output
    config = tmp_path / "robot.yaml"
    config.write_text("clock: gps\n")
    with pytest.raises(ConfigError, match="clock"):
        from spibot.hardware.robot_devices import load_hardware_config

        load_hardware_config(config)


MANIFEST = {
    "ptys": {"servo_bus": "/dev/pts/90", "robot_radio": "/dev/pts/91",
             "drone_radio": "/dev/pts/92", "winch": "/dev/pts/93"},
    "autopilot": "udpout:127.0.0.1:14999",
    "camera": {"width": 640, "height": 480, "fx": 500.0, "fy": 500.0, "cx": 320.0, "cy": 240.0},
}  # fmt: skip


def test_the_program_files_carry_the_robot_sections_the_echo_timing_and_the_mission_seed(
    tmp_path,
):
    import numpy as np
    import yaml

    from spibot.drone.onboard.config import load_drone_config
    from spibot.experiments.mission.config import MissionConfig
    from spibot.link import codec
    from spibot.robot.program_config import load_robot_params
    from spibot.sitl.configs import write_program_files
    from spibot.world.scenarios import sample_episode

    episode = sample_episode("pontoon", 3)
    config = MissionConfig.model_validate(
        {"runtime": {"link_failsafe_s": 2.5}, "selection": {"C_d": 4.0}}
    )
    files = write_program_files(tmp_path, tmp_path / "sitl.json", MANIFEST, episode, config)
    robot = yaml.safe_load(files["robot_config"].read_text())
    assert robot["emulated"]["echo_timing"] == "edges"
    assert robot["servo_bus"]["tick_reply_timeout_s"] == 0.25  # lock-step: the world answers
    paced = write_program_files(tmp_path / "p", tmp_path / "sitl.json", MANIFEST, episode, config,
                                lockstep=False)  # fmt: skip
    bus = yaml.safe_load(paced["robot_config"].read_text())["servo_bus"]
    assert bus["tick_reply_timeout_s"] == 0.008 and bus["reply_timeout_s"] == 0.02  # hardware
    params = load_robot_params(files["robot_params"])
    assert params.runtime == config.runtime and params.selection == config.selection
    assert params.runtime.link_failsafe_s == 2.5 and params.selection.C_d == 4.0
    drone = load_drone_config(files["drone_config"])
    # the id spibot mission's drone (rig.py) gets for the seed, every time
    expected = codec.new_mission_id(np.random.default_rng([episode.seeds.link, 0x1D]))
    assert drone.mission_id == expected
    again = write_program_files(tmp_path / "b", tmp_path / "sitl.json", MANIFEST, episode, config)
    assert load_drone_config(again["drone_config"]).mission_id == expected
    examples = Path(__file__).resolve().parents[2] / "examples"
    assert load_drone_config(examples / "drone.yaml").mission_id is None  # hardware: random


def _pose_frame(t_capture, x, y, yaw):
    from spibot.core.messages import TargetPose
    from spibot.link.addresses import ROBOT
    from spibot.link.tunnel_pose import target_pose_tunnel

    mav = mavlink2.MAVLink(None, 1, 1)
    mav.signing.secret_key, mav.signing.sign_outgoing = bytes(32), True
    mav.signing.link_id, mav.signing.timestamp = 0, 1
    message = target_pose_tunnel(TargetPose(t_capture=t_capture, x_m=x, y_m=y, yaw_rad=yaw), ROBOT)
    return {"direction": "tx", "msg_type": "TUNNEL", "sysid": 1, "compid": 1,
            "hex": message.pack(mav).hex()}  # fmt: skip


def test_the_report_scores_the_sent_poses_against_the_world_truth(tmp_path):
    import math

    from spibot.logs.link_topics import SIDE_FRAME_SCHEMA
    from spibot.logs.mcap_log import McapLog
    from spibot.sitl.report import perception_errors

    path = tmp_path / "drone.mcap"
    log = McapLog(path)
    log.add_topic("/link/drone", SIDE_FRAME_SCHEMA, "spibot.LinkSideFrame")
    log.write("/link/drone", 40.1, _pose_frame(40.02, 1.01, 0.0, 0.1))  # 1 cm, 0.1 rad
    log.write("/link/drone", 40.2, _pose_frame(40.08, 0.5, 0.03, math.pi - 0.05))  # 3 cm, folded
    log.write("/link/drone", 40.3, _pose_frame(41.0, 0.0, 0.0, 0.0))  # no frame at 41.0
    log.write("/link/drone", 40.3, {**_pose_frame(40.02, 0, 0, 0), "direction": "rx"})
    log.close()
    truth = {"symmetric": True, "frames": [[40.02, 1.0, 0.0, 0.0], [40.08, 0.5, 0.0, 0.0]]}
    block = perception_errors(truth, path)
    assert block["evaluated"] == 2 and block["unmatched"] == 1
    assert block["position_error_m"]["median"] == pytest.approx(0.02, abs=1e-4)
    assert block["position_error_m"]["p90"] == pytest.approx(0.028, abs=1e-4)
    assert block["yaw_error_rad"]["median"] == pytest.approx(0.075, abs=1e-4)
    assert block["latency_s"]["median"] == pytest.approx(0.1, abs=1e-4)
    assert "errors_absent" in perception_errors(None, path)
    assert "errors_absent" in perception_errors(truth, None)


def test_the_robot_failsafes_are_rebuilt_from_its_log():
    from spibot.sitl.report import FailsafeTrack

    track = FailsafeTrack()
    heard = {"side": "robot", "dir": "rx", "accepted": True}
    tick = {"mode": "ground", "action": "approach", "link_failsafe": False}
    track.on_frame(10.0, heard)
    track.on_frame(10.5, {**heard, "accepted": False})  # a rejected frame is not "heard"
    track.on_tick(13.02, tick)
    track.on_tick(13.04, {**tick, "link_failsafe": True})
    track.on_tick(13.06, {**tick, "link_failsafe": True})
    track.on_frame(15.0, heard)
    track.on_tick(15.02, {**tick, "action": "grasping"})
    track.on_tick(20.0, {**tick, "link_failsafe": True})  # lost again, never restored
    first, second = track.events
    assert first == {"t_last_heard": 10.0, "t_lost": 13.04, "t_restored": 15.0,
                     "silence_s": 5.0, "state_lost": "ground/approach",
                     "state_restored": "ground/grasping", "response": None}  # fmt: skip
    assert second["t_lost"] == 20.0 and second["t_restored"] is None
