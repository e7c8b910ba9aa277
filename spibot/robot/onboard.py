"""The robot's main loop on the real SPIBOT (Jetson): hardware devices, serial radio, 50 Hz.

The same `RobotRuntime` as in simulation; only the devices (spibot.hardware drivers), the link
port (the SiK radio on a serial port) and the clock (monotonic wall time) differ. Every tick
is logged to a crash-safe MCAP file on the same topics as a simulated mission's robot side
(spibot.robot.tick_log, spibot.logs.link_topics). A tick that overruns is counted, never
skipped silently.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from spibot.devices import RadioPort
from spibot.link.endpoint import LinkEndpoint
from spibot.link.keys import LinkKey
from spibot.logs.link_topics import log_link_frames
from spibot.logs.log_clock import LogClock
from spibot.logs.mcap_log import McapLog
from spibot.robot.devices import RobotDevices
from spibot.robot.runtime import RobotRuntime, RuntimeParams, TickRecord
from spibot.robot.tick_log import log_robot_sent, log_tick


@dataclass
class LoopStats:
    """How the fixed-rate loop kept time."""

    ticks: int = 0
    overruns: int = 0
    worst_tick_s: float = 0.0


def _log_tick(
    log: McapLog | None, record: TickRecord, runtime: RobotRuntime, link: LinkEndpoint
) -> None:
    frames = link.drain_frames()  # drained without a log too, or they pile up in memory
    if log is None:
        return
    log_robot_sent(log, record, runtime.attempt)
    log_tick(log, record)
    log_link_frames(log, "robot", frames)


def run_onboard(
    devices: RobotDevices,
    radio: RadioPort,
    planner: str = "affordance",
    params: RuntimeParams | None = None,
    log_path: Path | None = None,
    duration_s: float | None = None,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
    key: LinkKey | None = None,
) -> LoopStats:
    """Run the robot at params.tick_s until duration_s (None: until interrupted)."""
    params = params or RuntimeParams()
    if key is None:
        raise ValueError("the robot's link needs its signing key (spibot keygen)")
    link = LinkEndpoint(radio, "robot", key=key)
    runtime = RobotRuntime(devices, link, planner, params)
    # Log times are Unix ns from the loop's start, as the sim missions' (Foxglove's timeline).
    log_clock = LogClock.from_unix_s(time.time())
    log = McapLog(log_path, clock=log_clock) if log_path is not None else None
    stats = LoopStats()
    t0 = clock()
    next_tick = t0
    try:
        while duration_s is None or clock() - t0 < duration_s:
            start = clock()
            _log_tick(log, runtime.tick(start - t0), runtime, link)
            stats.ticks += 1
            elapsed = clock() - start
            stats.worst_tick_s = max(stats.worst_tick_s, elapsed)
            next_tick += params.tick_s
            wait = next_tick - clock()
            if wait > 0:
                sleep(wait)
            else:
                stats.overruns += 1
                next_tick = clock()  # do not try to catch up with a burst of ticks
    finally:
        link.close()  # saves the signing state: the next boot signs above every frame sent
        if log is not None:
            log.close()
    return stats


def run_onboard_hardware(
    hardware_config: Path | None,
    radio_url: str,
    planner: str,
    log_dir: Path,
    duration_s: float | None = None,
    key_path: Path | None = None,
) -> LoopStats:
    """Build the real devices and the serial radio, then run the loop (on the Jetson)."""
    from spibot.hardware.robot_devices import build_hardware_robot, load_hardware_config
    from spibot.link.keys import load_key
    from spibot.link.serial_port import SerialRadioPort

    if key_path is None:
        raise ValueError("the robot's link needs its signing key: --link-key FILE (spibot keygen)")
    key = load_key(key_path)
    config = load_hardware_config(hardware_config)
    with build_hardware_robot(config) as hardware:
        log_dir.mkdir(parents=True, exist_ok=True)
        stamp = time.strftime("%Y%m%d-%H%M%S")
        return run_onboard(
            hardware.devices,
            SerialRadioPort(radio_url),
            planner,
            log_path=log_dir / f"robot-{stamp}.mcap",
            duration_s=duration_s,
            key=key,
        )
