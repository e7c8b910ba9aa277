"""The robot's main loop on the real SPIBOT (Jetson): hardware devices, serial radio, 50 Hz.

The same `RobotRuntime` as in simulation; only the devices (spibot.hardware drivers), the link
port (the SiK radio on a serial port) and the clock differ. Every tick is logged to a
crash-safe MCAP file on the same topics as a simulated mission's robot side
(spibot.robot.tick_log, spibot.logs.link_topics). A tick that overruns is counted, never
skipped silently.

The clock is the config's `clock` (or `spibot robot --clock`): `monotonic` on the robot, or
`sitl:PATH` under `spibot sitl` (spibot.sitl.clock: the world's simulated time, lock-step or
paced; docs/sitl.md). One time base serves the loop, the drivers' reading stamps and the
link's signing clock. Ctrl-C / SIGTERM stop the loop cleanly (the log and the signing state
are closed), and at the end `LOG_DIR/robot-<stamp>.summary.json` records the loop's timing,
the link's counters and failsafe events, the devices' health, the behaviour parameters the
loop ran with (`params`: `spibot robot --config`, `spibot.robot.program_config`, else the
defaults) and, with emulated backends, what the emulated devices served.

Whatever a device does, the loop keeps its rate: every device call is bounded per tick (the
servo bus reads at most one position per tick, `spibot.hardware.servo_polling`), and a device
that goes silent or speaks garbage is a reported fault: `health()` is checked every tick, a
change of state goes to the drone as a STATUSTEXT and to the log (`/robot/device_health`, also
once a second), and `LoopStats.device_faults` counts it (spibot.robot.device_watch).
"""

from __future__ import annotations

import json
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from spibot.core.planners.base import Planner
from spibot.devices import RadioPort
from spibot.link.endpoint import LinkEndpoint
from spibot.link.keys import LinkKey
from spibot.link.signing import Clock, sim_clock, wall_clock
from spibot.logs.link_topics import log_link_frames
from spibot.logs.log_clock import LogClock
from spibot.logs.mcap_log import McapLog
from spibot.robot.device_watch import DeviceWatch
from spibot.robot.devices import RobotDevices
from spibot.robot.program_config import RobotProgramParams, load_robot_params
from spibot.robot.runtime import RobotRuntime, RuntimeParams, TickRecord
from spibot.robot.tick_log import log_robot_sent, log_tick

if TYPE_CHECKING:
    from spibot.hardware.robot_devices import HardwareConfig


HEALTH_TOPIC = "/robot/device_health"
HealthSource = Callable[[], dict[str, dict]]


@dataclass
class LoopStats:
    """How the fixed-rate loop kept time, and the device faults it reported."""

    ticks: int = 0
    overruns: int = 0
    worst_tick_s: float = 0.0
    device_faults: dict[str, int] = field(default_factory=dict)
    status_texts: list[str] = field(default_factory=list)
    ended_by: str = ""  # "duration" | "stop"

    @property
    def on_time_fraction(self) -> float:
        """Ticks that finished within their period."""
        return 1.0 if self.ticks == 0 else 1.0 - self.overruns / self.ticks


def _watch_devices(
    watch: DeviceWatch,
    health: HealthSource | None,
    t: float,
    link: LinkEndpoint,
    log: McapLog | None,
    stats: LoopStats,
) -> None:
    if health is None:
        return
    snapshot = health()
    texts, log_now = watch.update(snapshot, t)
    for text in texts:
        link.send_text(text, t)
        stats.status_texts.append(text)
    stats.device_faults = dict(watch.faults)
    if log_now and log is not None:
        log.write(HEALTH_TOPIC, t, {"t": t, "devices": snapshot})


def _log_tick(
    log: McapLog | None, record: TickRecord, runtime: RobotRuntime, link: LinkEndpoint
) -> None:
    frames = link.drain_frames()  # drained without a log too, or they pile up in memory
    if log is None:
        return
    log_robot_sent(log, record, runtime.attempt)
    log_tick(log, record)
    log_link_frames(log, "robot", frames)


@dataclass
class LoopOptions:
    """How `run_onboard` keeps time and where it reports (all optional)."""

    log_path: Path | None = None
    duration_s: float | None = None
    clock: Callable[[], float] = time.monotonic
    sleep: Callable[[float], None] = time.sleep
    absolute_time: bool = False  # t = clock() (the drivers' time base), not time since start
    stop: threading.Event | None = None  # set (Ctrl-C, SIGTERM, the SITL clock gone): stop
    link_clock: Clock = wall_clock  # Unix seconds for the link's signing timestamps
    summary_path: Path | None = None  # the summary JSON written at the end
    extra_summary: Callable[[], dict] | None = None  # more summary keys (emulated devices)


def run_onboard(
    devices: RobotDevices,
    radio: RadioPort,
    planner: str | Planner = "affordance",
    params: RuntimeParams | None = None,
    log_path: Path | None = None,
    duration_s: float | None = None,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
    key: LinkKey | None = None,
    health: HealthSource | None = None,
    options: LoopOptions | None = None,
) -> LoopStats:
    """Run the robot at params.tick_s until duration_s (None: until interrupted).

    `planner` is a planner name or a Planner object; `health()` is asked every tick how the
    devices are ({device: {"state": ..., counters}}), see the module doc. `options` (when
    given) replaces `log_path`, `duration_s`, `clock` and `sleep` and adds the rest.
    """
    o = options or LoopOptions(log_path, duration_s, clock, sleep)
    params = params or RuntimeParams()
    if key is None:
        raise ValueError("the robot's link needs its signing key (spibot keygen)")
    link = LinkEndpoint(radio, "robot", key=key, clock=o.link_clock)
    runtime = RobotRuntime(devices, link, planner, params)
    # Log times are Unix ns from the loop's start, as the sim missions' (Foxglove's timeline).
    log_clock = LogClock.from_unix_s(o.link_clock())
    log = McapLog(o.log_path, clock=log_clock) if o.log_path is not None else None
    stats = LoopStats()
    watch = DeviceWatch()
    stop = o.stop or threading.Event()
    t0 = o.clock()
    offset = 0.0 if o.absolute_time else t0
    next_tick = t0
    try:
        while o.duration_s is None or o.clock() - t0 < o.duration_s:
            if stop.is_set():
                stats.ended_by = "stop"
                break
            start = o.clock()
            _log_tick(log, runtime.tick(start - offset), runtime, link)
            _watch_devices(watch, health, start - offset, link, log, stats)
            stats.ticks += 1
            elapsed = o.clock() - start
            stats.worst_tick_s = max(stats.worst_tick_s, elapsed)
            next_tick += params.tick_s
            wait = next_tick - o.clock()
            if wait > 0:
                o.sleep(wait)
            else:
                stats.overruns += 1
                next_tick = o.clock()  # do not try to catch up with a burst of ticks
        else:
            stats.ended_by = "duration"
    finally:
        link.close()  # saves the signing state: the next boot signs above every frame sent
        if log is not None:
            log.close()
        if o.summary_path is not None:
            _write_summary(o.summary_path, stats, runtime, link, health, o.extra_summary)
    return stats


def _write_summary(
    path: Path,
    stats: LoopStats,
    runtime: RobotRuntime,
    link: LinkEndpoint,
    health: HealthSource | None,
    extra: Callable[[], dict] | None,
) -> None:
    """The end-of-run summary (the SITL report reads it; a lab can too)."""
    summary = {
        "program": "robot",
        "ended_by": stats.ended_by,
        "loop": {
            "ticks": stats.ticks,
            "overruns": stats.overruns,
            "worst_tick_s": stats.worst_tick_s,
            "device_faults": stats.device_faults,
            "status_texts": stats.status_texts,
        },
        "attempt": runtime.attempt,
        "mission_id": runtime.mission_id,
        "link_endpoint": link.stats,
        "link_losses": [event.to_dict() for event in runtime.link_losses],
        "devices": health() if health is not None else {},
        **(extra() if extra is not None else {}),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=1, default=str) + "\n", encoding="utf-8")


def install_stop_signals(stop: threading.Event) -> dict[int, object]:
    """SIGINT and SIGTERM set `stop` (the loop ends after its tick, logs and link closed).

    Returns the handlers they replace (`restore_signals` puts them back)."""
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, lambda *_: stop.set())
    return previous


def restore_signals(previous: dict[int, object]) -> None:
    for sig, handler in previous.items():
        signal.signal(sig, handler)  # type: ignore[arg-type]


def run_onboard_hardware(
    hardware_config: Path | None,
    radio_url: str,
    planner: str,
    log_dir: Path,
    duration_s: float | None = None,
    key_path: Path | None = None,
    clock_spec: str | None = None,
    params_path: Path | None = None,
) -> LoopStats:
    """Build the real devices and the serial radio, then run the loop (on the Jetson).

    `clock_spec` overrides the config's `clock` (monotonic | sitl:PATH); `params_path` is
    `spibot robot --config`: the runtime and selection parameters (None: the defaults).
    """
    from spibot.hardware.robot_devices import load_hardware_config
    from spibot.link.keys import load_key

    if key_path is None:
        raise ValueError("the robot's link needs its signing key: --link-key FILE (spibot keygen)")
    key = load_key(key_path)
    config = load_hardware_config(hardware_config)
    robot_params = load_robot_params(params_path)
    calibrated_params(config)  # a bad calibration record fails before anything opens
    stop = threading.Event()
    previous = install_stop_signals(stop)
    try:
        return _run_hardware_loop(config, radio_url, planner, log_dir, duration_s, key, stop,
                                  clock_spec, (robot_params, params_path))  # fmt: skip
    finally:
        restore_signals(previous)


def _run_hardware_loop(
    config: HardwareConfig,
    radio_url: str,
    planner: str,
    log_dir: Path,
    duration_s: float | None,
    key: LinkKey,
    stop: threading.Event,
    clock_spec: str | None,
    robot_params: tuple[RobotProgramParams, Path | None] | None = None,
) -> LoopStats:
    from spibot.core.planners import make_planner
    from spibot.hardware.robot_devices import build_hardware_robot
    from spibot.link.serial_port import SerialRadioPort
    from spibot.sitl.clock import program_clock

    given, source = robot_params or (RobotProgramParams(), None)  # (--config's, its path)
    params = calibrated_params(config, given.runtime)
    the_planner = make_planner(planner, given.selection)
    clock, sleep, sitl = program_clock(clock_spec or config.clock, "robot", stop.is_set, stop.set)
    state, emulated = _emulated_state(config)

    def extra() -> dict:
        return {"params": given.summary(source), **(emulated() if emulated else {})}

    stamp = time.strftime("%Y%m%d-%H%M%S")
    options = LoopOptions(
        log_path=log_dir / f"robot-{stamp}.mcap",
        duration_s=duration_s,
        clock=clock,
        sleep=sleep,
        absolute_time=True,
        stop=stop,
        link_clock=wall_clock if sitl is None else sim_clock(clock),
        summary_path=log_dir / f"robot-{stamp}.summary.json",
        extra_summary=extra,
    )
    try:
        with build_hardware_robot(config, emulated_state=state, clock=clock) as hardware:
            log_dir.mkdir(parents=True, exist_ok=True)
            radio = SerialRadioPort(radio_url)
            return run_onboard(
                hardware.devices,
                radio,
                the_planner,
                params=params,
                key=key,
                health=hardware.health,
                options=options,
            )
    finally:
        if sitl is not None:
            sitl.close()


def _emulated_state(config: HardwareConfig) -> tuple[object | None, Callable[[], dict] | None]:
    """The emulated devices' state (emulated backends only) and a summary of what they served."""
    if "emulated" not in (config.gpio_backend, config.i2c_backend):
        return None, None
    from spibot.emulators.bench import device_stats, state_for

    state = state_for(config)
    return state, lambda: {"emulated_devices": device_stats(state)}


def calibrated_params(config: HardwareConfig, params: RuntimeParams | None = None) -> RuntimeParams:
    """RuntimeParams with the bench-measured FSR levels (`spibot hw calibrate`), if any."""
    from spibot.hardware.calibration import apply_fsr_levels

    params = params or RuntimeParams()
    if config.calibration is None:
        return params
    load = apply_fsr_levels(params.estimator.load, config.calibration.fsr)
    estimator = params.estimator.model_copy(update={"load": load})
    return params.model_copy(update={"estimator": estimator})
