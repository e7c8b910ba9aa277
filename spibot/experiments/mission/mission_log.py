"""The simulated mission's MCAP log (`spibot mission --out`), live view, both or neither.

The robot's topics and the link frames (`/link/frames` with every verdict, `/link/robot`,
`/link/drone`) are written by the same helpers as on the real robot (spibot.robot.tick_log,
spibot.logs.link_topics); the simulation adds `/truth` (ground truth), `/robot/estimator`
(the estimator's full status), `/drone/state` and `/drone/tether` at the trajectory rate, the
view topics of `sim_topics` (`/sim/state`, `/tf`, `/scene`, `/scene/terrain`) and `/log`
lines for the STATUSTEXT each side sent (`status_texts`). Times are Unix ns from
`MissionLogParams.epoch` (default: the run's wall-clock start); the file's `spibot.log`
metadata records the epoch, scenario, seed, planner and the mission config (JSON) a replay
rebuilds the world from. Without a path or a live server every method only drains the
link frames, so a logged and an unlogged mission take the same path.
"""

from __future__ import annotations

import copy
import time
from dataclasses import asdict
from pathlib import Path

from spibot.core.estimation.link_watch import LinkLossEvent
from spibot.experiments.mission.config import MissionConfig
from spibot.experiments.mission.rig import MissionRig, RigTick
from spibot.experiments.mission.sim_topics import SimTopics
from spibot.experiments.mission.status_texts import StatusTexts
from spibot.logs.json_schema import dataclass_schema, integer, number, obj, schema_for, string
from spibot.logs.link_topics import declare_link_topics, log_link_frames
from spibot.logs.live_server import LiveServer
from spibot.logs.log_clock import LogClock
from spibot.logs.log_topic import LOG_TOPIC, text_log
from spibot.logs.mcap_log import McapLog
from spibot.robot.tick_log import declare_robot_topics, log_robot_sent, log_tick
from spibot.sim.world import Truth
from spibot.world.scenarios import EpisodeSpec

DRONE_STATE_SCHEMA = obj({"phase": string(), "attempt": integer()})
TETHER_SCHEMA = obj(
    {
        "t": number(),
        "tension_n": number("wire tension (tendon limit force), N"),
        "paid_out_m": number("line paid out by the winch, m"),
        "phase": string("the drone's mission phase"),
    }
)


def log_clock_for(config: MissionConfig) -> LogClock:
    """The log's clock: the configured epoch, else now (the run's wall-clock start)."""
    epoch = config.log.epoch
    return LogClock.from_datetime(epoch) if epoch is not None else LogClock.from_unix_s(time.time())


class MissionLog:
    """Writes one mission to `path` and/or a live server (neither: logs nothing)."""

    def __init__(
        self,
        path: Path | None,
        rig: MissionRig,
        spec: EpisodeSpec,
        planner: str,
        config: MissionConfig,
        live: LiveServer | None = None,
    ) -> None:
        self._log: McapLog | None = None
        self._robot_losses_logged = 0
        if path is None and live is None:
            return
        self.clock = log_clock_for(config)
        metadata = {
            "scenario": spec.scenario,
            "seed": str(spec.seed),
            "planner": planner,
            "config": config.model_dump_json(),
        }
        self._log = McapLog(path, clock=self.clock, live=live, metadata=metadata)
        self._live = live
        self._sim = SimTopics(rig.world.model, rig.world.data, config.log)
        self._texts = StatusTexts()
        self._declare(self._log, rig)

    def _declare(self, log: McapLog, rig: MissionRig) -> None:
        """Every topic with its schema before the first message (a live client that joins
        later then sees them all at once)."""
        log.declare_events()
        declare_robot_topics(log)
        for name, _ in rig.links():
            declare_link_topics(log, name)
        self._sim.declare(log)
        log.add_topic("/truth", dataclass_schema(Truth), "spibot.Truth")
        # Derived from a copy's first status: the mission's own estimator is never touched.
        status = copy.deepcopy(rig.robot.estimator).status(0.0)
        log.add_topic("/robot/estimator", schema_for(status), "spibot.EstimatorStatus")
        log.add_topic("/drone/state", DRONE_STATE_SCHEMA, "spibot.DroneState")
        log.add_topic("/drone/tether", TETHER_SCHEMA, "spibot.Tether")

    def mission_start(self, spec: EpisodeSpec, planner: str) -> None:
        if self._log is not None:
            self._sim.start(self._log)
            self._log.mark_event(
                0.0, "mission_start", scenario=spec.scenario, seed=spec.seed, planner=planner
            )

    def sim_diverged(self, t: float, detail: str) -> None:
        if self._log is not None:
            self._log.mark_event(t, "sim_diverged", detail=detail)

    @property
    def mcap(self) -> McapLog | None:
        """The open MCAP log (None when the mission logs nothing)."""
        return self._log

    def tick(self, rig: MissionRig, tick: RigTick, truth: Truth | None) -> None:
        """One control tick; `truth` is given on the ticks the recorder sampled."""
        frames = [(name, endpoint.drain_frames()) for name, endpoint in rig.links()]
        drone_link_events = rig.drone.drain_link_events()  # drained with or without a log
        log = self._log
        if log is None:
            return
        log_robot_sent(log, tick.record, rig.robot.attempt)
        self._link_loss_events(log, tick.t, rig, drone_link_events)
        if truth is not None:
            self._sampled(log, rig, tick, truth)
        log_tick(log, tick.record, target_known=rig.robot.estimator.tracker.target is not None)
        for name, link_frames in frames:
            log_link_frames(log, name, link_frames)
            for t, severity, text in self._texts.of(link_frames):
                log.write_message(LOG_TOPIC, t, text_log(self.clock, t, name, severity, text))
        self._sim.tick(log, tick.t)
        if self._live is not None:
            self._live.broadcast_time(self.clock.stamp_ns(tick.t))

    def _link_loss_events(
        self, log: McapLog, t: float, rig: MissionRig, drone_events: list[LinkLossEvent]
    ) -> None:
        """Both programs' link failsafes as events: the drone's as they start and end, the
        robot's as each loss appears in its list (its STATUSTEXT on return goes to /log)."""
        for event in drone_events:
            kind = "drone_link_lost" if event.t_restored is None else "drone_link_restored"
            log.mark_event(t, kind, **event.to_dict())
        # By the watch's running count, not the list's length: the list keeps only the newest.
        total = rig.robot.link_watch.losses
        kept = rig.robot.link_losses
        for event in kept[len(kept) - min(total - self._robot_losses_logged, len(kept)) :]:
            log.mark_event(t, "robot_link_lost", **event.to_dict())
        self._robot_losses_logged = total

    def _sampled(self, log: McapLog, rig: MissionRig, tick: RigTick, truth: Truth) -> None:
        """The topics at the trajectory rate."""
        log.write("/truth", tick.t, asdict(truth))
        # estimator.status() is a pure read: a logged mission takes the unlogged one's path.
        log.write("/robot/estimator", tick.t, rig.robot.estimator.status(tick.t))
        phase = str(tick.drone_phase)
        log.write("/drone/state", tick.t, {"phase": phase, "attempt": rig.drone.attempt})
        log.write(
            "/drone/tether",
            tick.t,
            {
                "t": tick.t,
                "tension_n": truth.tether_tension_n,
                "paid_out_m": truth.paid_out_m,
                "phase": phase,
            },
        )

    def mission_end(self, t: float, success: bool, claimed_success: bool) -> None:
        if self._log is not None:
            self._log.mark_event(t, "mission_end", success=success, claimed_success=claimed_success)

    def close(self) -> None:
        if self._log is not None:
            self._log.close()
