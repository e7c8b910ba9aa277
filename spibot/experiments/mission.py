"""One full simulated retrieval mission: world + robot runtime + drone manager + radio link.

`run_mission(scenario, seed, planner)` wires the same robot and drone code that would run on
the Jetson and the companion computer to the MuJoCo world through the device protocols and a
simulated SiK radio carrying real MAVLink 2 frames. Success is decided by simulation ground
truth (target lifted >= 0.3 m, held by the robot, robot reeled in), never by what the robot or
the drone believe; their belief is reported beside it as `claimed_success`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from spibot.core.constants import CONTROL_PERIOD_S
from spibot.core.planners import make_planner
from spibot.core.selection import SelectionParams
from spibot.drone.mission_manager import MissionManager
from spibot.drone.params import DroneMissionParams
from spibot.link.endpoint import LinkEndpoint
from spibot.link.sik_channel import LinkParams, SikChannel
from spibot.logs.mcap_log import McapLog
from spibot.robot.runtime import Mode, RobotDevices, RobotRuntime, RuntimeParams
from spibot.sim.world import SimulationDiverged, SimWorld, WorldParams
from spibot.world.scenarios import EpisodeSpec, sample_episode


class MissionConfig(BaseModel):
    """Everything a mission can be configured with (YAML sections of `--config`)."""

    model_config = ConfigDict(extra="forbid")

    selection: SelectionParams = Field(default_factory=SelectionParams)
    runtime: RuntimeParams = Field(default_factory=RuntimeParams)
    drone: DroneMissionParams = Field(default_factory=DroneMissionParams)
    link: LinkParams = Field(default_factory=LinkParams)
    world: WorldParams = Field(default_factory=WorldParams)
    max_sim_time_s: float = Field(
        240.0, gt=0, description="Hard stop of the simulation (the drone gives up at 180 s)."
    )
    success_lift_m: float = Field(
        0.3, gt=0, description="Ground-truth success: case bottom this high above the surface."
    )
    success_hold_s: float = Field(
        1.0, gt=0, description="Ground truth is watched this long after the drone finishes."
    )
    reeled_in_m: float = Field(
        0.3, gt=0, description="Ground-truth success: at most this much line still paid out."
    )
    trajectory_rate_hz: float = Field(10.0, gt=0, description="Report trajectory sampling.")


@dataclass
class MissionResult:
    report: dict
    world: SimWorld | None = None
    frames: list = field(default_factory=list)


def _segments(labels: list[tuple[float, str, int]], t_end: float) -> list[dict]:
    out: list[dict] = []
    for t, label, attempt in labels:
        if out and out[-1]["action"] == label and out[-1]["attempt"] == attempt:
            continue
        if out:
            out[-1]["t_end"] = t
        out.append({"action": label, "t_start": t, "t_end": t_end, "attempt": attempt})
    return out


def _held_and_lifted(world: SimWorld, cfg: MissionConfig) -> tuple[bool, bool]:
    touching = False
    lifted = True
    for _ in range(round(cfg.success_hold_s / CONTROL_PERIOD_S)):
        world.winch.set_line_speed(0.0)
        world.step()
        truth = world.truth()
        touching = touching or truth.target_touching_robot
        lifted = lifted and truth.target_lift_m >= cfg.success_lift_m
    return touching and lifted, lifted


def _label(mode: str, action: str) -> str:
    if mode == Mode.RETRIEVING:
        return "retrieving"
    if mode == Mode.RETRY_WAIT:
        return "retry"
    return action


def run_mission(
    scenario: str,
    seed: int,
    planner: str = "affordance",
    config: MissionConfig | None = None,
    log_path: Path | None = None,
    on_tick: Callable[[float, str], None] | None = None,
    frame_callback: Callable[[SimWorld], None] | None = None,
    frame_period_s: float = 0.1,
    spec: EpisodeSpec | None = None,
    on_step: Callable[[SimWorld, object], None] | None = None,
) -> MissionResult:
    """Run one mission; returns the report dict (see docs/mission.md for its keys)."""
    cfg = config or MissionConfig()
    spec = spec or sample_episode(scenario, seed)
    wall0 = time.perf_counter()
    world = SimWorld(spec, cfg.world)
    channel = SikChannel(cfg.link, spec.seeds.link)
    robot_link = LinkEndpoint(channel.robot_port, "robot")
    drone_link = LinkEndpoint(channel.drone_port, "drone")
    devices = RobotDevices(
        servos=world.servos,
        ranges=world.rangefinders,
        force=world.sensors.force,
        imu=world.sensors.imu,
    )
    robot = RobotRuntime(
        devices,
        robot_link,
        make_planner(planner, cfg.selection),
        cfg.runtime,
    )
    # The drone's own estimate of the target's world position: its camera sees the case from
    # above; a few cm of error, drawn once per mission (perception model's ground error).
    rng = np.random.default_rng(spec.seeds.perception + 1)
    target_guess = (spec.target.x + rng.normal(0, 0.03), spec.target.y + rng.normal(0, 0.03))
    landing = spec.landings[0]
    drone = MissionManager(
        world.winch,
        world.flight,
        world.detector,
        drone_link,
        (landing.x, landing.y),
        cfg.drone,
        target_world_xy=lambda t: target_guess,
        target_xy_hint=target_guess,
    )
    log = McapLog(log_path) if log_path is not None else None
    dt = 1.0 / cfg.trajectory_rate_hz
    trajectory: list[list[float]] = []
    estimate: list[list[float]] = []
    labels: list[tuple[float, str, int]] = []
    robot_events: list[dict] = []
    switches = 0
    ground_ticks = 0
    last_ground_action: str | None = None
    t_next_sample = 0.0
    t_next_frame = 0.0
    start_times: dict[int, float] = {}
    grasp_times: dict[int, float] = {}
    max_tilt_ground = 0.0
    t = 0.0
    diverged: str | None = None
    try:
        if log is not None:
            log.mark_event(
                0.0, "mission_start", scenario=spec.scenario, seed=spec.seed, planner=planner
            )
        while t < cfg.max_sim_time_s:
            try:
                t = world.step()
            except SimulationDiverged as error:
                diverged = str(error)
                if log is not None:
                    log.mark_event(t, "sim_diverged", detail=diverged)
                break
            channel.advance(t)
            rec = robot.tick(t)
            phase = drone.step(t)
            label = _label(rec.mode, rec.action)
            labels.append((t, label, robot.attempt))
            for name in rec.received:
                if name == "StartMission" and robot.attempt not in start_times:
                    start_times[robot.attempt] = t
            for name in rec.sent:
                if name == "GraspConfirmed":
                    grasp_times[robot.attempt] = t
                if name != "RobotStatus":
                    robot_events.append({"t": t, "sent": name, "attempt": robot.attempt})
                    if log is not None:
                        log.mark_event(t, "robot_sent", message=name, attempt=robot.attempt)
            if rec.mode == Mode.GROUND:
                ground_ticks += 1
                if last_ground_action is not None and rec.action != last_ground_action:
                    switches += 1
                last_ground_action = rec.action
            else:
                last_ground_action = None
            if t >= t_next_sample:
                t_next_sample += dt
                truth = world.truth()
                x, y, yaw = truth.robot_in_target
                trajectory.append([round(t, 3), round(x, 4), round(y, 4), round(yaw, 4)])
                st = rec.state
                if st["mission_started"]:
                    estimate.append(
                        [round(t, 3), round(st["distance_m"], 4), round(st["heading_error_rad"], 4)]
                    )
                    if rec.mode == Mode.GROUND:
                        max_tilt_ground = max(max_tilt_ground, truth.robot_tilt_rad)
                if log is not None:
                    log.write("/truth", t, asdict(truth))
                    log.write("/robot/estimator", t, robot.estimator.status(t))
                    log.write("/drone/state", t, {"phase": str(phase), "attempt": drone.attempt})
            if log is not None:
                rec.log_to(log)
                for link_name, endpoint in (("robot", robot_link), ("drone", drone_link)):
                    for fr in endpoint.drain_frames():
                        log.write(
                            f"/link/{link_name}",
                            fr.t,
                            {
                                "direction": fr.direction,
                                "msg_type": fr.msg_type,
                                "sysid": fr.sysid,
                                "compid": fr.compid,
                                "hex": fr.data.hex(),
                            },
                        )
            else:
                robot_link.drain_frames()
                drone_link.drain_frames()
            if frame_callback is not None and t >= t_next_frame:
                t_next_frame += frame_period_s
                frame_callback(world)
            if on_tick is not None:
                on_tick(t, label)
            if on_step is not None:
                on_step(world, rec)  # tests and tools: the world and the robot's tick record
            if drone.done:
                break
        # Ground truth, after the drone says it is done: is the case up, held and reeled in?
        # Watched over a short hold (the winch stopped): a single instant can miss the leg
        # contacts of a case that is held, or catch one that is falling out.
        held, lifted = _held_and_lifted(world, cfg)
        truth = world.truth()
        reeled = truth.paid_out_m <= cfg.reeled_in_m
        success = bool(held and lifted and reeled) and diverged is None
        summary = drone.summary()
        claimed = bool(drone.claimed_success)
        final_attempt = robot.attempt
        ground_time = None
        if success and final_attempt in grasp_times and final_attempt in start_times:
            ground_time = grasp_times[final_attempt] - start_times[final_attempt]
        first_descent = summary.get("first_descent_start_t") or 0.0
        failure_reason = None
        if not success:
            if not held:
                failure_reason = f"target not held ({summary.get('outcome')})"
            elif not lifted:
                failure_reason = f"target not lifted ({summary.get('outcome')})"
            else:
                failure_reason = f"robot not reeled in ({summary.get('outcome')})"
            if summary.get("outcome") not in (None, "success"):
                failure_reason = str(summary.get("outcome"))
            if diverged is not None:
                failure_reason = "sim_diverged"
        ground_s = ground_ticks * world.model.opt.timestep * world.n_substeps
        report = {
            "scenario": spec.scenario,
            "seed": spec.seed,
            "planner": planner,
            "success": success,
            "claimed_success": claimed,
            "attempts": int(summary.get("attempts") or final_attempt),
            "retries": int(summary.get("retries") or 0),
            "ground_time_s": None if ground_time is None else round(ground_time, 3),
            "mission_time_s": round(t - first_descent, 3),
            "failure_reason": failure_reason,
            "actions": _segments(labels, t),
            "trajectory": trajectory,
            "estimate": estimate,
            "action_switches": switches,
            "action_switches_per_s": round(switches / ground_s, 4) if ground_s > 0 else 0.0,
            "ground_phase_s": round(ground_s, 3),
            "truth_final": {
                "target_lift_m": round(truth.target_lift_m, 4),
                "target_touching_robot": held,
                "paid_out_m": round(truth.paid_out_m, 4),
                "max_tilt_on_ground_deg": round(math.degrees(max_tilt_ground), 2),
            },
            "robot_events": robot_events,
            "drone": summary,
            "link": {
                "channel": channel.stats,
                "robot_endpoint": robot_link.stats,
                "drone_endpoint": drone_link.stats,
            },
            "perception": dict(world.detector.counts),
            "episode": {
                "target": asdict(spec.target),
                "landings": [asdict(p) for p in spec.landings],
                "wind_mean_mps": spec.wind.mean_speed_mps,
                "sea_state": spec.params.deck.sea_state,
            },
            "sim_time_s": round(t, 3),
            "wall_time_s": round(time.perf_counter() - wall0, 3),
        }
        if log is not None:
            log.mark_event(t, "mission_end", success=success, claimed_success=claimed)
        return MissionResult(report=report, world=world)
    finally:
        if log is not None:
            log.close()
