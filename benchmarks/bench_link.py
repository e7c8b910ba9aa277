"""Link and log figures: delivery rate, latency, command ack time over the default SiK channel,
and the cost of McapLog.write. Prints figures and writes JSON (default bench_link.json)."""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from spibot.core.messages import RobotStatus, StartMission, TargetPose
from spibot.link.endpoint import LinkEndpoint
from spibot.link.sik_channel import LinkParams, SikChannel
from spibot.logs.mcap_log import McapLog


def run_link(params: LinkParams, seed: int, seconds: float = 120.0, dt: float = 0.01) -> dict:
    ch = SikChannel(params, seed=seed)
    drone, robot = LinkEndpoint(ch.drone_port, "drone"), LinkEndpoint(ch.robot_port, "robot")
    sent = received = 0
    latencies = []
    wall = time.perf_counter()
    steps = int(seconds / dt)
    for k in range(steps):
        t = k * dt
        ch.advance(t)
        for m in robot.poll(t):
            if isinstance(m, TargetPose):
                received += 1
                latencies.append(t - m.t_capture)
        drone.poll(t)
        if k % 5 == 0:  # 20 Hz target poses (link.md budget case)
            drone.send(TargetPose(t, 1.0, 0.1, 0.0), t)
            sent += 1
        if k % 50 == 0:
            robot.send(RobotStatus("approaching", "slack", 0.02), t)
        if k % 1000 == 0:
            drone.send(StartMission(k), t)
        drone.tick(t)
        robot.tick(t)
    lat = np.array(latencies)
    return {
        "delivery_rate": received / sent,
        "latency_ms": {
            "min": 1e3 * lat.min(),
            "mean": 1e3 * lat.mean(),
            "p95": 1e3 * np.percentile(lat, 95),
            "max": 1e3 * lat.max(),
        },
        "command_ack_s_mean": float(np.mean(drone.ack_latencies_s)),
        "commands_retransmitted": drone.stats["commands_retransmitted"],
        "commands_failed": drone.stats["commands_failed"],
        "robot_bad_crc": robot.stats["frames_bad_crc"],
        "sim_speed_x_realtime": seconds / (time.perf_counter() - wall),
    }


def bench_log(n: int = 20000) -> dict:
    with tempfile.TemporaryDirectory() as d:
        log = McapLog(Path(d) / "b.mcap")
        payload = {"t": 0.0, "action": "approaching", "q": [0.1] * 12, "tilt": 0.02}
        start = time.perf_counter()
        for i in range(n):
            log.write("/robot/state", i * 0.02, payload)
        per_write = (time.perf_counter() - start) / n
        log.close()
        size = (Path(d) / "b.mcap").stat().st_size
    return {"write_us": 1e6 * per_write, "bytes_per_msg": size / n}


def main(out: str = "bench_link.json") -> None:
    results = {
        "default": [run_link(LinkParams(), seed) for seed in range(3)],
        "loaded_bursts": run_link(LinkParams(mean_good_s=5.0, radio_status_midframe_rate=0.05), 0),
        "mcap_write": bench_log(),
    }
    print(json.dumps(results, indent=2))
    Path(out).write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main(*sys.argv[1:])
