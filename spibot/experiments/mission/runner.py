"""`run_mission`: build the rig, run the loop until the drone is done, judge, report."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from spibot.experiments.mission.config import MissionConfig
from spibot.experiments.mission.hooks import MissionHooks
from spibot.experiments.mission.judge import SuccessJudge
from spibot.experiments.mission.live_view import LiveOptions, LiveView
from spibot.experiments.mission.mission_log import MissionLog
from spibot.experiments.mission.recorder import MissionRecorder
from spibot.experiments.mission.report import MissionReport, build_report
from spibot.experiments.mission.rig import MissionRig, build_rig
from spibot.experiments.mission.safety import SafetyMonitor
from spibot.link.intruder import IntruderFrame
from spibot.link.keys import LinkKey
from spibot.logs.mcap_log import McapLog
from spibot.robot.runtime import TickRecord
from spibot.sim.world import SimulationDiverged, SimWorld
from spibot.world.scenarios import EpisodeSpec, sample_episode


@dataclass
class MissionResult:
    """The report dict (report.json), the world at the end, and the typed report beside it."""

    report: dict
    world: SimWorld | None = None
    mission_report: MissionReport | None = None


def _fly(
    rig: MissionRig,
    recorder: MissionRecorder,
    log: MissionLog,
    hooks: MissionHooks,
    max_sim_time_s: float,
    view: LiveView | None = None,
    safety: SafetyMonitor | None = None,
) -> tuple[float, str | None]:
    """Tick the rig until the drone is done or time is up: (end time, divergence or None)."""
    t = 0.0
    while t < max_sim_time_s:
        try:
            tick = rig.advance()
        except SimulationDiverged as error:
            log.sim_diverged(t, str(error))
            return t, str(error)
        t = tick.t
        label = recorder.on_tick(t, tick.record, rig.robot.attempt)
        truth = recorder.sample(t, tick.record, rig.world)
        log.tick(rig, tick, truth)
        hooks.after_tick(t, label, rig.world, tick.record)
        if safety is not None:
            safety.after_tick(t, rig.world)  # reads the truth only
        if view is not None:
            view.after_tick(t)  # pacing and the viewer: reads and sleeps only
        if rig.drone.done:
            break
    return t, None


def _open_outputs(
    log_path: Path | None,
    live: LiveOptions | None,
    rig: MissionRig,
    spec: EpisodeSpec,
    planner: str,
    cfg: MissionConfig,
) -> tuple[MissionLog, LiveView | None]:
    """The mission's log and live view, open and serving (both closed again if one fails)."""
    view = LiveView.open(live, rig.world) if live is not None and live.active else None
    log: MissionLog | None = None
    try:
        log = MissionLog(log_path, rig, spec, planner, cfg, view.server if view else None)
        if view is not None:
            view.start()  # after the log declared its topics: clients see them all at once
    except BaseException:
        if log is not None:
            log.close()
        if view is not None:
            view.close()
        raise
    return log, view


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
    on_step: Callable[[SimWorld, TickRecord], None] | None = None,
    key: LinkKey | None = None,
    intruder: Iterable[IntruderFrame] | None = None,
    live: LiveOptions | None = None,
    on_log: Callable[[McapLog], None] | None = None,
) -> MissionResult:
    """Run one mission; returns the report dict (see docs/mission.md for its keys).

    `key`: the link's signing key (`spibot.link.keys.load_key`; default: one made for the run
    from the seed); `intruder`: frames a third radio injects (`spibot.link.intruder`);
    `live`: a Foxglove WebSocket and/or MuJoCo's viewer while it runs, paced to real time
    (`LiveOptions`; LiveViewError if it cannot open); `on_log`: called once with the open
    MCAP log (e.g. the video writes the drone camera's frames into it). Neither the log nor
    the live view changes the mission: same seed, same report.
    """
    cfg = config or MissionConfig()
    spec = spec or sample_episode(scenario, seed)
    wall0 = time.perf_counter()
    rig = build_rig(spec, cfg, planner, key=key, intruder=intruder)
    recorder = MissionRecorder(cfg.trajectory_rate_hz)
    hooks = MissionHooks(on_tick, frame_callback, frame_period_s, on_step)
    judge = SuccessJudge(cfg.success_lift_m, cfg.success_hold_s, cfg.reeled_in_m)
    log, view = _open_outputs(log_path, live, rig, spec, planner, cfg)
    if on_log is not None and log.mcap is not None:
        on_log(log.mcap)
    try:
        log.mission_start(spec, planner)
        safety = SafetyMonitor(rig.world.winch.stall_tension_n)
        t_end, diverged = _fly(rig, recorder, log, hooks, cfg.max_sim_time_s, view, safety)
        rig.close()  # the mission's link is over: save the signing state now
        summary = rig.drone.summary()  # nothing changes it while the judge watches
        verdict = judge.judge(rig.world, summary.outcome, diverged)
        report = build_report(
            spec=spec,
            planner=planner,
            rig=rig,
            recorder=recorder,
            verdict=verdict,
            drone=summary,
            t_end=t_end,
            wall_time_s=round(time.perf_counter() - wall0, 3),
            safety=safety.verdict(
                verdict.success,
                bool(rig.drone.claimed_success),
                rig.drone.done or diverged is not None,
            ),
        )
        log.mission_end(t_end, verdict.success, report.claimed_success)
        return MissionResult(report=report.to_dict(), world=rig.world, mission_report=report)
    finally:
        rig.close()  # again if the loop raised (a no-op when nothing changed since)
        log.close()
        if view is not None:
            view.close()
