"""The mission report: a typed `MissionReport` whose `to_dict()` is report.json.

Keys, their order and their rounding are a contract (docs/mission.md, campaigns, plots, the
fingerprints): `to_dict()` lists the fields in declaration order, so do not reorder them.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from spibot.drone.mission_summary import MissionSummary
from spibot.experiments.mission.judge import Verdict
from spibot.experiments.mission.recorder import MissionRecorder, action_segments
from spibot.experiments.mission.rig import MissionRig
from spibot.world.scenarios import EpisodeSpec


@dataclass(frozen=True)
class FinalTruth:
    """Ground truth at the end of the judge's hold (and the worst tilt on the ground)."""

    target_lift_m: float
    target_touching_robot: bool  # the judge's "held": touched during the hold, lifted throughout
    paid_out_m: float
    max_tilt_on_ground_deg: float


@dataclass(frozen=True)
class MissionReport:
    """One mission's outcome, timeline and diagnostics (see docs/mission.md for each key)."""

    scenario: str
    seed: int
    planner: str
    success: bool  # ground truth (judge.py)
    claimed_success: bool  # what the drone believes
    attempts: int
    retries: int
    ground_time_s: float | None  # StartMission -> GraspConfirmed of the successful attempt
    mission_time_s: float  # from the first descent to the end
    failure_reason: str | None
    actions: list[dict]  # {"action", "t_start", "t_end", "attempt"} segments
    trajectory: list[list[float]]  # [t, x, y, yaw] of the robot in the target frame (truth)
    estimate: list[list[float]]  # [t, distance_m, heading_error_rad] the robot believed
    action_switches: int
    action_switches_per_s: float
    ground_phase_s: float
    truth_final: FinalTruth
    robot_events: list[dict]
    drone: dict
    link: dict
    perception: dict
    episode: dict
    sim_time_s: float
    wall_time_s: float
    flight: dict | None = None  # `flight: mavlink` only (docs/autopilot.md); absent otherwise
    # Faults either program found: {"t", "device", "kind", "by"}, in time order (docs/faults.md)
    faults_detected: list[dict] = field(default_factory=list)
    faults_injected: list[dict] | None = None  # the fault plan as armed; absent without one
    safety: dict | None = None  # ground-truth safety rules (experiments.mission.safety)

    def to_dict(self) -> dict:
        """The report.json dict (keys in field order; `flight` and `faults_injected` only
        when there is one)."""
        report = asdict(self)
        for key in ("flight", "faults_injected"):
            if report[key] is None:
                del report[key]
        return report


def _episode(spec: EpisodeSpec) -> dict:
    return {
        "target": asdict(spec.target),
        "landings": [asdict(p) for p in spec.landings],
        "wind_mean_mps": spec.wind.mean_speed_mps,
        "sea_state": spec.params.deck.sea_state,
    }


def _final_truth(verdict: Verdict, recorder: MissionRecorder) -> FinalTruth:
    truth = verdict.final_truth
    return FinalTruth(
        target_lift_m=round(truth.target_lift_m, 4),
        target_touching_robot=verdict.held,
        paid_out_m=round(truth.paid_out_m, 4),
        max_tilt_on_ground_deg=round(math.degrees(recorder.max_tilt_on_ground_rad), 2),
    )


def faults_detected(rig: MissionRig) -> list[dict]:
    """Both programs' detected faults, merged in time order (`by`: robot or drone)."""
    found = [r.to_dict() | {"by": "robot"} for r in rig.robot.fault_watch.detected]
    found += [r.to_dict() | {"by": "drone"} for r in rig.drone.fault_watch.detected]
    return sorted(found, key=lambda r: (r["t"], r["by"], r["device"]))


def build_report(
    *,
    spec: EpisodeSpec,
    planner: str,
    rig: MissionRig,
    recorder: MissionRecorder,
    verdict: Verdict,
    drone: MissionSummary,
    t_end: float,
    wall_time_s: float,
    safety: dict | None = None,
) -> MissionReport:
    """Everything the mission recorded and the judge decided, rounded for report.json."""
    world = rig.world
    ground_time = recorder.ground_time_s(rig.robot.attempt) if verdict.success else None
    first_descent = drone.first_descent_start_t or 0.0
    ground_s = recorder.ground_ticks * world.model.opt.timestep * world.n_substeps
    switches = recorder.action_switches
    return MissionReport(
        scenario=spec.scenario,
        seed=spec.seed,
        planner=planner,
        success=verdict.success,
        claimed_success=bool(rig.drone.claimed_success),
        attempts=int(drone.attempts or rig.robot.attempt),
        retries=int(drone.retries or 0),
        ground_time_s=None if ground_time is None else round(ground_time, 3),
        mission_time_s=round(t_end - first_descent, 3),
        failure_reason=verdict.failure_reason,
        actions=action_segments(recorder.labels, t_end),
        trajectory=recorder.trajectory,
        estimate=recorder.estimate,
        action_switches=switches,
        action_switches_per_s=round(switches / ground_s, 4) if ground_s > 0 else 0.0,
        ground_phase_s=round(ground_s, 3),
        truth_final=_final_truth(verdict, recorder),
        robot_events=recorder.robot_events,
        drone=drone.to_dict(),
        link=rig.link_stats(drone),
        perception=rig.perception.block() if rig.perception else dict(world.detector.counts),
        episode=_episode(spec),
        sim_time_s=round(t_end, 3),
        wall_time_s=wall_time_s,
        flight=rig.flight_stats(),
        faults_detected=faults_detected(rig),
        faults_injected=None if rig.faults is None else rig.faults.injected(),
        safety=safety,
    )
