"""report.json of a SITL run: the `spibot mission` report, rebuilt from what three processes left.

The keys and their meaning are those of `spibot.experiments.mission.report.MissionReport`
(docs/mission.md), filled from:

- the world's `world.json`: ground truth (the judge's hold: held, lifted, reeled in; the final
  truth; the trajectory in the target's frame at the trajectory rate), the radio channel's
  counters, the vehicle emulator's, the device counters and the timing;
- the robot's MCAP log (`/robot/tick`, `/events`, `/link/frames`), read back with
  `spibot.logs.mcap_log.read_log` (it survives a kill): the action timeline, the estimate, the
  action switches, the ground time, the messages it sent, with the truth samples the worst tilt
  on the ground, and the link-loss failsafes it ran (`link.robot_failsafes` when the robot
  left no summary: killed; `link.robot_failsafes_source` says which);
- the drone's MCAP log (`/link/drone`): every TargetPose it sent the robot, scored against the
  world's ground truth at the pose's capture time (`perception_truth`: the world keeps it for
  every camera frame it renders) into `perception.position_error_m` / `yaw_error_rad` (median,
  p90) and `latency_s` (capture to sending), as `spibot mission` scores its detections;
- each program's `*.summary.json` (written when it stops cleanly): the drone's mission summary
  (outcome, attempts, retries, link losses), both link endpoints' counters and failsafe events,
  the detector's counts, the autopilot interface's report.

Success is the judge's ground-truth rule, the failure reason its rule too (the drone's outcome
first). Then `sitl` (mode, speed, target source, how the run ended, the clock's connects and
disconnects), `processes` ({name, pid, exit_code, command, ...} for world, robot, drone) and
`devices` (bytes and packets per emulated device: the world's side of each pty, socket and
UDP port, and the robot program's own view of its emulated I2C buses and HC-SR04s).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from spibot.core.angles import wrap_angle
from spibot.drone.perception.target_geometry import fold_half_turn
from spibot.experiments.mission.judge import SuccessJudge
from spibot.experiments.mission.link_report import side_counters
from spibot.experiments.mission.perception import _stats
from spibot.experiments.mission.recorder import action_segments, timeline_label
from spibot.experiments.mission.report import FinalTruth, MissionReport, _episode
from spibot.link.tunnel_pose import decode_target_pose
from spibot.logs.mcap_log import read_log
from spibot.world.scenarios import EpisodeSpec

GROUND = "ground"


@dataclass
class RobotTimeline:
    """The robot's side of the report, from its log."""

    labels: list[tuple[float, str, int]] = field(default_factory=list)
    estimate: list[list[float]] = field(default_factory=list)
    ground_times: list[float] = field(default_factory=list)
    events: list[dict] = field(default_factory=list)
    start_times: dict[int, float] = field(default_factory=dict)
    grasp_times: dict[int, float] = field(default_factory=dict)
    switches: int = 0
    attempt: int = 0
    ticks: int = 0
    failsafes: list[dict] = field(default_factory=list)  # the link-loss failsafes, from the log


@dataclass
class FailsafeTrack:
    """The robot's link-loss events rebuilt from its log (the summary's `link_losses` keys).

    A loss starts at the first tick with `link_failsafe` set; `t_last_heard` is the last frame
    the robot accepted before it, `t_restored` the first accepted after it (as the runtime's
    `LinkWatch` has them). `response` is not logged and stays None."""

    events: list[dict] = field(default_factory=list)
    last_heard: float | None = None
    _open: dict | None = None

    def on_frame(self, t: float, frame: dict) -> None:
        if frame.get("side") != "robot" or frame.get("dir") != "rx" or not frame.get("accepted"):
            return
        self.last_heard = t
        if self._open is not None and self._open["t_restored"] is None and t > self._open["t_lost"]:
            self._open["t_restored"] = round(t, 3)
            if self._open["t_last_heard"] is not None:
                self._open["silence_s"] = round(t - self._open["t_last_heard"], 3)

    def on_tick(self, t: float, tick: dict) -> None:
        lost, state = bool(tick.get("link_failsafe")), f"{tick['mode']}/{tick['action']}"
        if lost and self._open is None:
            heard = None if self.last_heard is None else round(self.last_heard, 3)
            self._open = {"t_last_heard": heard, "t_lost": round(t, 3), "t_restored": None,
                          "silence_s": None, "state_lost": state, "state_restored": None,
                          "response": None}  # fmt: skip
            self.events.append(self._open)
        elif not lost and self._open is not None:
            self._open["state_restored"] = state
            self._open = None


def read_robot_log(path: Path | None, rate_hz: float) -> RobotTimeline:
    """Replay /robot/tick and the robot_sent events into the report's robot fields."""
    timeline = RobotTimeline()
    if path is None or not path.exists():
        return timeline
    last_mode, last_action, next_sample = "", None, 0.0
    failsafes = FailsafeTrack()
    timeline.failsafes = failsafes.events
    for topic, t, payload in read_log(path, ["/robot/tick", "/events", "/link/frames"]):
        if topic == "/link/frames":
            failsafes.on_frame(t, payload)
            continue
        if topic == "/events":
            if payload.get("kind") == "robot_sent":
                name, attempt = payload.get("message"), payload.get("attempt", timeline.attempt)
                timeline.events.append({"t": t, "sent": name, "attempt": attempt})
                if name == "GraspConfirmed":
                    timeline.grasp_times[attempt] = t
            continue
        mode, action, state = payload["mode"], payload["action"], payload["state"]
        failsafes.on_tick(t, payload)
        if mode == GROUND and last_mode != GROUND:
            timeline.attempt += 1
            timeline.start_times.setdefault(timeline.attempt, t)
        timeline.ticks += 1
        timeline.labels.append((t, timeline_label(mode, action), timeline.attempt))
        if mode == GROUND:
            timeline.ground_times.append(t)
            if last_action is not None and action != last_action:
                timeline.switches += 1
            last_action = action
        else:
            last_action = None
        last_mode = mode
        if t + 1e-9 >= next_sample:
            next_sample += 1.0 / rate_hz
            if state.get("mission_started") and "distance_m" in state:
                timeline.estimate.append(
                    [round(t, 3), round(state["distance_m"], 4),
                     round(state["heading_error_rad"], 4)]
                )  # fmt: skip
    return timeline


def newest(folder: Path, pattern: str) -> Path | None:
    found = sorted(folder.glob(pattern), key=lambda p: p.stat().st_mtime)
    return found[-1] if found else None


def load_json(path: Path | None) -> dict[str, Any] | None:
    if path is None or not path.exists():
        return None
    try:
        return dict(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError):
        return None


def _max_ground_tilt_deg(truth: list[list[float]], ground_times: list[float]) -> float:
    """The worst truth tilt sampled while the robot's log says it was on the ground."""
    ground = {round(t, 2) for t in ground_times}
    tilts = [row[4] for row in truth if round(row[0], 2) in ground]
    return round(math.degrees(max(tilts, default=0.0)), 2)


def _link_block(
    world: dict, robot: dict | None, drone: dict | None, timeline: RobotTimeline
) -> dict[str, Any]:
    robot_stats = (robot or {}).get("link_endpoint", {})
    drone_stats = (drone or {}).get("link_endpoint", {})
    block: dict[str, Any] = {
        "channel": world.get("channel", {}),
        "robot_endpoint": robot_stats,
        "drone_endpoint": drone_stats,
        "robot": side_counters(robot_stats),
        "drone": side_counters(drone_stats),
    }
    if robot is not None:
        block["robot_failsafes"] = robot.get("link_losses", [])
        block["robot_failsafes_source"] = "robot summary"
    else:  # killed: no summary, but the log holds every tick up to the kill
        block["robot_failsafes"] = timeline.failsafes
        block["robot_failsafes_source"] = "robot log (no summary: the robot did not stop cleanly)"
    mission = (drone or {}).get("mission") or {}
    block["drone_failsafes"] = mission.get("link_losses", [])
    return block


@dataclass
class SitlInputs:
    """Everything a SITL report is made of (the orchestrator gathers it)."""

    spec: EpisodeSpec
    planner: str
    world: dict[str, Any]
    robot_summary: dict[str, Any] | None
    drone_summary: dict[str, Any] | None
    robot_log: Path | None
    drone_log: Path | None
    processes: list[dict[str, Any]]
    sitl: dict[str, Any]
    success_lift_m: float
    trajectory_rate_hz: float
    wall_time_s: float


def mission_report(x: SitlInputs) -> MissionReport:
    """The MissionReport fields (docs/mission.md) from the world, the logs and the summaries."""
    w, drone = x.world, x.drone_summary or {}
    mission = drone.get("mission") or {}
    verdict = w["verdict"]
    diverged = w.get("diverged")
    held, lifted, reeled_in = verdict["held"], verdict["lifted"], verdict["reeled_in"]
    success = bool(held and lifted and reeled_in) and diverged is None
    outcome = mission.get("outcome") or drone.get("outcome")
    reason = None if success else SuccessJudge._failure_reason(held, lifted, outcome, diverged)
    robot = read_robot_log(x.robot_log, x.trajectory_rate_hz)
    t_end = float(w["t_end"])
    attempt = robot.attempt
    ground_time = None
    if success and attempt in robot.grasp_times and attempt in robot.start_times:
        ground_time = round(robot.grasp_times[attempt] - robot.start_times[attempt], 3)
    ground_s = round(len(robot.ground_times) * 0.02, 3)
    truth = w["truth_final"]
    return MissionReport(
        scenario=x.spec.scenario,
        seed=x.spec.seed,
        planner=x.planner,
        success=success,
        claimed_success=bool(drone.get("claimed_success", False)),
        attempts=int(mission.get("attempts") or attempt),
        retries=int(mission.get("retries") or 0),
        ground_time_s=ground_time,
        mission_time_s=round(t_end - (mission.get("first_descent_start_t") or 0.0), 3),
        failure_reason=reason,
        actions=action_segments(robot.labels, t_end),
        trajectory=[row[:4] for row in w["truth"]],
        estimate=robot.estimate,
        action_switches=robot.switches,
        action_switches_per_s=round(robot.switches / ground_s, 4) if ground_s > 0 else 0.0,
        ground_phase_s=ground_s,
        truth_final=FinalTruth(
            target_lift_m=round(truth["target_lift_m"], 4),
            target_touching_robot=held,
            paid_out_m=round(truth["paid_out_m"], 4),
            max_tilt_on_ground_deg=_max_ground_tilt_deg(w["truth"], robot.ground_times),
        ),
        robot_events=[e for e in robot.events if e["sent"] != "RobotStatus"],
        drone=mission,
        link=_link_block(w, x.robot_summary, x.drone_summary, robot),
        perception={
            **drone.get("perception", {}),
            "mode": "camera",
            **_camera(drone),
            **perception_errors(w.get("perception_truth"), x.drone_log),
        },
        episode=_episode(x.spec),
        sim_time_s=round(t_end, 3),
        wall_time_s=round(x.wall_time_s, 3),
        flight={"interface": "mavlink", **(drone.get("flight") or {}), "vehicle": w["vehicle"]},
    )


def sent_poses(path: Path | None) -> list[tuple[float, Any]]:
    """(t sent, TargetPose) of every pose the drone program sent, from its log's /link/drone."""
    if path is None or not path.exists():
        return []
    parser = mavlink2.MAVLink(None)  # no key: the log's frames are read, not verified
    poses = []
    for _, t, frame in read_log(path, ["/link/drone"]):
        if frame.get("direction") != "tx" or frame.get("msg_type") != "TUNNEL":
            continue
        try:
            pose = decode_target_pose(parser.decode(bytearray.fromhex(frame["hex"])))
        except Exception:  # noqa: BLE001 - a frame that does not decode is not a pose
            continue
        if pose is not None:
            poses.append((t, pose))
    return poses


def perception_errors(truth: dict[str, Any] | None, drone_log: Path | None) -> dict[str, Any]:
    """The sent poses against the world's truth at their capture times (`spibot mission`'s
    `evaluated`, `position_error_m`, `yaw_error_rad`, `latency_s`; module docstring)."""
    if truth is None:
        return {"errors_absent": "the world kept no ground truth of its camera frames"}
    if drone_log is None or not drone_log.exists():
        return {"errors_absent": "the drone program left no log"}
    symmetric = bool(truth.get("symmetric", True))
    at = {round(row[0], 4): row[1:] for row in truth.get("frames", [])}
    position, yaw, latency, unmatched = [], [], [], 0
    for t_sent, pose in sent_poses(drone_log):
        rel = at.get(round(pose.t_capture, 4))
        if rel is None:
            unmatched += 1
            continue
        position.append(math.hypot(pose.x_m - rel[0], pose.y_m - rel[1]))
        dyaw = wrap_angle(pose.yaw_rad - rel[2])
        yaw.append(abs(fold_half_turn(dyaw) if symmetric else dyaw))
        latency.append(t_sent - pose.t_capture)
    return {
        "evaluated": len(position),
        "evaluated_on": "the TargetPoses the drone program sent the robot",
        "unmatched": unmatched,
        "position_error_m": _stats(position),
        "yaw_error_rad": _stats(yaw),
        "latency_s": {"median": _stats(latency)["median"]},
    }


def _camera(drone: dict[str, Any]) -> dict[str, Any]:
    counts = drone.get("perception", {})
    frames = counts.get("frames", 0)
    detections = counts.get("detections", 0)
    return {
        "frames": frames,
        "detections": detections,
        "detection_rate": round(detections / frames, 4) if frames else None,
        "camera": drone.get("camera", {}),
    }


def device_block(world: dict[str, Any], robot_summary: dict[str, Any] | None) -> dict[str, Any]:
    """Per-device counters: the world's side, then the robot program's emulated buses."""
    devices = dict(world.get("devices", {}))
    for name, counters in ((robot_summary or {}).get("emulated_devices") or {}).items():
        devices[name] = counters
    return devices


def build_report(x: SitlInputs) -> dict[str, Any]:
    """report.json: the mission keys, then `sitl`, `processes`, `devices`."""
    report = mission_report(x).to_dict()
    for event in report["link"].get("drone_failsafes", []):
        x.sitl.setdefault("what_happened", []).append(
            f"drone link-loss failsafe: last heard t = {event['t_last_heard']} s, lost at "
            f"{event['t_lost']} s in {event['state_lost']}, response {event['response']}"
        )
    x.sitl.setdefault("what_happened", []).append(
        f"drone mission: {report['drone'].get('outcome')}; judge: "
        f"{'success' if report['success'] else report['failure_reason']}"
    )
    report["sitl"] = x.sitl
    report["processes"] = x.processes
    report["devices"] = device_block(x.world, x.robot_summary)
    return report
