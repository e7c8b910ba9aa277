"""The SITL world process: physics, the emulated devices, the clock, ground truth.

`python -m spibot.sitl.world_server --scenario S --seed N --dir RUN/world [--speed X]` (the
orchestrator starts it; docs/sitl.md). It builds the episode's `SimWorld` and serves, from one
select loop in one thread:

- the clock (`spibot.sitl.clock.ClockServer`): `clock.bin` and the clock socket;
- the robot's servo bus and the drone's winch on ptys (`spibot.sitl.feeds`), the two SiK radios
  as a pty pair through the simulated air link (`spibot.sitl.lines.RadioPair`);
- the robot's I2C/GPIO readings in `sensors.bin` (`feeds.SensorFeed`);
- the autopilot: `spibot.sim.mavlink_vehicle.VehicleEmulator` on a UDP loopback port, in front
  of the simulated drone;
- the drone camera's frames on a socket (`spibot.sitl.camera_server`);

and writes `sitl.json`, the manifest naming all of them (written last, atomically: once it
exists, everything in it is being served). Per tick, lock-step: wait until every connected
program acknowledged the tick (serving their device traffic meanwhile; a program that dies
drops out), apply the servo moves and the winch command that came in, step the physics one
20 ms tick, take the devices' new state (servo angles, drum, sensor block), advance the radio
and deliver its bytes, poll the vehicle emulator (targets in, telemetry out), render a camera
frame if one is due, sample the truth, publish the new tick. Paced (`--speed X`): the same,
each tick when its wall time has come, without waiting for anyone.

The run ends when the drone program leaves the clock (its mission is over, or it died), at the
mission's time limit, when the simulation diverges, when a program stops acknowledging ticks
(`ack_timeout_s`), or when the orchestrator says `stop` on stdin. Then the success judge
watches the hold (`spibot.experiments.mission.judge`, ground truth) and `world.json` gets
the verdict parts, the truth samples, the ground truth at each camera frame's capture
(`perception_truth`), the device counters and the timing. The world then keeps
serving the devices (so the programs' own stops can still talk to them) until stdin says
`exit` or closes, or `linger_s` has passed.
"""

from __future__ import annotations

import argparse
import json
import os
import select
import signal
import sys
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from spibot.config import load_model
from spibot.core.constants import CONTROL_PERIOD_S
from spibot.drone.perception.camera_model import CameraIntrinsics
from spibot.emulators.shared_state import MANIFEST_VERSION
from spibot.experiments.mission.config import MissionConfig
from spibot.experiments.mission.judge import SuccessJudge
from spibot.link.sik_channel import SikChannel
from spibot.sim.drone_camera import CAMERA_NAME
from spibot.sim.mavlink_vehicle import VehicleEmulator, VehicleParams
from spibot.sim.world import SimulationDiverged, SimWorld
from spibot.sitl.camera_server import CameraServer
from spibot.sitl.clock import ClockServer
from spibot.sitl.configs import adc_config, robot_bus_config, winch_config
from spibot.sitl.feeds import SensorFeed, ServoFeed, WinchFeed
from spibot.sitl.lines import PtyLine, RadioPair
from spibot.world.scenarios import sample_episode

LOOPBACK = "127.0.0.1"
PROGRAMS = ("robot", "drone")


@dataclass
class WorldOptions:
    """What one world run is: the episode, the folder, the pacing and the patience."""

    scenario: str
    seed: int
    directory: Path
    speed: float | None = None  # None: lock-step
    config: MissionConfig = field(default_factory=MissionConfig)
    startup_timeout_s: float = 180.0  # wall time for both programs to connect and ack tick 0
    ack_timeout_s: float = 60.0  # wall time a program may take for one tick
    linger_s: float = 30.0  # serving the devices after the run, for the programs' stops
    control_fd: int | None = None  # the orchestrator's pipe (stdin): "stop", "exit", EOF


@dataclass
class Timing:
    """Where the world's wall time went."""

    start: float = field(default_factory=time.perf_counter)
    pace0: float = 0.0  # paced: the wall time of tick 0 (set when both programs are in)
    step_s: float = 0.0
    waiting_s: float = 0.0
    late_ticks: int = 0  # paced: ticks that started after their wall time

    def to_dict(self, ticks: int) -> dict[str, float]:
        wall = time.perf_counter() - self.start
        return {
            "wall_s": round(wall, 3),
            "physics_s": round(self.step_s, 3),
            "waiting_for_programs_s": round(self.waiting_s, 3),
            "late_ticks": self.late_ticks,
            "wall_per_tick_ms": round(1000.0 * wall / max(ticks, 1), 3),
        }


class SitlWorld:
    """One SITL world: build it, `run()` it (see the module docstring)."""

    def __init__(self, options: WorldOptions) -> None:
        self.o = o = options
        cfg = o.config
        o.directory.mkdir(parents=True, exist_ok=True)
        self.spec = sample_episode(o.scenario, o.seed)
        self.world = SimWorld(self.spec, cfg.world)
        self.clock = ClockServer(o.directory / "clock.bin", CONTROL_PERIOD_S, o.speed)
        self.servo = ServoFeed(self.world, robot_bus_config())
        self.winch = WinchFeed(self.world, winch_config(), CONTROL_PERIOD_S)
        self.sensors = SensorFeed(self.world, o.directory / "sensors.bin", adc_config())
        self.channel = SikChannel(cfg.link, self.spec.seeds.link)
        self.radio = RadioPair(self.channel)
        flight = self.world.flight
        self.vehicle = VehicleEmulator(
            goto=flight.goto,
            position=flight.position,
            attitude=self.world.drone.station.drone_rpy,
            params=VehicleParams(dialect=cfg.autopilot.dialect),
            frame=cfg.autopilot.local_frame(),
            bind=(LOOPBACK, 0),
        )
        self.camera = CameraServer(self.world, cfg.camera, wait_for_renderer=o.speed is None)
        self.tick = 0
        self.seen: set[str] = set()
        self.stop_reason: str | None = None
        self.exit_now = False
        self.timing = Timing()
        self.truth: list[list[float]] = []  # [t, x, y, yaw, tilt] at the trajectory rate
        self._next_sample = 0.0
        self._control = o.control_fd
        self._control_buffer = b""
        self.manifest_path = o.directory / "sitl.json"
        self._write_manifest()

    # -- the manifest ------------------------------------------------------------------------
    def _lines(self) -> list[PtyLine]:
        return [self.servo.line, self.winch.line, *self.radio.lines()]

    def camera_intrinsics(self) -> CameraIntrinsics:
        c = self.o.config.camera
        fovy = float(self.world.model.cam_fovy[self.world.model.camera(CAMERA_NAME).id])
        return CameraIntrinsics.from_vertical_fov(c.width, c.height, fovy)

    def _write_manifest(self) -> None:
        k = self.camera_intrinsics()
        manifest = {
            "version": MANIFEST_VERSION,
            "pid": os.getpid(),
            "scenario": self.o.scenario,
            "seed": self.o.seed,
            "mode": "lockstep" if self.o.speed is None else "paced",
            "speed": self.o.speed,
            "tick_s": CONTROL_PERIOD_S,
            "clock_file": str(self.clock.path),
            "clock_socket": self.clock.socket_name,
            "sensors_file": str(self.sensors.block.path),
            "camera_socket": self.camera.socket_name,
            "camera": {"width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy, "cx": k.cx,
                       "cy": k.cy},
            "ptys": {line.name: line.slave_path for line in self._lines()},
            "autopilot": f"udpout:{LOOPBACK}:{self.vehicle.address[1]}",
        }  # fmt: skip
        tmp = self.manifest_path.with_suffix(".tmp")
        tmp.write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
        os.replace(tmp, self.manifest_path)

    # -- serving -----------------------------------------------------------------------------
    def serve(self, timeout_s: float) -> None:
        """One select over every socket and pty; handle whatever is ready."""
        lines = {line.fileno(): line for line in self._lines()}
        clock_socks = self.clock.sockets()
        camera_socks = self.camera.sockets()
        watched: list[Any] = [*lines, *clock_socks, *camera_socks]
        if self._control is not None:
            watched.append(self._control)
        ready, _, _ = select.select(watched, [], [], max(0.0, timeout_s))
        t = self.clock.t
        for item in ready:
            if item in lines:
                line = lines[item]
                if line.device is not None:
                    line.service(t)
                else:
                    self.radio.service(line)
            elif item in clock_socks:
                self.clock.on_readable(item)
                self.seen |= self.clock.connected()
            elif item in camera_socks:
                self.camera.on_readable(item)
            elif item is self._control:
                self._on_control()

    def _on_control(self) -> None:
        assert self._control is not None
        try:
            data = os.read(self._control, 1024)
        except OSError:
            data = b""
        if not data:  # the orchestrator is gone: stop, and do not linger
            self._control = None
            self.stop_reason = self.stop_reason or "stopped: the orchestrator went away"
            self.exit_now = True
            return
        self._control_buffer += data
        while b"\n" in self._control_buffer:
            line, self._control_buffer = self._control_buffer.split(b"\n", 1)
            if line.strip() == b"stop":
                self.stop_reason = self.stop_reason or "stopped by the orchestrator"
            elif line.strip() == b"exit":
                self.exit_now = True

    def request_stop(self, reason: str) -> None:
        """A signal handler's way in: end the run (a second request: leave at once)."""
        if self.stop_reason is not None:
            self.exit_now = True
        self.stop_reason = self.stop_reason or reason

    # -- the run -----------------------------------------------------------------------------
    def _drone_gone(self) -> bool:
        return "drone" in self.seen and "drone" not in self.clock.connected()

    def _end_reason(self) -> str | None:
        if self.stop_reason is not None:
            return self.stop_reason
        if self._drone_gone():
            return "drone_exited"
        if self.clock.t >= self.o.config.max_sim_time_s - 1e-9:
            return "time_limit"
        return None

    def _startup(self) -> str | None:
        """Serve until both programs connected and acknowledged tick 0 (lock-step) or connected."""
        deadline = time.perf_counter() + self.o.startup_timeout_s
        while True:
            if self.stop_reason is not None:
                return self.stop_reason
            ready = set(PROGRAMS) <= self.seen
            if ready and (self.clock.acked() or not self.clock.lockstep):
                self.timing.pace0 = time.perf_counter()
                return None
            if time.perf_counter() > deadline:
                missing = sorted(set(PROGRAMS) - self.seen) or self.clock.laggards()
                return f"startup: {', '.join(missing)} did not start within the timeout"
            self.serve(0.2)

    def _wait_tick(self) -> str | None:
        """Serve until the next tick may run; returns why the run ends instead, if it does."""
        start = time.perf_counter()
        try:
            if self.clock.lockstep:
                return self._wait_acks(start)
            due = self.timing.pace0 + (self.tick + 1) * CONTROL_PERIOD_S / (self.o.speed or 1.0)
            if time.perf_counter() > due:
                self.timing.late_ticks += 1
            self.serve(0.0)  # late or not, every tick answers what is waiting
            while (remaining := due - time.perf_counter()) > 0:
                if (reason := self._end_reason()) is not None:
                    return reason
                self.serve(remaining)
            return self._end_reason()
        finally:
            self.timing.waiting_s += time.perf_counter() - start

    def _wait_acks(self, start: float) -> str | None:
        deadline = start + self.o.ack_timeout_s
        while not self.clock.acked():
            if (reason := self._end_reason()) is not None:
                return reason
            if time.perf_counter() > deadline:
                names = ", ".join(self.clock.laggards())
                return f"stalled: {names} did not acknowledge tick {self.tick}"
            self.serve(0.5)
        self.serve(0.0)  # bytes written just before an acknowledgement
        return self._end_reason()

    def advance(self) -> float:
        """One control tick of the world (the order is the module docstring's)."""
        self.servo.apply()
        self.winch.apply()
        start = time.perf_counter()
        t = self.world.step()
        self.timing.step_s += time.perf_counter() - start
        self.tick += 1
        self.servo.snapshot()
        self.winch.snapshot()
        self.sensors.publish(self.tick, t)
        self.channel.advance(t)
        self.radio.deliver()
        self.vehicle.poll(t)
        self.camera.after_tick(t)
        self._sample_truth(t)
        self.clock.publish(self.tick, t)
        return t

    def _sample_truth(self, t: float) -> None:
        if t + 1e-9 < self._next_sample:
            return
        self._next_sample += 1.0 / self.o.config.trajectory_rate_hz
        truth = self.world.truth()
        x, y, yaw = truth.robot_in_target
        self.truth.append([round(t, 3), round(x, 4), round(y, 4), round(yaw, 4),
                           round(truth.robot_tilt_rad, 5)])  # fmt: skip

    def run(self) -> dict[str, Any]:
        """Start-up, ticks until the end, the judge, world.json, then linger."""
        reason = self._startup()
        diverged = None
        while reason is None:
            reason = self._wait_tick()
            if reason is not None:
                break
            try:
                self.advance()
            except SimulationDiverged as error:
                diverged, reason = str(error), "sim_diverged"
        result = self._result(reason, diverged)
        (self.o.directory / "world.json").write_text(
            json.dumps(result, indent=1, default=str) + "\n", encoding="utf-8"
        )
        self._linger()
        return result

    def _result(self, reason: str, diverged: str | None) -> dict[str, Any]:
        cfg = self.o.config
        t_end = float(self.world.data.time)
        judge = SuccessJudge(cfg.success_lift_m, cfg.success_hold_s, cfg.reeled_in_m)
        verdict = judge.judge(self.world, None, diverged)  # type: ignore[arg-type]
        truth = verdict.final_truth
        return {
            "ended_by": reason,
            "t_end": t_end,
            "ticks": self.tick,
            "diverged": diverged,
            "verdict": {
                "held": verdict.held,
                "lifted": verdict.lifted,
                "reeled_in": verdict.reeled_in,
                "success_if_drone_agrees": verdict.success,
            },
            "truth_final": asdict(truth),
            "truth": self.truth,
            "clock": {"events": self.clock.events, "ticks_sent": self.clock.ticks_sent},
            "devices": self.device_counters(),
            "channel": self.channel.stats,
            "vehicle": {
                "mode_path": list(self.vehicle.mode_path),
                "counts": dict(self.vehicle.counts),
            },
            "timing": {**self.timing.to_dict(self.tick), "render_s": self.camera.render_s},
            "perception_truth": {
                "symmetric": cfg.camera.detector.target_yaw_symmetric,
                "frames": self.camera.truth,
            },
        }

    def device_counters(self) -> dict[str, dict]:
        """Bytes and packets per emulated device, as the world served them."""
        frames = self.radio.frames()
        v = self.vehicle
        return {
            "servo_bus": self.servo.counters(),
            "winch": self.winch.counters(),
            "robot_radio": {**self.radio.robot.stats.to_dict(), "frames_in": frames["robot"]},
            "drone_radio": {**self.radio.drone.stats.to_dict(), "frames_in": frames["drone"]},
            "autopilot": {
                "bytes_in": v.bytes_received,
                "bytes_out": v.bytes_sent,
                "datagrams_in": v.datagrams_received,
                "datagrams_out": v.datagrams_sent,
            },
            "camera": self.camera.counters(),
            "sensor_block": self.sensors.counters(),
        }

    def _linger(self) -> None:
        deadline = time.perf_counter() + self.o.linger_s
        while not self.exit_now and time.perf_counter() < deadline:
            self.serve(0.1)

    def close(self) -> None:
        for line in self._lines():
            line.close()
        self.vehicle.close()
        self.camera.close()
        self.clock.close()
        self.sensors.block.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="The SITL world process (docs/sitl.md).")
    parser.add_argument("--scenario", required=True)
    parser.add_argument("--seed", type=int, required=True)
    parser.add_argument("--dir", type=Path, required=True)
    parser.add_argument("--speed", type=float, default=None)
    parser.add_argument("--config", type=Path, default=None, help="MissionConfig YAML")
    parser.add_argument("--max-sim-time", type=float, default=None)
    parser.add_argument(
        "--control-stdin", action="store_true", help="Take stop/exit lines on stdin (orchestrator)."
    )
    args = parser.parse_args(argv)
    config = load_model(MissionConfig, args.config)
    if args.max_sim_time is not None:
        config = config.model_copy(update={"max_sim_time_s": args.max_sim_time})
    options = WorldOptions(args.scenario, args.seed, args.dir, args.speed, config)
    options.control_fd = sys.stdin.fileno() if args.control_stdin else None
    try:
        world = SitlWorld(options)
    except Exception:
        (args.dir / "world_error.txt").write_text(traceback.format_exc(), encoding="utf-8")
        raise
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: world.request_stop("stopped by a signal"))
    try:
        world.run()
    except Exception:
        (args.dir / "world_error.txt").write_text(traceback.format_exc(), encoding="utf-8")
        raise
    finally:
        world.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
