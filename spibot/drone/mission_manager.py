"""Drone-side mission manager: lower the robot, start it, follow it, lift it, verify the catch.

A fixed-rate state machine: the caller passes the time `t` to `step(t)` at 20-50 Hz; there are
no threads, sleeps or wall clock. It only talks to the device protocols of `spibot.devices`
(Winch, DroneFlight, TargetDetector) and to the robot through mission-level messages over a
`RobotLink`, so the same code runs against the simulation and on a companion computer.

Phases (`MissionManager._phase_handlers` maps each to its method; docs/parameters.md has the
diagram and the reasons):
GOTO_DROP -> CALIB_LOWER -> CALIBRATE -> LOWER -> PAY_SLACK -> GROUND
(settled over a point = StationHold; in GROUND the drone hovers half-way to the target)
GROUND --GraspConfirmed--> LIFT --verified--> STOW -> SUCCEEDED
GROUND --RetryRequest / link given up / ground timeout--> RETRACT [-> LINK_WAIT] -> REPOSITION
-> LOWER
LIFT --load says robot alone--> RETRACT ...;  STOW --target dropped--> RETRACT ...
LIFT / STOW --RetryRequest target_dropped (the robot's ultrasonics)--> RETRACT ...
STOW: at the stop, success only after `stow_confirm_s` without the robot reporting a drop;
with a winch slip suspected (a touchdown far short of the hover height) "at the stop" means
seated in the cradle by the load (`StowSeat`), not the encoder's stowed length
any --attempts or time used up / fault--> ABORT_STOW -> FAILED

Commands are scoped: StartMission / AbortMission carry (mission_id, attempt); a RetryRequest or
GraspConfirmed of another mission or attempt is ignored and counted (`ignored_commands`).

Link loss (nothing heard from the robot for `link_timeout_s`, `LinkWatch`): while the robot is
being lowered, paying slack or on the ground, the drone holds: station (the autopilot holds the
last goto) and line (no reeling in; paying out only if the wire comes taut, which would drag
the robot). A lift, stow or retract under way goes on: the load, not the link, tells what hangs
on the wire. Silent for `link_attempt_giveup_s`: the attempt is given up (RETRACT, then the
usual rule: LINK_WAIT until the link returns -> next attempt, or LINK_LOST). When the robot is
heard again the drone tells it how long it was cut off (STATUSTEXT "link lost X s (phase)", as
the robot does) and sends the command it may have missed again (StartMission in GROUND, the
AbortMission of an attempt given up). Every loss is a `LinkLossEvent` in `summary()`;
`drain_link_events()` hands each one to the mission log twice, as it starts and as it ends.

Flight control: a flight that reports `status()` (`spibot.devices.SupervisedFlight`, the
MAVLink autopilot interface) may say the autopilot does not follow us (an operator's mode
change, a disarm, a silent autopilot). The winch then holds; after `flight_control_giveup_s`
the mission is given up (AbortMission, ABORT_STOW reels the robot in, FLIGHT_CONTROL_LOST).

Faults (`DroneFaultWatch`, docs/faults.md): a winch that does not move when told to, a wire
that snapped or pulls near the winch's stall tension end the mission where it is (line
stopped, AbortMission to the robot: a held case stays held); a winch without readings too
(`winch_timeout_s`); a robot that reports a device fault (RetryRequest device_fault) is reeled
in and the mission given up (ROBOT_FAULT). Perception silence or late poses and a drone off
station are reported; every fault found goes to the robot as STATUSTEXT and into
`faults_detected`.

Helpers: `LoadMonitor` (what the wire carries, calibration and verification weighings),
`LiftOff` (flying over the case, slow take-up, climbing), `StationHold` (settled over a point),
`PhaseTimers` (the dwells of the phase under way), `StowSeat` (the cradle found by the load),
`MissionSummary` (what `summary()` returns).
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Callable
from dataclasses import replace
from typing import Protocol

from spibot.core.dwell import Dwell
from spibot.core.estimation.link_watch import (
    MAX_LINK_LOSS_EVENTS,
    LinkChange,
    LinkLossEvent,
    LinkWatch,
)
from spibot.core.load_state import LoadState
from spibot.core.messages import (
    AbortMission,
    AppMessage,
    GraspConfirmed,
    RetryReason,
    RetryRequest,
    RobotStatus,
    StartMission,
    TargetPose,
)
from spibot.devices import DroneFlight, TargetDetector, Winch, WinchReading
from spibot.drone.fault_watch import DroneFaultWatch
from spibot.drone.lift_off import LiftOff
from spibot.drone.load_monitor import LoadMonitor
from spibot.drone.mission_summary import MissionSummary
from spibot.drone.params import DroneMissionParams
from spibot.drone.phase_timers import PhaseTimers
from spibot.drone.phases import TERMINAL, Outcome, Phase
from spibot.drone.station_hold import StationHold
from spibot.drone.stow_seat import StowSeat
from spibot.link import codec

__all__ = ["MissionManager", "MissionSummary", "Outcome", "Phase", "RobotLink", "TERMINAL"]

log = logging.getLogger(__name__)

TargetWorldEstimate = Callable[[float], tuple[float, float] | None]
"""t -> the target's (x, y) in the world frame as the drone's perception believes, or None."""


# Phases in which a lost link stops the winch and the drone (the robot is near or on the ground
# and would be moved or started without being able to hear the drone).
HOLD_ON_LINK_LOSS = (Phase.LOWER, Phase.PAY_SLACK, Phase.GROUND)
LIFTING = (Phase.LIFT, Phase.STOW)
# Phases in which the robot hangs on the wire, so a load that falls to nothing is a broken wire.
SNAP_WATCH = (Phase.CALIBRATE, Phase.LIFT, Phase.STOW, Phase.RETRACT, Phase.ABORT_STOW)
# The robot needs poses (forward_approaching drives over the case, which its body then hides).
WALKING_ACTIONS = ("aligning", "approaching")
GOAL_SETTLE_S = 5.0  # GROUND: the drone has reached its station point by then
# Link events not yet drained (a start and an end per loss): the newest are kept if nobody
# drains them, so memory stays bounded however the radio flaps.
MAX_UNDRAINED_LINK_EVENTS = 2 * MAX_LINK_LOSS_EVENTS


class RobotLink(Protocol):
    """Mission-level messages to and from the robot (the MAVLink endpoint implements this)."""

    last_peer_heartbeat_t: float | None  # when the robot's last HEARTBEAT arrived

    def send(self, msg: AppMessage, t: float) -> object: ...

    def send_text(self, text: str, t: float) -> None: ...

    def poll(self, t: float) -> list[AppMessage]: ...

    def tick(self, t: float) -> None: ...


class MissionManager:
    """The drone's retrieval mission. Call `step(t)` at a fixed rate until `done`."""

    def __init__(
        self,
        winch: Winch,
        flight: DroneFlight,
        detector: TargetDetector,
        link: RobotLink,
        drop_xy: tuple[float, float],
        params: DroneMissionParams | None = None,
        target_world_xy: TargetWorldEstimate | None = None,
        target_xy_hint: tuple[float, float] | None = None,
        *,
        mission_id: int | None = None,
    ) -> None:
        p = self.p = params or DroneMissionParams()
        # Random per mission run unless given (the simulation passes a seeded one).
        self.mission_id = codec.new_mission_id() if mission_id is None else int(mission_id)
        self.winch = winch
        self.flight = flight
        self.detector = detector
        self.link = link
        self._target_world_xy = target_world_xy
        self._target_xy: tuple[float, float] | None = target_xy_hint
        self._drop_xy = (float(drop_xy[0]), float(drop_xy[1]))

        self.phase: Phase | None = None
        self.outcome: Outcome | None = None
        self.claimed_success = False
        self.attempt = 0
        self.retries = 0
        self.retry_reasons: list[str] = []

        self.load = LoadMonitor(p)
        self._lift = LiftOff(flight, p, self.load)
        self._station = StationHold(
            p.arrive_tolerance_m, p.arrive_tolerance_max_m, p.arrive_rms_factor, p.pendulum_settle_s
        )
        self._reading: WinchReading | None = None
        self._last_winch_t: float | None = None
        self._stow_m: float | None = None  # paid-out length at the stowed stop (first reading)
        self._touchdown_m: float | None = None  # paid-out length at ground contact
        self._slack_start_m: float | None = None  # estimated contact length of the slack spell
        self._regaining_slack = False  # GROUND: paying out until the wire is slack again
        self._slack_goal_m: float | None = None  # GROUND: line length that restores the slack
        self._over_design_load = Dwell(p.overload_dwell_s)
        self._flight_lost = Dwell(p.flight_control_giveup_s)  # autopilot not following us
        self._timers = PhaseTimers(p)  # restarted on every phase change

        self._t0: float | None = None
        self._link = LinkWatch(p.link_timeout_s)  # what the drone hears from the robot
        self._link_events: deque[LinkLossEvent] = deque(maxlen=MAX_UNDRAINED_LINK_EVENTS)
        self._attempt_given_up_for_link = False  # the robot may have missed that abort
        self._retract_from_m: float | None = None  # RETRACT reels in from this length
        self.ignored_commands: dict[str, int] = {"RetryRequest": 0, "GraspConfirmed": 0}
        self._inbox: list[AppMessage] = []
        self._outbox: list[tuple[float, AppMessage]] = []

        self.max_speed_cmd_mps = 0.0
        self.poses_sent = 0
        self.transitions: list[dict] = []
        self.times: dict[str, list[float]] = {
            "descent_start": [],
            "touchdown": [],
            "start_sent": [],
            "grasp_confirmed": [],
            "lifted": [],
            "verified": [],
        }
        self.drop_points: list[tuple[float, float]] = [self._drop_xy]
        self._handlers = self._phase_handlers()
        self.fault_watch = DroneFaultWatch(p.faults)
        self._cmd_mps = 0.0  # the line speed last commanded
        self._seat: StowSeat | None = None  # STOW / ABORT_STOW: at the stowed length
        self._seat_found_slip = False  # a seat found the drum slipping: no new attempt
        self._slip_suspected = False  # a short touchdown: seat the robot at the stow
        self._robot_action: str | None = None  # from the robot's last RobotStatus
        self._ground_goal: tuple[float, float] | None = None  # GROUND's station point

    # --- public ---------------------------------------------------------------------------

    @property
    def done(self) -> bool:
        return self.phase in TERMINAL

    @property
    def filtered_load_n(self) -> float | None:
        return self.load.filtered_n

    @property
    def load_state(self) -> LoadState | None:
        return self.load.state

    @property
    def link_lost(self) -> bool:
        """Nothing heard from the robot for link_timeout_s."""
        return self._link.lost

    @property
    def scope(self) -> tuple[int, int]:
        """(mission_id, attempt) of the attempt under way: every command carries it."""
        return (self.mission_id, self.attempt)

    def drain_link_events(self) -> list[LinkLossEvent]:
        """Link losses that started or ended since the last call, oldest first (for the log).

        Each loss comes twice: when it starts (`t_restored` None, `response` the failsafe
        begun) and when it ends (`t_restored`, `state_restored` set, `response` final, e.g.
        "hold_then_retract"). A loss still under way at the mission end comes once. The events
        are copies, frozen at the moment they were queued; `summary().link_losses` has the
        final version of every loss.
        """
        events = list(self._link_events)
        self._link_events.clear()
        return events

    def step(self, t: float) -> Phase:
        """Advance the mission to time t (s): read devices, handle messages, act."""
        phase = self._step(t)
        self.link.tick(t)  # the heartbeat, and retransmission of unacknowledged commands
        return phase

    def _step(self, t: float) -> Phase:
        if self._t0 is None:
            self._t0 = t
            self.flight.goto(*self._drop_xy, self.p.hover_altitude_m)
            self._enter(t, Phase.GOTO_DROP, "mission start")
        if self.done:
            self._command(0.0)
            self._flush_outbox(t)  # finish the AbortMission repeats
            return self.phase  # type: ignore[return-value]
        obs_t = self._read_devices(t)
        self._flush_outbox(t)
        if self._winch_silent(t) or self._stopped_for_overload(t) or self._holding_for_flight(t):
            self._send_fault_texts(t)
            return self.phase  # type: ignore[return-value]
        if self._stopped_for_fault(t, obs_t):
            return self.phase  # type: ignore[return-value]
        self._handlers[self.phase](t)  # type: ignore[index]
        self._inbox.clear()
        return self.phase  # type: ignore[return-value]

    def summary(self) -> MissionSummary:
        """What the manager believes (`.to_dict()` for plain JSON data in the report)."""
        return MissionSummary(
            state=self.phase,
            outcome=self.outcome,
            claimed_success=self.claimed_success,
            attempts=self.attempt,
            retries=self.retries,
            retry_reasons=tuple(self.retry_reasons),
            mission_id=self.mission_id,
            hanging_load_n=self.load.hanging_n,
            verified_load_n=self.load.verified_load_n,
            times={key: tuple(values) for key, values in self.times.items()},
            drop_points=tuple(self.drop_points),
            target_poses_sent=self.poses_sent,
            max_line_speed_cmd_mps=self.max_speed_cmd_mps,
            line_speed_limit_mps=self.p.line_speed_limit_mps,
            transitions=tuple(dict(change) for change in self.transitions),
            link_losses=tuple(event.to_dict() for event in self._link.events),
            ignored_commands=dict(self.ignored_commands),
            longest_link_silence_s=round(self._link.longest_silence_s, 3),
        )

    # --- plumbing -------------------------------------------------------------------------

    def _enter(self, t: float, phase: Phase, reason: str) -> None:
        old = self.phase.value if self.phase else None
        self.transitions.append({"t": t, "from": old, "to": phase.value, "reason": reason})
        log.info("t=%.2f %s -> %s (%s)", t, old, phase.value, reason)
        self.phase = phase
        self._timers.restart(t)
        self._station.reset()
        self._seat = None

    def _finish(self, t: float, outcome: Outcome, reason: str) -> None:
        self.outcome = outcome
        self._command(0.0)
        self._enter(t, Phase.SUCCEEDED if outcome is Outcome.SUCCESS else Phase.FAILED, reason)

    def _give_up(self, t: float, outcome: Outcome, reason: str) -> None:
        """Reel the robot in to the stowed position, then end with `outcome`."""
        self.outcome = outcome
        self._enter(t, Phase.ABORT_STOW, reason)

    def _winch_silent(self, t: float) -> bool:
        """No fresh winch reading: do nothing this tick; a fault once it lasts too long."""
        assert self._t0 is not None
        last_t = self._t0 if self._last_winch_t is None else self._last_winch_t
        if self._reading is not None and t - last_t <= self.p.winch_timeout_s:
            return False
        if t - self._t0 > self.p.winch_timeout_s:
            self.fault_watch.note(t, "winch", "no_reading")
            self._command(0.0)
            self._schedule(self._abort("winch_fault"), t)
            self._flush_outbox(t)
            self._finish(t, Outcome.WINCH_FAULT, "no winch reading")
        return True

    def _holding_for_flight(self, t: float) -> bool:
        """The autopilot does not follow us (operator takeover, disarm, silent): hold the
        line; give the mission up once that lasts `flight_control_giveup_s`. A flight that
        cannot tell (the simulation's direct set-point) is always followed."""
        status = getattr(self.flight, "status", None)
        if status is None or self.phase is Phase.ABORT_STOW:
            return False
        flight = status()
        if not self._flight_lost.update(t, not flight.in_control):
            if flight.in_control:
                return False
            self._command(0.0)
            return True
        self._schedule(self._abort("flight_control_lost"), t)
        self._flush_outbox(t)
        self._give_up(t, Outcome.FLIGHT_CONTROL_LOST, f"autopilot not following: {flight.reason}")
        return True

    def _stopped_for_overload(self, t: float) -> bool:
        # Near the stowed stop the reading includes the stop's reaction: not an overload.
        off_stop = self._stow_m is not None and self._paid > self._stow_m + self.p.stow_zone_m
        if not self._over_design_load.update(t, off_stop and self.load.exceeds_design_load()):
            return False
        # A snagged robot or wire: pulling harder could break something. Stop, leave it to
        # the operator.
        self._schedule(self._abort("tether_overload"), t)
        self._flush_outbox(t)
        self._finish(t, Outcome.TETHER_FAULT, f"tether overload {self.load.filtered_n:.1f} N")
        return True

    def _read_devices(self, t: float) -> float | None:
        """Winch, link and detector; returns the capture time of a new detection (or None)."""
        reading = self.winch.read()
        if reading is not None:
            self._reading = reading
            self._last_winch_t = t
            self.load.add_reading(reading.t, reading.load_n)
            if self._stow_m is None:
                self._stow_m = reading.paid_out_m
        self._read_link(t)
        obs = self.detector.read()
        if self._target_world_xy is not None:
            estimate = self._target_world_xy(t)
            if estimate is not None:
                self._target_xy = (float(estimate[0]), float(estimate[1]))
        if obs is not None and self.phase is Phase.GROUND:
            self.link.send(
                TargetPose(t_capture=obs.t_capture, x_m=obs.x_m, y_m=obs.y_m, yaw_rad=obs.yaw_rad),
                t,
            )
            self.poses_sent += 1
        return None if obs is None else obs.t_capture

    def _read_link(self, t: float) -> None:
        """The robot's messages (commands of the current attempt only) and the link watch."""
        for msg in self.link.poll(t):
            self._link.heard(t)
            if isinstance(msg, RetryRequest | GraspConfirmed):
                if codec.command_scope(msg) == self.scope:
                    self._inbox.append(msg)
                else:
                    # A late copy of another attempt's report (or a replay): acting on it
                    # would lift or retract on the word of a robot that meant something else.
                    self.ignored_commands[type(msg).__name__] += 1
                    log.warning("t=%.2f ignored %r (scope %s)", t, msg, self.scope)
            elif isinstance(msg, RobotStatus):
                self._robot_action = msg.action
            else:
                log.warning("t=%.2f unexpected message from robot: %r", t, msg)
        heartbeat_t = self.link.last_peer_heartbeat_t
        if heartbeat_t is not None:
            self._link.heard(heartbeat_t)
        assert self.phase is not None
        change = self._link.update(t, self.phase.value)
        current = self._link.current
        if change is LinkChange.LOST and current is not None:
            current.response = self._link_loss_response()
            self._link_events.append(replace(current))
            self.fault_watch.note(t, "radio", "link_lost")
            log.warning("t=%.2f link lost in %s: %s", t, self.phase, current.response)
        elif change is LinkChange.RESTORED:
            self._on_link_restored(t, self._link.events[-1])

    def _link_loss_response(self) -> str:
        if self.phase in HOLD_ON_LINK_LOSS:
            return "hold"
        if self.phase in LIFTING:
            return "lift_continues"
        return "continue"

    def _on_link_restored(self, t: float, event: LinkLossEvent) -> None:
        """Tell the robot how long it was not heard; send again what it may have missed."""
        silence = event.silence_s or 0.0
        log.info("t=%.2f link restored in %s after %.1f s", t, self.phase, silence)
        self._link_events.append(replace(event))
        self.link.send_text(f"link lost {silence:.1f} s ({event.state_lost})", t)
        if self.phase is Phase.GROUND:
            self._schedule(self._start(), t)  # a robot that has it ignores the repeat
        elif self._attempt_given_up_for_link:
            self._schedule(self._abort("link_lost"), t)

    def _hold_for_link(self, t: float) -> bool:
        """Link lost where the robot is near the ground: hold, give the attempt up when the
        silence lasts. True while holding (the phase does nothing else this tick)."""
        if not self._link.lost:
            return False
        if self._link.silent_for(t) <= self.p.link_attempt_giveup_s:
            if self.phase is Phase.GROUND:
                self._keep_wire_slack(t, may_reel_in=False)
            else:
                self._command(0.0)
            return True
        if self._link.current is not None:
            self._link.current.response = "hold_then_retract"
        self._attempt_given_up_for_link = True
        touchdown_known = self.phase is not Phase.LOWER
        self._retract(t, "link_lost", None if touchdown_known else self._paid)
        return True

    def _start(self) -> StartMission:
        return StartMission(attempt=self.attempt, mission_id=self.mission_id)

    def _abort(self, reason: str) -> AbortMission:
        return AbortMission(reason=reason, mission_id=self.mission_id, attempt=self.attempt)

    def _schedule(self, msg: AppMessage, t: float) -> None:
        # A new command supersedes repeats of the previous one (no stale Abort after a Start).
        self._outbox = [
            (t + i * self.p.repeat_interval_s, msg) for i in range(self.p.message_repeats)
        ]

    def _flush_outbox(self, t: float) -> None:
        due = [item for item in self._outbox if item[0] <= t]
        self._outbox = [item for item in self._outbox if item[0] > t]
        for _, msg in due:
            self.link.send(msg, t)

    def _command(self, speed_mps: float, into_cradle: bool = False) -> None:
        """Set the line speed; only the cradle seat (`into_cradle`) may reel past the stop."""
        limit = self.p.line_speed_limit_mps
        speed = max(-limit, min(limit, speed_mps))
        paid = self._reading.paid_out_m if self._reading else 0.0
        if speed > 0.0 and paid >= self.p.tether_length_m:
            speed = 0.0  # never unspool the whole drum
        if speed < 0.0 and self._stow_m is not None and paid <= self._stow_m and not into_cradle:
            speed = 0.0  # never reel the robot into the stop
        self.max_speed_cmd_mps = max(self.max_speed_cmd_mps, abs(speed))
        self._cmd_mps = speed
        self.winch.set_line_speed(speed)

    def _go_to_length(self, goal_m: float, speed_mps: float) -> bool:
        """Drive the line towards goal_m; True (and stopped) once within tolerance."""
        assert self._reading is not None
        error = goal_m - self._reading.paid_out_m
        if abs(error) <= self.p.length_tolerance_m:
            self._command(0.0)
            return True
        magnitude = min(
            speed_mps, max(self.p.length_min_speed_mps, self.p.length_gain_per_s * abs(error))
        )
        self._command(math.copysign(magnitude, error))
        return False

    @property
    def _paid(self) -> float:
        assert self._reading is not None
        return self._reading.paid_out_m

    def _elapsed(self, t: float) -> float:
        assert self._t0 is not None
        return t - self._t0

    def _hover_settled(self, t: float) -> bool:
        x, y, _ = self.flight.position()
        return self._station.update(t, math.hypot(x - self._drop_xy[0], y - self._drop_xy[1]))

    # --- faults ---------------------------------------------------------------------------

    def _stopped_for_fault(self, t: float, obs_t: float | None) -> bool:
        """The fault watch's checks; True when a fault ended the mission this tick."""
        watch = self.fault_watch
        ended = None
        reading = self._reading
        if reading is not None and watch.winch(
            t, self._cmd_mps, reading.line_speed_mps, reading.paid_out_m
        ):
            ended = (Outcome.WINCH_FAULT, "winch_fault", "winch stalled")
        load = self.load.filtered_n
        off_stop = self._stow_m is not None and self._paid > self._stow_m + self.p.stow_zone_m
        if ended is None and load is not None and off_stop and self.phase in SNAP_WATCH:
            wire = watch.wire(
                t, load, self.load.hanging_n, self.p.stall_tension_n, self._cmd_mps > 0.0
            )
            if wire == "snapped":
                ended = (Outcome.WIRE_SNAPPED, "wire_snapped", "load lost: wire snapped")
            elif wire == "overload":
                ended = (Outcome.TETHER_FAULT, "tether_overload", f"hard overload {load:.0f} N")
        if self.phase is Phase.GROUND:
            walking = self._robot_action in WALKING_ACTIONS
            watch.detection(t, obs_t, walking)
            if self._ground_goal is not None and self._timers.time_in_phase(t) > GOAL_SETTLE_S:
                watch.station(t, self.flight.position()[:2], self._ground_goal)
        else:
            watch.reset_detection()
        if ended is not None:
            # Stop where it is: reeling in a broken, jammed or snagged line helps nothing, and
            # a robot holding the case keeps holding it (AbortMission while lifted = hold).
            self._command(0.0)
            self._schedule(self._abort(ended[1]), t)
            self._flush_outbox(t)
            self._finish(t, ended[0], ended[2])
        self._send_fault_texts(t)
        return ended is not None

    def _send_fault_texts(self, t: float) -> None:
        for report in self.fault_watch.drain():
            log.warning("t=%.2f %s", t, report.text)
            if report.device != "radio":  # that one goes as "link lost X s" once it is back
                self.link.send_text(report.text, t)

    # --- phases ---------------------------------------------------------------------------

    def _phase_handlers(self) -> dict[Phase, Callable[[float], None]]:
        """Every phase that is not terminal, and the method that runs one tick of it."""
        return {
            Phase.GOTO_DROP: self._on_goto_drop,
            Phase.CALIB_LOWER: self._on_calib_lower,
            Phase.CALIBRATE: self._on_calibrate,
            Phase.LOWER: self._on_lower,
            Phase.PAY_SLACK: self._on_pay_slack,
            Phase.GROUND: self._on_ground,
            Phase.LIFT: self._on_lift,
            Phase.STOW: self._on_stow,
            Phase.RETRACT: self._on_retract,
            Phase.LINK_WAIT: self._on_link_wait,
            Phase.REPOSITION: self._on_reposition,
            Phase.ABORT_STOW: self._on_abort_stow,
        }

    def _on_goto_drop(self, t: float) -> None:
        self._command(0.0)
        if self._hover_settled(t):
            self._enter(t, Phase.CALIB_LOWER, "over the drop point")
        elif self._timers.time_in_phase(t) > self.p.flight_timeout_s:
            self._give_up(t, Outcome.FLIGHT_TIMEOUT, "drop point not reached")

    def _on_calib_lower(self, t: float) -> None:
        assert self._stow_m is not None
        if self._go_to_length(self._stow_m + self.p.calib_payout_m, self.p.descent_speed_mps):
            self.load.restart_weighing()
            self._enter(t, Phase.CALIBRATE, "robot hangs free")

    def _on_calibrate(self, t: float) -> None:
        # Weigh the robot while reeling in at lift speed: the same motion as the verification,
        # so friction and speed bias in the current-derived load cancel out.
        self._command(-self.p.lift_speed_mps)
        weight = self.load.weigh_hanging(self._timers.time_in_phase(t))
        if weight is None:
            return
        self._command(0.0)
        hanging = weight.load_n
        if not weight.plausible:
            self._give_up(t, Outcome.CALIBRATION_FAILED, f"hanging load {hanging:.1f} N")
            return
        self._begin_attempt(t, f"hanging load {hanging:.1f} N ({weight.mass_kg:.2f} kg)")

    def _begin_attempt(self, t: float, reason: str) -> None:
        self.attempt += 1
        self._attempt_given_up_for_link = False
        self.times["descent_start"].append(t)
        self._slack_start_m = None
        self._enter(t, Phase.LOWER, f"attempt {self.attempt}: {reason}")

    def _check_touchdown_length(self, t: float) -> None:
        """Far less line than the hover height needs: the drum slipped uncounted on the way
        down (spibot.drone.stow_seat); the stow will then seat the robot by the load."""
        assert self._touchdown_m is not None
        seat = self.p.stow_seat
        expected = self.p.hover_altitude_m - seat.touchdown_drop_m
        if self._touchdown_m < expected - seat.slip_short_m:
            self._slip_suspected = True
            if self.fault_watch.note(t, "winch", "slip"):
                log.warning(
                    "t=%.2f winch slips? touchdown at %.2f m of line, %.2f m expected",
                    t,
                    self._touchdown_m,
                    expected,
                )

    def _contact_length_m(self) -> float:
        """Line paid out when the ground took the robot's weight: the slack is seen late."""
        return self._paid - self.p.descent_speed_mps * self.load.slack_detection_lag_s

    def _on_lower(self, t: float) -> None:
        if self._hold_for_link(t):
            return
        if self._paid >= self.p.tether_length_m - self.p.length_tolerance_m:
            self._give_up(t, Outcome.NO_TOUCHDOWN, "tether run out without touchdown")
            return
        self._command(self.p.descent_speed_mps)
        slack = self.load.state is LoadState.SLACK
        if not slack:
            self._slack_start_m = None
        elif self._slack_start_m is None:
            self._slack_start_m = self._contact_length_m()
        if self._timers.slack_for_touchdown.update(t, slack):
            self._touchdown_m = self._slack_start_m
            self.times["touchdown"].append(t)
            self._check_touchdown_length(t)
            self._enter(t, Phase.PAY_SLACK, f"touchdown at {self._touchdown_m:.2f} m of line")

    def _on_pay_slack(self, t: float) -> None:
        assert self._touchdown_m is not None
        if self._hold_for_link(t):
            return
        goal = min(self._touchdown_m + self.p.slack_payout_m, self.p.tether_length_m)
        if self._go_to_length(goal, self.p.descent_speed_mps):
            self._schedule(self._start(), t)
            self._flush_outbox(t)
            self.times["start_sent"].append(t)
            self._regaining_slack = False
            self._slack_goal_m = None
            self._enter(t, Phase.GROUND, f"slack paid, StartMission({self.attempt})")
            self._watch_robot_and_target()

    def _watch_robot_and_target(self) -> None:
        """Hover between the drop point and the target: the robot walks along that line, so
        both stay near the middle of the camera's frame."""
        if self._target_xy is None:
            return
        f = self.p.ground_watch_fraction
        (dx, dy), (tx, ty) = self._drop_xy, self._target_xy
        self._ground_goal = (dx + f * (tx - dx), dy + f * (ty - dy))
        self.flight.goto(*self._ground_goal, self.p.hover_altitude_m)

    def _on_ground(self, t: float) -> None:
        for msg in self._inbox:
            if isinstance(msg, GraspConfirmed):
                self.times["grasp_confirmed"].append(t)
                self.load.restart_weighing()
                self._lift.fly_over(t, self._target_xy or self._drop_xy)
                self._enter(t, Phase.LIFT, "GraspConfirmed")
                self._on_lift(t)
                return
            if isinstance(msg, RetryRequest) and msg.reason is RetryReason.DEVICE_FAULT:
                # The robot cannot go on (servo bus): a new landing would not help.
                self.fault_watch.note(t, "robot", "device_fault")
                self._schedule(self._abort("robot_fault"), t)
                self._give_up(t, Outcome.ROBOT_FAULT, "robot reported a device fault")
                return
            if isinstance(msg, RetryRequest):
                self._retract(t, f"retry_request:{msg.reason.value}")
                return
        if self._elapsed(t) > self.p.mission_time_limit_s:
            self._schedule(self._abort("mission_time"), t)
            self._give_up(t, Outcome.GAVE_UP_TIME, "mission time used up on the ground")
            return
        if self._hold_for_link(t):
            return
        if self._timers.time_in_phase(t) > self.p.ground_timeout_s:
            self._retract(t, "ground_timeout")
            return
        self._keep_wire_slack(t)

    def _keep_wire_slack(self, t: float, may_reel_in: bool = True) -> None:
        """A taut wire (deck falling away, robot walking off) drags the robot. Pay out until
        slack again, then restore the full slack margin (without reeling in, if told so)."""
        slack = self.load.state is LoadState.SLACK
        taut = self._timers.taut_on_ground.update(t, not slack)
        if self._regaining_slack:
            self._command(self.p.descent_speed_mps)
            if slack:
                self._regaining_slack = False
                goal = self._contact_length_m() + self.p.slack_payout_m
                self._slack_goal_m = min(goal, self.p.tether_length_m)
        elif taut:
            self._regaining_slack = True
            self._command(self.p.descent_speed_mps)
        elif self._slack_goal_m is not None and (may_reel_in or self._slack_goal_m > self._paid):
            self._go_to_length(self._slack_goal_m, self.p.descent_speed_mps)
        else:
            self._command(0.0)

    def _retract(self, t: float, reason: str, from_m: float | None = None) -> None:
        """Abort the attempt and reel the robot in to clear the ground (from the touchdown
        length, or from `from_m` before any touchdown of this attempt)."""
        self._retract_from_m = self._touchdown_m if from_m is None else from_m
        self.retries += 1
        self.retry_reasons.append(reason)
        self._schedule(self._abort(reason), t)
        self._flush_outbox(t)
        self._enter(t, Phase.RETRACT, reason)

    def _robot_says_dropped(self, t: float) -> bool:
        """The robot's ultrasonics lost the held case (RetryRequest target_dropped): retract.

        The tether load tells a dropped case only away from the stop; the robot's own
        sensors also see the last centimetres, where the cradle squeezes the reading.
        """
        for msg in self._inbox:
            if isinstance(msg, RetryRequest) and msg.reason is RetryReason.TARGET_DROPPED:
                self.claimed_success = False
                self._retract(t, "target_dropped:robot")
                return True
            if isinstance(msg, RetryRequest):  # a GraspConfirmed here is the one that lifted
                log.warning("t=%.2f ignored %r while lifting", t, msg)
        return False

    def _on_lift(self, t: float) -> None:
        assert self._touchdown_m is not None and self.load.levels is not None
        if self._robot_says_dropped(t):
            return
        if not self._lift.over_the_grasp(t):
            self._command(0.0)
            return
        self._lift.climb_once_case_hangs(t, self._paid)
        self._command(-self._lift.reel_in_speed(self._paid, self._touchdown_m))
        clear_m = max(self._stow_m or 0.0, self._touchdown_m - self.p.verify_height_m)
        if self._paid > clear_m + self.p.length_tolerance_m:
            return
        if not self.load.weighing_started:
            self.times["lifted"].append(t)
        if not self.load.weigh_lifted(t):
            return
        verdict = self.load.judge_lift()
        if verdict.with_target:
            self.claimed_success = True
            self.times["verified"].append(t)
            self._enter(t, Phase.STOW, f"retrieval verified: {verdict.load_n:.1f} N")
        else:
            self._retract(t, f"grasp_not_verified:{verdict.load_n:.1f}N")

    def _on_stow(self, t: float) -> None:
        assert self._stow_m is not None
        if self._robot_says_dropped(t):
            return
        target_gone = self.load.state is not LoadState.HANGING_WITH_TARGET
        if self._timers.robot_alone_while_stowing.update(t, target_gone):
            self.claimed_success = False
            self._retract(t, "target_dropped")
            return
        seated = self._seated_in_cradle(t)
        if not seated:
            # Off the stop (not there yet, or pulled out of it: a tilting drone squeezing the
            # robot in the cradle back-drives the winch): the confirmation starts again once
            # seated, so the robot has the whole window to report a case thrown out meanwhile
            # (SS4 seed 191029: knocked out 2.2 s after seating, claimed 1.5 s later).
            self._timers.at_stop.reset()
            if self._seat is not None and self._seat.failed:
                self.claimed_success = False
                self._finish(t, Outcome.WINCH_FAULT, "cradle not found: the winch slips")
            return
        # The robot has stow_confirm_s at the stop to report a case knocked out there.
        self._timers.at_stop.update(t, True)
        if self._timers.at_stop.has_held(t):
            self._finish(t, Outcome.SUCCESS, "robot and target stowed")

    def _seated_in_cradle(self, t: float) -> bool | None:
        """None on the way to the stowed length; there, whether the robot is stowed.

        The encoder alone cannot tell a slipped drum (line let out it never counted): with a
        slip suspected, spibot.drone.stow_seat creeps in until the load shows the cradle.
        """
        assert self._stow_m is not None and self._reading is not None
        if self._seat is None:
            if not self._go_to_length(self._stow_m, self.p.lift_speed_mps):
                return None
            if not self._slip_suspected:
                return True  # the encoder's stowed length: no slip seen on the way down
            seat_p = self.p.stow_seat
            self._seat = StowSeat(seat_p, seat_p.slip_speed_mps or self.p.lift_speed_mps)
        levels = self.load.levels
        if levels is None:
            return True  # nothing to weigh against (no calibration): the encoder's word
        full_n = levels.hanging_n + self.p.target_weight_n
        seat = self._seat
        speed = seat.speed(t, self._reading.paid_out_m, self._stow_m, self._reading.load_n, full_n)
        self._command(speed, into_cradle=True)
        if seat.slipping and self.fault_watch.note(t, "winch", "slip"):
            log.warning("t=%.2f winch slips: the stowed length reached, no cradle", t)
        self._seat_found_slip = self._seat_found_slip or seat.slipping
        return seat.seated

    def _on_retract(self, t: float) -> None:
        assert self._retract_from_m is not None and self._stow_m is not None
        # Not above the calibration length: there the robot hangs free of the stop, whose
        # reaction would spoil the load check below (a retract early in the descent).
        floor = self._stow_m + self.p.calib_payout_m
        goal = max(floor, self._retract_from_m - self.p.retract_clearance_m)
        if not self._go_to_length(goal, self.p.lift_speed_mps):
            return
        self._timers.at_retract_length.update(t, True)  # latched: runs from the first arrival
        state = self.load.state
        target_aboard = self._timers.target_aboard_after_retract.update(
            t, state is LoadState.HANGING_WITH_TARGET
        )
        if target_aboard and not self.claimed_success and self._touchdown_m is not None:
            # The robot holds the target although no grasp was confirmed (message lost).
            self.load.restart_weighing()
            self.times["grasp_confirmed"].append(t)
            self._enter(t, Phase.LIFT, "load says the target is on board")
            return
        if self._timers.robot_alone_after_retract.update(t, state is LoadState.HANGING):
            if self._link.lost:
                self._enter(t, Phase.LINK_WAIT, "robot clear; waiting for the link")
            else:
                self._next_attempt_or_give_up(t)
        elif self._timers.at_retract_length.held_for(t) > self.p.retract_check_s:
            self._give_up(t, Outcome.TETHER_FAULT, f"no hanging load after retract ({state})")

    def _on_link_wait(self, t: float) -> None:
        self._command(0.0)
        if not self._link.lost:
            self._next_attempt_or_give_up(t)
        elif self._timers.time_in_phase(t) > self.p.link_recover_timeout_s:
            self._give_up(t, Outcome.LINK_LOST, "link not back")
        elif self._elapsed(t) > self.p.mission_time_limit_s:
            self._give_up(t, Outcome.GAVE_UP_TIME, "mission time used up waiting for link")

    def _next_attempt_or_give_up(self, t: float) -> None:
        if self._seat_found_slip:
            # The encoder's lengths (touchdown, clearances) are off by what slipped: no new
            # landing on them; reel in by the load and end.
            self._give_up(t, Outcome.WINCH_FAULT, "winch slips: no new attempt")
        elif self.attempt >= self.p.max_attempts:
            self._give_up(t, Outcome.GAVE_UP_ATTEMPTS, f"{self.attempt} attempts used")
        elif self._elapsed(t) > self.p.mission_time_limit_s:
            self._give_up(t, Outcome.GAVE_UP_TIME, "mission time used up")
        else:
            self._drop_xy = self._new_drop_point()
            self.drop_points.append(self._drop_xy)
            self.flight.goto(*self._drop_xy, self.p.hover_altitude_m)
            x, y = self._drop_xy
            self._enter(t, Phase.REPOSITION, f"new drop point ({x:.2f}, {y:.2f})")

    def _new_drop_point(self) -> tuple[float, float]:
        """~1 m from the target on a bearing turned by the step from the previous drop point."""
        if self._target_xy is None:
            return self._drop_xy  # nothing better known: land at the same place again
        tx, ty = self._target_xy
        bearing = math.atan2(self._drop_xy[1] - ty, self._drop_xy[0] - tx)
        bearing += math.radians(self.p.reposition_bearing_step_deg)
        d = self.p.reposition_distance_m
        return (tx + d * math.cos(bearing), ty + d * math.sin(bearing))

    def _on_reposition(self, t: float) -> None:
        self._command(0.0)
        if self._hover_settled(t):
            self._begin_attempt(t, "over the new drop point")
        elif self._timers.time_in_phase(t) > self.p.flight_timeout_s:
            self._give_up(t, Outcome.FLIGHT_TIMEOUT, "new drop point not reached")
        elif self._elapsed(t) > self.p.mission_time_limit_s:
            self._give_up(t, Outcome.GAVE_UP_TIME, "mission time used up repositioning")

    def _on_abort_stow(self, t: float) -> None:
        assert self._stow_m is not None
        seated = self._seated_in_cradle(t)
        if seated or (self._seat is not None and self._seat.failed):
            assert self.outcome is not None
            self._finish(t, self.outcome, "stowed after giving up")
