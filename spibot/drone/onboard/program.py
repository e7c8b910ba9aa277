"""`spibot drone`: locate the case, then fly the mission, on the drone's real devices.

`run_drone_program` is the whole program given opened devices (`open_drone_hardware`, or fakes
in tests): it starts the camera pump, locates the case (or takes the configured position),
builds the `MissionManager` with the drop point 1 m short of the case and runs the loop
(`loop.run_drone`), which ends in the safe stop however it ends. Ctrl-C and SIGTERM set the
stop event (`install_stop_signals`). A camera with a `tick(t)` (the SITL camera: it tells the
world when frames are wanted) is ticked with the loop. With `summary_path`, the end of the run
is written there as JSON (`write_summary`: the loop, the mission summary, the link's counters,
the detector's, the autopilot interface's and the winch's; `spibot drone` writes it beside its
log).
"""

from __future__ import annotations

import json
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from spibot.drone.mission_manager import MissionManager
from spibot.drone.onboard.camera_pump import CameraPump
from spibot.drone.onboard.config import DroneProgramConfig
from spibot.drone.onboard.loop import DroneDevices, DroneLoopStats, run_drone, safe_stop
from spibot.drone.perception.tags import TARGET_TAG
from spibot.drone.phases import DETECTION_PHASES
from spibot.drone.target_locator import TargetFix, TargetLocator, drop_point
from spibot.link.endpoint import LinkEndpoint
from spibot.link.keys import LinkKey
from spibot.link.signing import Clock, wall_clock


@dataclass
class ProgramDevices:
    """What `run_drone_program` drives: the opened hardware or test fakes."""

    radio: Any
    winch: Any
    flight: Any  # DroneFlight with tick(t), hold(), attitude(), close()
    camera: Any
    detector: Any  # CameraTargetDetector (wants_frame / process / read)
    close: Callable[[], None]


class ProgramState:
    """Shared between the loop and the camera thread: what the detector is needed for."""

    def __init__(self) -> None:
        self.locating = True
        self.manager: MissionManager | None = None

    def detection_needed(self) -> bool:
        manager = self.manager
        return self.locating or (manager is not None and manager.phase in DETECTION_PHASES)


def install_stop_signals(stop: threading.Event) -> None:
    """SIGINT and SIGTERM set `stop` (the loop then runs its safe stop and returns)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())


def run_drone_program(
    config: DroneProgramConfig,
    devices: ProgramDevices,
    key: LinkKey,
    state: ProgramState,
    *,
    log_dir: Path | None = None,
    duration_s: float | None = None,
    stop: threading.Event | None = None,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], object] | None = None,
    link_clock: Clock = wall_clock,
    summary_path: Path | None = None,
) -> DroneLoopStats:
    """Locate, then run the mission; the safe stop and `devices.close()` run however it ends.

    `link_clock`: Unix seconds for the link's signing timestamps (SITL: the sim clock's).
    """
    stop = stop or threading.Event()
    sleep = sleep or stop.wait
    link = LinkEndpoint(devices.radio, "drone", key=key, clock=link_clock)
    locator = TargetLocator(config.target.locator)
    pump = CameraPump(
        devices.camera, devices.detector, clock, on_result=_locator_tap(locator, devices.flight)
    )
    services = [devices.flight.tick, devices.detector.update]
    camera_tick = getattr(devices.camera, "tick", None)
    if callable(camera_tick):
        services.append(camera_tick)
    loop_devices = DroneDevices(
        winch=devices.winch,
        flight=devices.flight,
        detector=pump,
        services=services,
        safe_stop=devices.flight.hold,
        close=lambda: (pump.stop(), devices.close()),
    )
    pump.start()
    t0 = clock()
    fix = _locate(config, devices.flight, locator, link, stop, clock, sleep, services[2:])
    state.locating = False
    if fix is None:
        stats = DroneLoopStats(ended_by="stop" if stop.is_set() else "target not located")
        safe_stop(loop_devices, stats)
        link.close()
        loop_devices.close()
        write_summary(summary_path, stats, None, link, devices, pump)
        return stats
    manager = MissionManager(
        devices.winch,
        devices.flight,
        pump,
        link,
        fix.drop_xy,
        config.mission,
        target_world_xy=lambda t: fix.target_xy,
        target_xy_hint=fix.target_xy,
        mission_id=config.mission_id,  # None: a random one (hardware)
    )
    state.manager = manager
    log_path = None
    if log_dir is not None:
        log_dir.mkdir(parents=True, exist_ok=True)
        log_path = log_dir / f"drone-{time.strftime('%Y%m%d-%H%M%S')}.mcap"
    remaining = None if duration_s is None else max(0.0, duration_s - (clock() - t0))
    stats = run_drone(
        loop_devices,
        link,
        manager,
        tick_s=1.0 / config.tick_hz,
        log_path=log_path,
        duration_s=remaining,
        stop=stop,
        clock=clock,
        sleep=sleep,
    )
    write_summary(summary_path, stats, manager, link, devices, pump, fix)
    return stats


def write_summary(
    path: Path | None,
    stats: DroneLoopStats,
    manager: MissionManager | None,
    link: LinkEndpoint,
    devices: ProgramDevices,
    pump: CameraPump,
    fix: TargetFix | None = None,
) -> None:
    """The end-of-run summary JSON (see the module docstring); nothing without a path."""
    if path is None:
        return
    report = getattr(devices.flight, "report", None)
    winch_stats = getattr(devices.winch, "stats", None)
    summary = {
        "program": "drone",
        "ended_by": stats.ended_by,
        "phase": stats.phase,
        "outcome": stats.outcome,
        "loop": {"ticks": stats.ticks, "overruns": stats.overruns, "worst": stats.worst_tick_s},
        "events": list(stats.events),
        "target_fix": None if fix is None else {"target_xy": fix.target_xy, "drop": fix.drop_xy},
        "mission": None if manager is None else manager.summary().to_dict(),
        "claimed_success": bool(manager is not None and manager.claimed_success),
        "link_endpoint": link.stats,
        "perception": dict(getattr(devices.detector, "counts", {})),
        "camera": {**pump.health(), **_camera_counts(devices.camera)},
        "flight": report() if callable(report) else None,
        "winch": dict(winch_stats.__dict__) if winch_stats is not None else None,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=1, default=str) + "\n", encoding="utf-8")


def _camera_counts(camera: Any) -> dict:
    names = ("frames", "failures", "bytes_received")
    return {name: getattr(camera, name) for name in names if hasattr(camera, name)}


def _locator_tap(locator: TargetLocator, flight: Any) -> Callable[[Any], None]:
    """Each processed frame's lid detection, with the drone's pose, into the locator."""

    def tap(result: Any) -> None:
        rpy = flight.attitude()
        position = flight.position()
        if rpy is None or not np.all(np.isfinite(position)):
            return
        for detection in getattr(result, "detections", ()):
            if detection.tag_id == TARGET_TAG:
                locator.add(detection.translation, position, rpy)

    return tap


def _locate(
    config: DroneProgramConfig,
    flight: Any,
    locator: TargetLocator,
    link: LinkEndpoint,
    stop: threading.Event,
    clock: Callable[[], float],
    sleep: Callable[[float], object],
    services: list[Callable[[float], None]] | None = None,
) -> TargetFix | None:
    """Hold the tick (autopilot stream, robot heartbeat, `services`) until the case is located."""
    target = config.target
    period = 1.0 / config.tick_hz
    deadline = clock() + target.locate_timeout_s
    while not stop.is_set() and clock() < deadline:
        t = clock()
        flight.tick(t)
        link.tick(t)
        for service in services or ():
            service(t)
        if target.source == "fixed":
            here = flight.position()
            if np.all(np.isfinite(here)):
                xy = np.asarray(target.xy_m, dtype=float)
                drop = drop_point(xy, np.asarray(here[:2]), target.locator.drop_distance_m)
                return TargetFix((float(xy[0]), float(xy[1])), drop, 0.0, 0)
        else:
            fix = locator.fix()
            if fix is not None:
                return fix
        sleep(period)
    return None
