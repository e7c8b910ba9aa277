"""The simulated mission's MCAP log (`spibot mission --out`), or none at all.

The robot's topics and the link frames (`/link/frames` with every verdict, `/link/robot`,
`/link/drone`) are written by the same helpers as on the real robot (spibot.robot.tick_log,
spibot.logs.link_topics); the simulation adds, at the trajectory
rate, `/truth` (ground truth), `/robot/estimator` (the estimator's full status) and
`/drone/state`. Without a path every method only drains the link frames.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from spibot.experiments.mission.rig import MissionRig, RigTick
from spibot.logs.link_topics import log_link_frames
from spibot.logs.mcap_log import McapLog
from spibot.robot.tick_log import log_robot_sent, log_tick
from spibot.sim.world import Truth
from spibot.world.scenarios import EpisodeSpec


class MissionLog:
    """Writes one mission to `path` (None: logs nothing)."""

    def __init__(self, path: Path | None) -> None:
        self._log = McapLog(path) if path is not None else None

    def mission_start(self, spec: EpisodeSpec, planner: str) -> None:
        if self._log is not None:
            self._log.mark_event(
                0.0, "mission_start", scenario=spec.scenario, seed=spec.seed, planner=planner
            )

    def sim_diverged(self, t: float, detail: str) -> None:
        if self._log is not None:
            self._log.mark_event(t, "sim_diverged", detail=detail)

    def tick(self, rig: MissionRig, tick: RigTick, truth: Truth | None) -> None:
        """One control tick; `truth` is given on the ticks the recorder sampled."""
        frames = [(name, endpoint.drain_frames()) for name, endpoint in rig.links()]
        log = self._log
        if log is None:
            return
        log_robot_sent(log, tick.record, rig.robot.attempt)
        if truth is not None:
            # estimator.status() is a pure read: a logged mission takes the unlogged one's path.
            log.write("/truth", tick.t, asdict(truth))
            log.write("/robot/estimator", tick.t, rig.robot.estimator.status(tick.t))
            log.write(
                "/drone/state",
                tick.t,
                {"phase": str(tick.drone_phase), "attempt": rig.drone.attempt},
            )
        log_tick(log, tick.record)
        for name, link_frames in frames:
            log_link_frames(log, name, link_frames)

    def mission_end(self, t: float, success: bool, claimed_success: bool) -> None:
        if self._log is not None:
            self._log.mark_event(t, "mission_end", success=success, claimed_success=claimed_success)

    def close(self) -> None:
        if self._log is not None:
            self._log.close()
