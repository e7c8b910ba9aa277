"""`spibot mission --live`: the log's topics on a Foxglove WebSocket while the mission runs.

A mission started with --live on a free loopback port (a subprocess, the real command, at a
high --speed) is watched by a WebSocket client speaking the Foxglove SDK's protocol: it gets
the server's info and channel list (advertise) and, once subscribed, messages on /robot/tick
and /tf; the mission then ends normally with the same report as without --live. Pacing is
checked on its own, and the new options' bad values are refused before any simulation.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner
from websockets.sync.client import connect

from spibot.cli import app
from spibot.experiments.mission.live_view import RealTimePacer
from spibot.logs.live_server import SUBPROTOCOL

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()
SIM_S = 20  # flat seed 3: lands and starts walking; ~2 s of simulation, 5 s paced
SPEED = 4.0


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _connect(url: str, deadline: float):
    while True:
        try:
            return connect(url, subprotocols=[SUBPROTOCOL], open_timeout=2)
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def _watch(ws, wanted: set[str], deadline: float) -> tuple[dict, dict[str, int]]:
    """Channels advertised (topic -> channel) and messages received per wanted topic."""
    channels: dict[str, dict] = {}
    by_id: dict[int, str] = {}
    received: dict[str, int] = {}
    subscribed: set[str] = set()
    while time.monotonic() < deadline and not (wanted <= {t for t, n in received.items() if n}):
        frame = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
        print(
            "DBG", time.monotonic(), frame[:60] if isinstance(frame, str) else frame[:1], flush=True
        )
        if isinstance(frame, str):
            message = json.loads(frame)
            for channel in message.get("channels", []) if message["op"] == "advertise" else []:
                channels[channel["topic"]] = channel
        elif frame[0] == 1:  # message data: op, subscription id (u32), log time (u64), payload
            topic = by_id[int.from_bytes(frame[1:5], "little")]
            received[topic] = received.get(topic, 0) + 1
        for topic in wanted & set(channels) - subscribed:
            sub_id = len(by_id) + 1
            by_id[sub_id] = topic
            subscription = {"id": sub_id, "channelId": channels[topic]["id"]}
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [subscription]}))
            subscribed.add(topic)
    return channels, received


def test_a_live_mission_serves_its_topics_and_ends_with_the_same_report(tmp_path):
    config = tmp_path / "short.yaml"
    config.write_text(f"max_sim_time_s: {SIM_S}\n")
    base = ["mission", "--scenario", "flat", "--seed", "3", "--config", str(config)]
    plain = runner.invoke(app, [*base, "--out", str(tmp_path / "plain")])
    assert plain.exit_code == 0, plain.output
    port = _free_port()
    live_args = ["--live", "--live-port", str(port), "--speed", str(SPEED)]
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "spibot.cli", *base, "--out", str(tmp_path / "live"), *live_args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        with _connect(f"ws://127.0.0.1:{port}", deadline) as ws:
            info = json.loads(ws.recv(timeout=10))
            assert info["op"] == "serverInfo" and "time" in info["capabilities"]
            channels, received = _watch(ws, {"/robot/tick", "/tf"}, deadline)
        output, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, output
    assert f"ws://127.0.0.1:{port}" in output
    assert {"/robot/tick", "/tf", "/scene", "/sim/state"} <= set(channels)
    assert channels["/tf"]["schemaName"] == "foxglove.FrameTransforms"
    assert channels["/tf"]["encoding"] == "protobuf"
    assert channels["/robot/tick"]["schemaName"] == "spibot.RobotTick"
    assert received["/robot/tick"] > 0 and received["/tf"] > 0
    reports = [json.loads((tmp_path / d / "report.json").read_text()) for d in ("plain", "live")]
    for report in reports:
        report.pop("wall_time_s")
    assert reports[0] == reports[1]
    assert reports[0]["sim_time_s"] >= SIM_S - 0.1  # it ran to the end, paced


def test_the_pacer_holds_simulated_time_to_speed_times_the_wall_clock():
    pacer = RealTimePacer(speed=10.0)
    start = time.monotonic()
    for i in range(1, 11):
        pacer.wait(0.5 + 0.05 * i)  # the first call sets the origin at t = 0.55
    elapsed = time.monotonic() - start
    assert 0.045 <= elapsed < 0.5  # 0.45 s of simulation at 10x: 45 ms
    with pytest.raises(ValueError):
        RealTimePacer(0.0)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--live", "--speed", "0"], "--speed"),
        (["--live", "--speed", "nan"], "--speed"),
        (["--live", "--live-port", "70000"], "--live-port"),
        (["--log-epoch", "-1"], "--log-epoch"),
        (["--log-epoch", "1.7e12"], "--log-epoch"),  # milliseconds, not seconds
        (["--viewer"], "display"),
    ],
)
def test_bad_live_options_are_refused_before_any_simulation(tmp_path, monkeypatch, args, needle):
    import spibot.sim.world as world

    def tripwire(*_args, **_kwargs):
        raise AssertionError("a simulation started")

    monkeypatch.setattr(world.SimWorld, "__init__", tripwire)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    result = runner.invoke(app, ["mission", "--out", str(tmp_path / "out"), *args])
    assert result.exit_code == 2, (result.output, result.exception)
    assert needle in result.output and "Traceback" not in result.output
