"""`spibot sitl`: start the world, then `spibot robot` and `spibot drone`; watch; stop; report.

`run_sitl(SitlOptions(...))` (the CLI's `spibot sitl --scenario S --seed N [--planner P]
[--speed X] --out DIR`) lays out DIR as

    DIR/world/   sitl.json (the manifest), clock.bin, sensors.bin, world.json, stdout/stderr
    DIR/robot/   robot.yaml, params.yaml, link.key, logs/robot-*.mcap + .summary.json, stdout/stderr
    DIR/drone/   drone.yaml, camera.yaml, link.key, logs/drone-*.mcap + .summary.json, ...
    DIR/report.json

and runs:
1. the world (`python -m spibot.sitl.world_server`, MUJOCO_GL=egl), waiting for its manifest;
2. the program files from the manifest (`spibot.sitl.configs.write_program_files`), then the
   two programs with their ordinary command lines, each in its own folder:
   `spibot robot --hardware-config robot.yaml --config params.yaml --radio PTY --link-key
   link.key --planner P --log-dir logs` and `spibot drone --config drone.yaml` (run as
   `python -m spibot.cli ...`, the same entry point as the `spibot` script);
3. a watch loop (every 50 ms of wall time): the run ends when the world ends it (the drone
   program left the clock: its mission is over or it died; the time limit; a stall), when
   the world itself exits, when a program exits while the world is still at tick 0, or at
   the wall-time limit. A robot that dies later does not end the run: the drone program's
   link-loss failsafe has to deal with it, as in the field (its exit is in the report).
   `kill=("robot", T)` SIGKILLs a program once the sim clock reaches T (fault injection);
4. the stop: the world is told `stop` (it judges the hold and writes world.json), every
   program still running gets SIGINT (its clean stop: logs, signing state, summary), then
   SIGKILL after `grace_s`; the world is told `exit`, then SIGTERM / SIGKILL the same way;
5. report.json (`spibot.sitl.report`), with `processes` naming each one's exit code and how it
   ended (exited by itself, stopped, killed by the injection, killed after the grace period).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import IO, Any

from spibot.emulators.shared_state import read_manifest
from spibot.experiments.mission.config import MissionConfig
from spibot.sitl.clock import ClockBlock
from spibot.sitl.configs import TargetSource, write_program_files
from spibot.sitl.report import SitlInputs, build_report, load_json, newest
from spibot.world.scenarios import sample_episode

POLL_S = 0.05


class SitlError(RuntimeError):
    """The run could not start (the world never came up); the message says why."""


@dataclass
class SitlOptions:
    """One SITL run (see the module docstring)."""

    scenario: str
    seed: int
    out: Path
    planner: str = "affordance"
    speed: float | None = None  # None: lock-step
    target: TargetSource = "fixed"
    config: MissionConfig = field(default_factory=MissionConfig)
    kill: tuple[str, float] | None = None  # (program, sim time): SIGKILL it then
    grace_s: float = 10.0
    startup_timeout_s: float = 120.0
    wall_timeout_s: float = 3600.0


@dataclass
class Child:
    """One process of the run."""

    name: str
    command: list[str]
    popen: subprocess.Popen
    started: float = field(default_factory=time.perf_counter)
    ended_how: str = ""  # exited | stopped (SIGINT) | killed (injected) | killed after grace
    ended_t: float | None = None  # sim time when it was seen ended
    stdin: IO[bytes] | None = None

    @property
    def alive(self) -> bool:
        return self.popen.poll() is None

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "pid": self.popen.pid,
            "exit_code": self.popen.returncode,
            "ended": self.ended_how or "exited",
            "ended_at_sim_s": self.ended_t,
            "command": " ".join(self.command),
        }


def _spawn(name: str, command: list[str], cwd: Path, env: dict[str, str], stdin: int) -> Child:
    cwd.mkdir(parents=True, exist_ok=True)
    with open(cwd / "stdout.log", "wb") as out, open(cwd / "stderr.log", "wb") as err:
        popen = subprocess.Popen(
            command, cwd=cwd, env=env, stdin=stdin, stdout=out, stderr=err, start_new_session=True
        )
    return Child(name, command, popen, stdin=popen.stdin)


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("MUJOCO_GL", "egl")
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra)
    return env


def _config_file(run_dir: Path, config: MissionConfig) -> Path:
    path = run_dir / "world" / "mission_config.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(config.model_dump_json(indent=1), encoding="utf-8")
    return path


class SitlRun:
    """The processes of one run and the watch loop over them."""

    def __init__(self, options: SitlOptions) -> None:
        self.o = options
        self.dir = options.out
        self.children: dict[str, Child] = {}
        self.ended_by = ""
        self.injected: list[dict[str, Any]] = []
        self.clock: ClockBlock | None = None
        self.wall0 = time.perf_counter()

    # -- start -------------------------------------------------------------------------------
    def start_world(self) -> dict[str, Any]:
        o, world_dir = self.o, self.dir / "world"
        command = [sys.executable, "-m", "spibot.sitl.world_server", "--scenario", o.scenario,
                   "--seed", str(o.seed), "--dir", str(world_dir), "--control-stdin",
                   "--config", str(_config_file(self.dir, o.config))]  # fmt: skip
        if o.speed is not None:
            command += ["--speed", str(o.speed)]
        self.children["world"] = _spawn("world", command, world_dir, _env(), subprocess.PIPE)
        manifest_path = world_dir / "sitl.json"
        deadline = time.perf_counter() + o.startup_timeout_s
        while not manifest_path.exists():
            world = self.children["world"]
            if not world.alive:
                error = (world_dir / "stderr.log").read_text(errors="replace")[-2000:]
                raise SitlError(f"the world exited ({world.popen.returncode}) at start:\n{error}")
            if time.perf_counter() > deadline:
                raise SitlError("the world did not come up within the start-up timeout")
            time.sleep(POLL_S)
        manifest = read_manifest(manifest_path)
        self.clock = ClockBlock.open(Path(manifest["clock_file"]))
        return manifest

    def start_programs(self, manifest: dict[str, Any]) -> dict[str, Path]:
        o = self.o
        spec = sample_episode(o.scenario, o.seed)
        files = write_program_files(
            self.dir,
            self.dir / "world" / "sitl.json",
            manifest,
            spec,
            o.config,
            o.target,
            lockstep=o.speed is None,
        )
        cli = [sys.executable, "-m", "spibot.cli"]
        robot = [*cli, "robot", "--hardware-config", "robot.yaml", "--config", "params.yaml",
                 "--radio", manifest["ptys"]["robot_radio"], "--link-key", "link.key",
                 "--planner", o.planner, "--log-dir", "logs"]  # fmt: skip
        drone = [*cli, "drone", "--config", "drone.yaml"]
        for name, command in (("robot", robot), ("drone", drone)):
            self.children[name] = _spawn(name, command, self.dir / name, _env(), subprocess.DEVNULL)
        return files

    # -- watch -------------------------------------------------------------------------------
    def sim_time(self) -> tuple[int, float]:
        if self.clock is None:
            return 0, 0.0
        state = self.clock.read()
        return state.tick, state.t

    def _note_ended(self, t: float) -> None:
        for child in self.children.values():
            if child.ended_t is None and not child.alive:
                child.ended_t = round(t, 3)

    def _inject(self, t: float) -> None:
        if self.o.kill is None or self.injected:
            return
        name, at = self.o.kill
        child = self.children.get(name)
        if child is not None and child.alive and t >= at:
            child.popen.send_signal(signal.SIGKILL)
            child.ended_how = "killed (injected)"
            self.injected.append({"name": name, "signal": "SIGKILL", "at_sim_s": round(t, 3)})

    def watch(self) -> str:
        """Until the run ends; returns why."""
        world_json = self.dir / "world" / "world.json"
        deadline = self.wall0 + self.o.wall_timeout_s
        while True:
            tick, t = self.sim_time()
            self._inject(t)
            self._note_ended(t)
            if world_json.exists():
                return "world finished"
            if not self.children["world"].alive:
                return f"world exited ({self.children['world'].popen.returncode})"
            for name in ("robot", "drone"):
                child = self.children[name]
                if not child.alive and tick == 0 and not child.ended_how:
                    return f"{name} exited during start-up ({child.popen.returncode})"
            if time.perf_counter() > deadline:
                return "wall-time limit"
            time.sleep(POLL_S)

    # -- stop --------------------------------------------------------------------------------
    def _tell_world(self, line: str) -> None:
        world = self.children.get("world")
        if world is None or world.stdin is None or not world.alive:
            return
        try:
            world.stdin.write(line.encode() + b"\n")
            world.stdin.flush()
        except OSError:
            pass

    def _wait(self, children: list[Child], seconds: float) -> None:
        deadline = time.perf_counter() + seconds
        while any(c.alive for c in children) and time.perf_counter() < deadline:
            self._note_ended(self.sim_time()[1])
            time.sleep(POLL_S)

    def _stop(self, children: list[Child], sig: signal.Signals, how: str) -> None:
        for child in children:
            if child.alive:
                child.popen.send_signal(sig)
                child.ended_how = child.ended_how or how
        self._wait(children, self.o.grace_s)
        for child in children:
            if child.alive:
                child.popen.kill()
                child.ended_how = "killed after grace"
        for child in children:
            child.popen.wait()

    def stop(self) -> None:
        """The world judges and writes world.json; the programs stop; the world leaves."""
        if "world" not in self.children:
            return
        world_json = self.dir / "world" / "world.json"
        if not world_json.exists():
            self._tell_world("stop")
            deadline = time.perf_counter() + 60.0
            while not world_json.exists() and self.children["world"].alive:
                if time.perf_counter() > deadline:
                    break
                time.sleep(POLL_S)
        programs = [self.children[n] for n in ("robot", "drone") if n in self.children]
        # A program that left the clock (the drone after its mission) is on its way out.
        result = load_json(world_json) or {}
        left = {e["name"] for e in result.get("clock", {}).get("events", [])
                if e["event"] == "disconnected"}  # fmt: skip
        self._wait([c for c in programs if c.name in left], self.o.grace_s)
        self._stop(programs, signal.SIGINT, "stopped")
        self._tell_world("exit")
        world = self.children["world"]
        if world.stdin is not None:
            world.stdin.close()
        self._wait([world], self.o.grace_s)
        self._stop([world], signal.SIGTERM, "stopped")
        self._note_ended(self.sim_time()[1])
        if self.clock is not None:
            self.clock.close()

    # -- report ------------------------------------------------------------------------------
    def report(self, ended_by: str, files: dict[str, Path]) -> dict[str, Any]:
        o = self.o
        world = load_json(self.dir / "world" / "world.json")
        if world is None:
            raise SitlError(f"the world left no world.json ({ended_by}); see {self.dir}/world")
        robot_logs, drone_logs = self.dir / "robot" / "logs", self.dir / "drone" / "logs"
        sitl = {
            "mode": "lockstep" if o.speed is None else "paced",
            "speed": o.speed,
            "target_source": o.target,
            "ended_by": ended_by,
            "world_ended_by": world.get("ended_by"),
            "injected": self.injected,
            "clock_events": world.get("clock", {}).get("events", []),
            "timing": world.get("timing", {}),
            "files": {name: str(path.relative_to(self.dir)) for name, path in files.items()},
        }
        sitl["what_happened"] = what_happened(self.children.values(), self.injected, world)
        inputs = SitlInputs(
            spec=sample_episode(o.scenario, o.seed),
            planner=o.planner,
            world=world,
            robot_summary=load_json(newest(robot_logs, "robot-*.summary.json")),
            drone_summary=load_json(newest(drone_logs, "drone-*.summary.json")),
            robot_log=newest(robot_logs, "robot-*.mcap"),
            drone_log=newest(drone_logs, "drone-*.mcap"),
            processes=[c.to_dict() for c in self.children.values()],
            sitl=sitl,
            success_lift_m=o.config.success_lift_m,
            trajectory_rate_hz=o.config.trajectory_rate_hz,
            wall_time_s=time.perf_counter() - self.wall0,
        )
        return build_report(inputs)


def what_happened(children: Any, injected: list[dict], world: dict[str, Any]) -> list[str]:
    """One line per thing a reader should know: injected faults, how each process ended."""
    lines = [f"injected: {i['signal']} to {i['name']} at t = {i['at_sim_s']} s" for i in injected]
    for child in children:
        code = child.popen.returncode
        how = child.ended_how or "exited"
        at = "" if child.ended_t is None else f" at t = {child.ended_t} s"
        lines.append(f"{child.name}: {how}, exit code {code}{at}")
    lines.append(f"world: run ended by {world.get('ended_by')}")
    return lines


def run_sitl(options: SitlOptions) -> dict[str, Any]:
    """One SITL mission; writes DIR/report.json and returns it (SitlError if it cannot start)."""
    # The three processes get paths to the same files: absolute, whatever their working folder.
    options = replace(options, out=options.out.resolve())
    options.out.mkdir(parents=True, exist_ok=True)
    run = SitlRun(options)
    files: dict[str, Path] = {}
    try:
        manifest = run.start_world()
        files = run.start_programs(manifest)
        ended_by = run.watch()
    except BaseException:
        run.stop()
        raise
    run.stop()
    report = run.report(ended_by, files)
    (options.out / "report.json").write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    return report
