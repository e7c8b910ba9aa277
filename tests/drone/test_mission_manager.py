"""Drone mission manager against a small fake world: winch, hover, detector, scripted robot.

The fake winch integrates the commanded line speed, clipped to what an MX-64AR on a 20 mm drum
can do at the present load (linear torque-speed line). The tether load is m_robot * g while the
robot hangs, ~0 once it rests on the ground, (m_robot + m_target) * g when it hangs holding the
target; it reads a few percent high when reeling in and low when paying out (gear friction),
with Gaussian noise and rare spikes, like a current-derived estimate.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from spibot.core.constants import GRAVITY_MPS2
from spibot.core.dwell import Dwell
from spibot.core.messages import (
    AbortMission,
    GraspConfirmed,
    RetryReason,
    RetryRequest,
    RobotStatus,
    StartMission,
    TargetPose,
)
from spibot.devices import TargetObservation, WinchReading
from spibot.drone.mission_manager import MissionManager, Outcome, Phase
from spibot.drone.mission_summary import MissionSummary
from spibot.drone.params import DroneMissionParams
from spibot.drone.phases import TERMINAL

DT = 0.05  # 20 Hz manager rate
TARGET_XY = (1.0, 0.0)
DROP_XY = (0.0, 0.0)
MISSION_ID = 4711


CRADLE_N_PER_M = 5000.0  # the top plate squeezed against the cradle: 5 N per mm


class FakeWorld:
    """Drone hovering over flat ground, winch, robot on the wire, target on the ground."""

    def __init__(
        self,
        rng: np.random.Generator,
        m_robot: float = 2.2,
        m_target: float = 1.0,
        altitude: float = 2.5,
        hang_offset: float = 0.25,
        noise_n: float = 1.5,
        spike_prob: float = 0.01,
        slip_mps: float = 0.0,
    ) -> None:
        self.rng = rng
        self.m_robot = m_robot
        self.m_target = m_target
        self.altitude = altitude
        self.hang_offset = hang_offset  # winch to robot bottom at zero line (robot 0.175 m tall)
        self.noise_n = noise_n
        self.spike_prob = spike_prob
        self.ground_drop = 0.0  # deck moving away (m)
        self.paid_out = 0.0  # truth; below 0 the wire pulls the robot into the cradle
        self.slip_mps = slip_mps  # line slipping out on the drum under load (fault)
        self.slipped = 0.0  # ... which the encoder does not count
        self.cmd = 0.0
        self.speed = 0.0
        self.commands: list[float] = []
        self.clipped = 0  # commands the physical servo could not follow
        self.holding_target = False
        self.pos = np.array([DROP_XY[0], DROP_XY[1], altitude])
        self.goal = self.pos.copy()
        self.t = 0.0
        # motor model: MX-64AR at 11.1 V on a 20 mm drum
        self.v0 = 58.0 * 2 * math.pi / 60 * 0.020
        self.t_stall = 5.5 / 0.020

    # --- truth ---
    def robot_clearance(self) -> float:
        return self.altitude + self.ground_drop - self.hang_offset - self.paid_out

    def grounded(self) -> bool:
        return self.robot_clearance() <= 0.0

    def true_load(self) -> float:
        clearance = self.robot_clearance()
        if clearance <= 0.0:
            return 0.3  # wire weight
        load = self.m_robot * GRAVITY_MPS2
        if self.holding_target and clearance > 0.1:  # target hangs 0.1 m under the robot
            load += self.m_target * GRAVITY_MPS2
        if self.paid_out < 0.0:
            load += CRADLE_N_PER_M * -self.paid_out  # pulled into the cradle
        return load

    # --- device: Winch ---
    def set_line_speed(self, speed_mps: float) -> None:
        self.cmd = speed_mps
        self.commands.append(speed_mps)

    def read(self) -> WinchReading:
        load = self.true_load()
        friction = -0.04 if self.speed > 0 else (0.04 if self.speed < 0 else 0.0)
        noisy = load * (1.0 + friction) + self.rng.normal(0.0, self.noise_n)
        if self.rng.random() < self.spike_prob:
            noisy += 40.0
        return WinchReading(
            t=self.t,
            paid_out_m=self.paid_out - self.slipped,
            line_speed_mps=self.speed,
            load_n=max(0.0, noisy),
        )

    # --- device: DroneFlight ---
    def goto(self, x_m: float, y_m: float, altitude_m: float) -> None:
        self.goal = np.array([x_m, y_m, altitude_m])

    def position(self) -> tuple[float, float, float]:
        return tuple(float(v) for v in self.pos)  # type: ignore[return-value]

    def advance(self, t: float) -> None:
        dt = t - self.t
        self.t = t
        cap = self.v0 * max(0.0, 1.0 - self.true_load() / self.t_stall)
        if abs(self.cmd) > cap + 1e-9:
            self.clipped += 1
        self.speed = float(np.clip(self.cmd, -cap, cap))
        slip = self.slip_mps * dt if self.true_load() > 5.0 else 0.0
        self.slipped += slip
        self.paid_out = max(-0.05, self.paid_out + self.speed * dt + slip)
        step = self.goal - self.pos
        dist = float(np.linalg.norm(step))
        if dist > 1e-9:
            self.pos = self.pos + step * min(1.0, 1.0 * dt / dist)  # 1 m/s


class FakeDetector:
    """10 Hz observations of the target while the robot is on the ground."""

    def __init__(self, world: FakeWorld) -> None:
        self.world = world
        self.last_frame = -1

    def read(self) -> TargetObservation | None:
        w = self.world
        frame = int(w.t * 10.0 + 1e-6)
        if not w.grounded() or frame == self.last_frame:
            return None
        self.last_frame = frame
        return TargetObservation(t_capture=w.t - 0.05, x_m=0.9, y_m=0.1, yaw_rad=0.2)


@dataclass
class Attempt:
    """What the scripted robot does on one attempt: `retry`, `grasp`, `false_grasp`, `idle`."""

    action: str
    after_s: float = 5.0


@dataclass
class FakeLinkRobot:
    """Link and scripted robot in one: records what the drone sent, answers per the script.

    The robot's heartbeat is heard at every poll while the link is up; its reports carry the
    scope (mission id, attempt) of the StartMission it acts on.
    """

    world: FakeWorld
    script: list[Attempt]
    outage: tuple[float, float] | None = None  # (from, to) both directions dropped
    more_outages: list[tuple[float, float]] = field(default_factory=list)  # the same, more
    sent: list[tuple[float, object, float]] = field(default_factory=list)  # (t, msg, paid_out)
    received: list[tuple[float, object]] = field(default_factory=list)
    texts: list[tuple[float, str]] = field(default_factory=list)  # STATUSTEXT sent (t, text)
    last_peer_heartbeat_t: float | None = None
    ticks: int = 0
    _queue: list[object] = field(default_factory=list)
    _started: dict[int, float] = field(default_factory=dict)
    _mission_id: int = 0
    _current: int | None = None
    _done: set[int] = field(default_factory=set)
    _next_status = 0.0

    def _up(self, t: float) -> bool:
        outages = [self.outage] if self.outage is not None else []
        return not any(start <= t < end for start, end in outages + self.more_outages)

    def tick(self, t: float) -> None:
        self.ticks += 1

    def send_text(self, text: str, t: float) -> None:
        self.texts.append((t, text))

    def send(self, msg: object, t: float) -> None:
        self.sent.append((t, msg, self.world.paid_out))
        if not self._up(t):
            return
        if isinstance(msg, StartMission) and msg.attempt not in self._started:
            self._started[msg.attempt] = t
            self._current = msg.attempt
            self._mission_id = msg.mission_id
        elif isinstance(msg, AbortMission) and msg.attempt == self._current:
            self._current = None  # a robot holding the case keeps it (as the runtime does)

    def poll(self, t: float) -> list[object]:
        if self._current is not None and self._current not in self._done:
            n = self._current
            plan = self.script[min(n, len(self.script)) - 1]
            scope = (self._mission_id, n)
            if t - self._started[n] >= plan.after_s:
                self._done.add(n)
                if plan.action == "retry":
                    self._queue.append(RetryRequest(RetryReason.UNSTABLE, *scope))
                elif plan.action == "grasp":
                    self.world.holding_target = True
                    self._queue.append(GraspConfirmed(*scope))
                elif plan.action == "false_grasp":
                    self._queue.append(GraspConfirmed(*scope))
        if t >= self._next_status:
            self._next_status = t + 0.5
            self._queue.append(RobotStatus(action="idle", load_state="?", tilt_rad=0.0))
        out, self._queue = self._queue, []
        if not self._up(t):
            return []
        self.last_peer_heartbeat_t = t
        self.received.extend((t, m) for m in out)
        return out

    def of_type(self, kind: type) -> list[tuple[float, object, float]]:
        return [item for item in self.sent if isinstance(item[1], kind)]


def run(
    script: list[Attempt],
    seed: int = 0,
    params: DroneMissionParams | None = None,
    outage: tuple[float, float] | None = None,
    until: float = 400.0,
    on_tick=None,
    physical_check: bool = True,
    mission_id: int | None = MISSION_ID,
    more_outages: list[tuple[float, float]] | None = None,
    **world_kwargs,
):
    world = FakeWorld(np.random.default_rng(seed), **world_kwargs)
    link = FakeLinkRobot(world, script, outage=outage, more_outages=list(more_outages or []))
    params = params or DroneMissionParams()
    mgr = MissionManager(
        world,
        world,
        FakeDetector(world),
        link,
        drop_xy=DROP_XY,
        params=params,
        target_world_xy=lambda t: TARGET_XY,
        mission_id=mission_id,
    )
    trace: list[tuple[float, str, float]] = []
    t = 0.0
    while t < until and not mgr.done:
        world.advance(t)
        mgr.step(t)
        trace.append((t, mgr.phase.value, world.paid_out))
        if on_tick is not None:
            on_tick(t, world, mgr)
        t = round(t + DT, 10)
    # Every mission, whatever its script: commands within the documented winch limit, and
    # never faster than the physical servo could follow.
    limit = params.line_speed_limit_mps
    assert max(abs(c) for c in world.commands) <= limit + 1e-12
    assert world.clipped == 0 or not physical_check
    return mgr, world, link, trace


def drop_length(world: FakeWorld) -> float:
    return world.altitude - world.hang_offset


# --- the main scripted mission ---------------------------------------------------------------


def test_retry_then_grasp_succeeds_on_attempt_two():
    mgr, world, link, trace = run([Attempt("retry", 5.0), Attempt("grasp", 8.0)])
    s = mgr.summary()
    assert mgr.done and s.outcome is Outcome.SUCCESS and s.claimed_success is True
    assert s.attempts == 2 and s.retries == 1
    assert s.retry_reasons == ("retry_request:unstable",)
    starts = link.of_type(StartMission)
    assert sorted({m.attempt for _, m, _ in starts}) == [1, 2]
    # truth agrees: the target is on board and the robot is stowed
    assert world.holding_target and world.paid_out < 0.02
    # after the retry request: AbortMission, reel in >= 1 m above the surface, new drop point
    t_retry = next(t for t, m in link.received if isinstance(m, RetryRequest))
    aborts = [t for t, _, _ in link.of_type(AbortMission)]
    assert aborts and aborts[0] >= t_retry and aborts[0] - t_retry < 0.2
    t_second = min(t for t, m, _ in starts if m.attempt == 2)
    between = [paid for t, _, paid in trace if t_retry < t < t_second]
    assert min(between) <= drop_length(world) - 0.95
    first, second = (np.array(p) for p in s.drop_points[:2])
    target = np.array(TARGET_XY)
    assert np.linalg.norm(second - target) == pytest.approx(1.0, abs=1e-9)
    b1 = math.atan2(*(first - target)[::-1])
    b2 = math.atan2(*(second - target)[::-1])
    assert abs(math.remainder(b2 - b1, 2 * math.pi)) == pytest.approx(math.radians(120), abs=1e-6)
    # the drone actually flew there before lowering again
    phases = [tr["to"] for tr in s.transitions]
    assert phases[phases.index("retract") :][:3] == ["retract", "reposition", "lower"]
    # phase times in order
    times = s.times
    assert times["descent_start"][0] < times["touchdown"][0] < times["start_sent"][0]
    assert times["grasp_confirmed"][0] < times["lifted"][0] < times["verified"][0]
    assert s.verified_load_n > s.hanging_load_n + 0.5 * 1.0 * GRAVITY_MPS2
    json.dumps(s.to_dict())  # plain data for the report


def test_touchdown_detected_slack_paid_and_start_sent_after_touchdown():
    mgr, world, link, trace = run([Attempt("grasp", 8.0)])
    s = mgr.summary()
    t_touch = s.times["touchdown"][0]
    # truth: the robot's first ground contact
    t_contact = next(t for t, _, paid in trace if paid >= drop_length(world))
    assert t_contact < t_touch < t_contact + 1.5
    t0, start, paid_at_start = link.of_type(StartMission)[0]
    assert start.attempt == 1 and t0 > t_touch
    assert paid_at_start - drop_length(world) >= 0.35  # ~0.4 m slack (minus detection lag)
    assert len(link.of_type(StartMission)) == 3  # repeated against radio loss
    assert s.outcome is Outcome.SUCCESS


def test_target_poses_streamed_during_ground_phase_only():
    mgr, world, link, _ = run([Attempt("grasp", 8.0)])
    poses = link.of_type(TargetPose)
    t_start = link.of_type(StartMission)[0][0]
    t_grasp = mgr.summary().times["grasp_confirmed"][0]
    assert all(t_start <= t <= t_grasp for t, _, _ in poses)
    assert len(poses) >= 0.9 * 10 * (t_grasp - t_start) - 2  # the detector's 10 Hz
    assert poses[0][1] == TargetPose(t_capture=poses[0][0] - 0.05, x_m=0.9, y_m=0.1, yaw_rad=0.2)


def test_calibration_learns_the_hanging_load():
    for mass in (1.8, 2.5):
        mgr, *_ = run([Attempt("grasp", 3.0)], m_robot=mass, seed=3)
        assert mgr.summary().hanging_load_n == pytest.approx(mass * GRAVITY_MPS2, abs=1.0)


def test_calibration_out_of_bounds_never_lowers():
    mgr, world, link, trace = run([Attempt("grasp", 3.0)], m_robot=4.0)
    s = mgr.summary()
    assert s.outcome is Outcome.CALIBRATION_FAILED and not s.claimed_success
    assert max(paid for _, _, paid in trace) < 0.35
    assert not link.of_type(StartMission) and world.paid_out < 0.02


# --- failed grasps, give up, time ----------------------------------------------------------


def test_grasp_confirmed_but_load_says_robot_alone_is_not_success():
    mgr, world, link, _ = run([Attempt("false_grasp", 6.0), Attempt("grasp", 6.0)])
    s = mgr.summary()
    assert s.retry_reasons[0].startswith("grasp_not_verified")
    assert s.attempts == 2 and s.outcome is Outcome.SUCCESS and s.claimed_success
    assert len(s.times["grasp_confirmed"]) == 2 and len(s.times["verified"]) == 1


def test_false_grasps_every_time_give_up_unclaimed():
    mgr, world, link, _ = run([Attempt("false_grasp", 4.0)] * 3)
    s = mgr.summary()
    assert s.claimed_success is False and s.outcome is Outcome.GAVE_UP_ATTEMPTS
    assert s.attempts == 3 and not world.holding_target and world.paid_out < 0.02


def test_give_up_after_max_attempts():
    mgr, world, link, _ = run([Attempt("retry", 3.0)] * 5)
    s = mgr.summary()
    assert s.outcome is Outcome.GAVE_UP_ATTEMPTS and s.attempts == 3 and s.retries == 3
    assert max(m.attempt for _, m, _ in link.of_type(StartMission)) == 3
    assert len(s.drop_points) == 3 and world.paid_out < 0.02
    assert mgr.phase is Phase.FAILED


def test_mission_time_limit_stops_on_the_ground():
    params = DroneMissionParams(mission_time_limit_s=70.0)
    mgr, world, link, _ = run([Attempt("idle")], params=params)
    s = mgr.summary()
    assert s.outcome is Outcome.GAVE_UP_TIME and s.attempts == 1
    abort_t = link.of_type(AbortMission)[0][0]
    assert 70.0 < abort_t < 70.2 and world.paid_out < 0.02


def test_ground_timeout_leads_to_retry():
    params = DroneMissionParams(ground_timeout_s=10.0)
    mgr, *_ = run([Attempt("idle"), Attempt("grasp", 5.0)], params=params)
    s = mgr.summary()
    assert s.retry_reasons == ("ground_timeout",) and s.outcome is Outcome.SUCCESS


# --- link loss ------------------------------------------------------------------------------


def _start_time(script, **kw) -> float:
    _, _, link, _ = run(script, until=200.0, **kw)
    return link.of_type(StartMission)[0][0]


def _goals(seen: list) -> callable:
    return lambda t, world, mgr: seen.append((t, world.goal.copy()))


def _paid_between(trace, t0: float, t1: float) -> list[float]:
    return [paid for t, _, paid in trace if t0 <= t <= t1]


def test_a_short_link_loss_on_the_ground_holds_winch_and_station_then_resumes():
    t_start = _start_time([Attempt("grasp", 8.0)])
    outage = (t_start + 2.0, t_start + 15.0)
    goals: list = []
    # The robot's grasp comes after the outage: the drone must still be waiting for it.
    mgr, world, link, trace = run([Attempt("grasp", 18.0)], outage=outage, on_tick=_goals(goals))
    s = mgr.summary()
    assert s.outcome is Outcome.SUCCESS and s.attempts == 1 and s.retries == 0
    (event,) = s.link_losses
    assert event["t_last_heard"] == pytest.approx(outage[0] - DT)  # the last poll before it
    assert event["t_lost"] - event["t_last_heard"] == pytest.approx(5.0, abs=2 * DT)
    assert event["state_lost"] == "ground" and event["response"] == "hold"
    assert event["t_restored"] == pytest.approx(outage[1], abs=2 * DT)
    held = _paid_between(trace, event["t_lost"], event["t_restored"] - DT)
    assert max(held) - min(held) < 1e-9  # the winch stood still
    held_goals = [g for t, g in goals if event["t_lost"] <= t < event["t_restored"]]
    assert all(np.allclose(g, held_goals[0]) for g in held_goals)  # station held
    # The start is sent again when the robot is heard: one that missed it starts now.
    again = [t for t, m, _ in link.of_type(StartMission) if t >= event["t_restored"]]
    assert again and all(m.attempt == 1 for _, m, _ in link.of_type(StartMission))


def test_a_long_link_loss_on_the_ground_gives_the_attempt_up_and_retries_when_it_returns():
    t_start = _start_time([Attempt("grasp", 8.0)])
    outage = (t_start + 2.0, t_start + 60.0)
    mgr, world, link, trace = run([Attempt("idle"), Attempt("grasp", 6.0)], outage=outage)
    s = mgr.summary()
    assert s.retry_reasons == ("link_lost",)
    last_rx = s.link_losses[0]["t_last_heard"]
    t_retract = next(tr["t"] for tr in s.transitions if tr["to"] == "retract")
    giveup = mgr.p.link_attempt_giveup_s
    assert giveup < t_retract - last_rx < giveup + 2 * DT
    held = _paid_between(trace, last_rx + mgr.p.link_timeout_s + DT, t_retract - DT)
    assert max(held) - min(held) < 1e-9
    phases = [tr["to"] for tr in s.transitions]
    assert phases[phases.index("retract") :][:4] == ["retract", "link_wait", "reposition", "lower"]
    (event,) = s.link_losses
    assert event["response"] == "hold_then_retract" and event["state_restored"] == "link_wait"
    # The abort of the given-up attempt is sent again once the robot can hear it.
    aborts = [(t, m) for t, m, _ in link.of_type(AbortMission) if t >= event["t_restored"]]
    assert aborts and {(m.reason, m.attempt) for _, m in aborts} == {("link_lost", 1)}
    t_second = min(t for t, m, _ in link.of_type(StartMission) if m.attempt == 2)
    assert t_second > outage[1]
    assert s.outcome is Outcome.SUCCESS and s.claimed_success


def test_a_link_loss_during_the_lift_does_not_stop_it():
    _, _, first, _ = run([Attempt("grasp", 8.0)])
    t_grasp = next(t for t, m in first.received if isinstance(m, GraspConfirmed))
    mgr, world, link, _ = run([Attempt("grasp", 8.0)], outage=(t_grasp + 1.0, 1e9))
    s = mgr.summary()
    assert s.outcome is Outcome.SUCCESS and s.claimed_success and s.retries == 0
    assert world.holding_target and world.paid_out < 0.02
    (event,) = s.link_losses
    assert event["state_lost"] == "lift" and event["response"] == "lift_continues"
    assert event["t_restored"] is None


def test_a_link_loss_while_lowering_holds_the_robot_in_the_air():
    _, _, _, first = run([Attempt("grasp", 8.0)])
    t_lower = next(t for t, phase, _ in first if phase == "lower")
    outage = (t_lower + 5.0, t_lower + 20.0)
    mgr, world, link, trace = run([Attempt("grasp", 8.0)], outage=outage)
    s = mgr.summary()
    (event,) = s.link_losses
    assert event["state_lost"] == "lower" and event["response"] == "hold"
    held = _paid_between(trace, event["t_lost"], event["t_restored"] - DT)
    assert max(held) - min(held) < 1e-9
    assert min(t for t, m, _ in link.of_type(StartMission)) > outage[1]
    assert s.outcome is Outcome.SUCCESS and s.attempts == 1


def test_permanent_link_loss_aborts_and_stows():
    t_start = _start_time([Attempt("grasp", 8.0)])
    mgr, world, *_ = run([Attempt("idle")], outage=(t_start + 2.0, 1e9))
    s = mgr.summary()
    assert s.outcome is Outcome.LINK_LOST and not s.claimed_success and world.paid_out < 0.02


def test_lost_grasp_message_but_load_shows_target_is_verified():
    """GraspConfirmed lost in a link outage: retract finds the target's weight on the wire."""
    t_start = _start_time([Attempt("grasp", 8.0)])
    mgr, world, *_ = run([Attempt("grasp", 4.0)], outage=(t_start + 3.0, t_start + 40.0))
    s = mgr.summary()
    assert s.retry_reasons == ("link_lost",) and s.outcome is Outcome.SUCCESS
    assert s.claimed_success and world.holding_target and s.attempts == 1


def test_a_long_link_loss_while_lowering_reels_the_robot_up_and_waits_for_the_link():
    _, _, _, first = run([Attempt("grasp", 8.0)])
    t_lower = next(t for t, phase, _ in first if phase == "lower")
    outage = (t_lower + 5.0, t_lower + 60.0)
    mgr, world, link, trace = run([Attempt("grasp", 8.0)], outage=outage)
    s = mgr.summary()
    (event,) = s.link_losses
    assert event["state_lost"] == "lower" and event["response"] == "hold_then_retract"
    (retract,) = [tr for tr in s.transitions if tr["to"] == "retract"]
    paid_at_giveup = next(paid for t, _, paid in trace if t >= retract["t"])
    clear = min(paid for t, _, paid in trace if retract["t"] <= t < outage[1])
    # 1 m up, but not into the stop: the robot must hang free for the load check
    goal = max(mgr.p.calib_payout_m, paid_at_giveup - mgr.p.retract_clearance_m)
    assert clear == pytest.approx(goal, abs=0.02)
    phases = [tr["to"] for tr in s.transitions]
    assert phases[phases.index("retract") :][:4] == ["retract", "link_wait", "reposition", "lower"]
    assert s.outcome is Outcome.SUCCESS and s.attempts == 2


def _drain_link_events(seen: list) -> callable:
    """An on_tick hook: every tick, what `drain_link_events` hands the log, with the time."""
    return lambda t, world, mgr: seen.extend((t, e) for e in mgr.drain_link_events())


def test_when_the_link_returns_the_drone_tells_the_robot_how_long_it_was_cut_off():
    t_start = _start_time([Attempt("grasp", 8.0)])
    outage = (t_start + 2.0, t_start + 15.0)
    mgr, _, link, _ = run([Attempt("grasp", 18.0)], outage=outage)
    (event,) = mgr.summary().link_losses
    ((t_text, text),) = link.texts  # once, when the robot is heard again
    assert t_text == pytest.approx(event["t_restored"], abs=DT)
    assert text == f"link lost {event['silence_s']:.1f} s (ground)"
    assert event["silence_s"] == pytest.approx(13.0 + DT)  # from the last poll before it


def test_link_events_are_drained_once_as_they_start_and_once_as_they_end():
    t_start = _start_time([Attempt("grasp", 8.0)])
    outage = (t_start + 2.0, t_start + 60.0)
    seen: list = []
    mgr, _, link, _ = run(
        [Attempt("idle"), Attempt("grasp", 6.0)], outage=outage, on_tick=_drain_link_events(seen)
    )
    (final,) = mgr.summary().link_losses
    (t_began, began), (t_ended, ended) = seen
    # The start, as it was when the failsafe began (a copy: the give-up did not change it).
    assert t_began == began.t_lost == final["t_lost"]
    assert began.t_restored is None and began.state_restored is None
    assert began.state_lost == "ground" and began.response == "hold"
    # The end, once the robot was heard again: the summary's final version of the loss.
    assert ended.to_dict() == final and ended.response == "hold_then_retract"
    assert ended.t_restored <= t_ended < ended.t_restored + 2 * DT
    assert [text for _, text in link.texts] == [f"link lost {final['silence_s']:.1f} s (ground)"]
    assert mgr.drain_link_events() == []


def test_a_loss_still_under_way_at_the_end_is_drained_once_and_sends_no_text():
    _, _, first, _ = run([Attempt("grasp", 8.0)])
    t_grasp = next(t for t, m in first.received if isinstance(m, GraspConfirmed))
    seen: list = []
    mgr, _, link, _ = run(
        [Attempt("grasp", 8.0)], outage=(t_grasp + 1.0, 1e9), on_tick=_drain_link_events(seen)
    )
    assert mgr.summary().outcome is Outcome.SUCCESS
    ((_, event),) = seen
    assert event.state_lost == "lift" and event.response == "lift_continues"
    assert event.t_restored is None and link.texts == []


def test_undrained_link_events_keep_the_newest(monkeypatch):
    monkeypatch.setattr("spibot.drone.mission_manager.MAX_UNDRAINED_LINK_EVENTS", 3)
    t_start = _start_time([Attempt("grasp", 8.0)])
    outages = [(t_start + 1.0, t_start + 8.0), (t_start + 10.0, t_start + 17.0)]
    mgr, _, link, _ = run([Attempt("grasp", 20.0)], more_outages=outages)
    first, second = mgr.summary().link_losses
    newest = mgr.drain_link_events()  # 4 queued, nobody drained: the oldest start is gone
    assert [e.to_dict() for e in newest[1:]] == [
        {**second, "t_restored": None, "silence_s": None, "state_restored": None},
        second,
    ]
    assert newest[0].to_dict() == first
    assert len(link.texts) == 2


# --- command scope, heartbeat ------------------------------------------------------------------


def test_every_command_carries_the_mission_id_and_the_attempt_under_way():
    mgr, world, link, _ = run([Attempt("retry", 5.0), Attempt("grasp", 8.0)])
    assert mgr.mission_id == MISSION_ID
    starts = [m for _, m, _ in link.of_type(StartMission)]
    aborts = [m for _, m, _ in link.of_type(AbortMission)]
    assert {(m.mission_id, m.attempt) for m in starts} == {(MISSION_ID, 1), (MISSION_ID, 2)}
    assert {(m.mission_id, m.attempt, m.reason) for m in aborts} == {
        (MISSION_ID, 1, "retry_request:unstable")
    }
    assert mgr.summary().to_dict()["mission_id"] == MISSION_ID


def test_without_a_mission_id_the_drone_draws_a_random_one():
    world = FakeWorld(np.random.default_rng(0))
    ids = {
        MissionManager(
            world, world, FakeDetector(world), FakeLinkRobot(world, []), DROP_XY
        ).mission_id
        for _ in range(3)
    }
    assert len(ids) == 3 and all(1 <= i < 2**24 for i in ids)


def test_the_drone_ticks_its_link_every_step():
    mgr, world, link, trace = run([Attempt("grasp", 8.0)])
    assert link.ticks == len(trace)


def _inject(at_s: float, *messages):
    """An on_tick hook: the messages arrive at_s after the first StartMission was sent."""
    state = {"done": False}

    def hook(t, world, mgr):
        starts = mgr.times["start_sent"]
        if starts and not state["done"] and t >= starts[-1] + at_s:
            mgr.link._queue.extend(messages)
            state["done"] = True

    return hook


def test_reports_of_another_mission_or_attempt_are_ignored_and_counted():
    stale = (
        GraspConfirmed(815, 1),  # another mission
        GraspConfirmed(MISSION_ID, 0),  # unscoped / no attempt
        RetryRequest(RetryReason.UNSTABLE, MISSION_ID, 2),  # an attempt not begun
        GraspConfirmed(),
    )
    mgr, world, link, _ = run([Attempt("grasp", 8.0)], on_tick=_inject(2.0, *stale))
    s = mgr.summary()
    assert s.ignored_commands == {"RetryRequest": 1, "GraspConfirmed": 3}
    t_grasp = next(t for t, m in link.received if m == GraspConfirmed(MISSION_ID, 1))
    assert s.times["grasp_confirmed"] == (t_grasp,)  # only the robot's real report lifted
    assert s.outcome is Outcome.SUCCESS and s.attempts == 1 and s.retries == 0


def test_a_late_grasp_confirmation_of_the_previous_attempt_does_not_lift():
    late = GraspConfirmed(MISSION_ID, 1)
    hook = _inject(0.5, late)

    def second_ground_only(t, world, mgr):
        if mgr.attempt == 2:
            hook(t, world, mgr)

    mgr, world, link, _ = run(
        [Attempt("retry", 5.0), Attempt("grasp", 8.0)], on_tick=second_ground_only
    )
    s = mgr.summary()
    assert s.ignored_commands["GraspConfirmed"] == 1
    t_second_start = s.times["start_sent"][-1]
    assert s.times["grasp_confirmed"][0] > t_second_start + 8.0 - 2 * DT
    assert s.outcome is Outcome.SUCCESS and s.attempts == 2


# --- ground phase slack, faults ---------------------------------------------------------------


def test_deck_falling_away_gets_more_slack():
    state = {}

    def deck(t, world, mgr):
        if mgr.phase is Phase.GROUND and "t" not in state:
            state["t"] = t
            state["paid"] = world.paid_out
        if "t" in state and t > state["t"] + 2.0:
            world.ground_drop = 0.6  # the deck sinks 0.6 m, more than the 0.4 m slack
        if "t" in state and t > state["t"] + 15.0 and "slack" not in state:
            state["slack"] = -world.robot_clearance()  # line beyond ground contact

    mgr, *_ = run([Attempt("grasp", 20.0)], on_tick=deck)
    assert state["slack"] == pytest.approx(0.4, abs=0.05)  # the full slack margin restored
    assert mgr.summary().outcome is Outcome.SUCCESS


def test_overload_stops_the_winch():
    def snag(t, world, mgr):
        if mgr.phase is Phase.LIFT:
            world.m_robot = 8.0  # robot snagged under something while lifting

    mgr, world, *_ = run([Attempt("grasp", 4.0)], on_tick=snag, physical_check=False)
    assert mgr.outcome is Outcome.TETHER_FAULT and not mgr.claimed_success
    assert world.commands[-1] == 0.0


def test_no_winch_readings_is_a_fault():
    class DeadWinch:
        def set_line_speed(self, speed_mps: float) -> None:
            self.last = speed_mps

        def read(self):
            return None

    world = FakeWorld(np.random.default_rng(0))
    winch = DeadWinch()
    link = FakeLinkRobot(world, [Attempt("idle")])
    mgr = MissionManager(winch, world, FakeDetector(world), link, drop_xy=DROP_XY)
    for k in range(40):
        mgr.step(k * DT)
    assert mgr.outcome is Outcome.WINCH_FAULT and winch.last == 0.0


# --- timers, summary, where the drone watches from ------------------------------------------


def test_dwell_needs_the_condition_held_continuously():
    # The manager's phase timers rely on this.
    d = Dwell(0.5)
    assert not d.update(0.0, True) and not d.update(0.4, True) and d.update(0.5, True)
    assert not d.update(0.6, False) and not d.update(1.0, True)


def test_drone_watches_from_between_the_drop_point_and_the_target():
    seen: list[tuple[str, np.ndarray]] = []
    run(
        [Attempt("grasp", 8.0)], on_tick=lambda t, w, m: seen.append((m.phase.value, w.goal.copy()))
    )
    ground_goals = {tuple(np.round(g, 6)) for phase, g in seen if phase == "ground"}
    mid = ((DROP_XY[0] + TARGET_XY[0]) / 2, (DROP_XY[1] + TARGET_XY[1]) / 2)
    assert len(ground_goals) == 1
    (goal,) = ground_goals
    assert goal[:2] == pytest.approx(mid)


def test_ground_watch_fraction_zero_stays_over_the_drop_point():
    seen: list[tuple[str, np.ndarray]] = []
    run(
        [Attempt("grasp", 8.0)],
        params=DroneMissionParams(ground_watch_fraction=0.0),
        on_tick=lambda t, w, m: seen.append((m.phase.value, w.goal.copy())),
    )
    goals = [g for phase, g in seen if phase == "ground"]
    assert all(g[:2] == pytest.approx(DROP_XY) for g in goals)


def test_every_phase_but_the_terminal_ones_has_a_handler():
    world = FakeWorld(np.random.default_rng(0))
    mgr = MissionManager(world, world, FakeDetector(world), FakeLinkRobot(world, []), DROP_XY)
    handlers = mgr._phase_handlers()
    assert set(handlers) == set(Phase) - set(TERMINAL)
    assert all(handler.__name__ == f"_on_{phase.value}" for phase, handler in handlers.items())


def test_summary_is_typed_and_its_dict_is_plain_report_data():
    mgr, *_ = run([Attempt("retry", 5.0), Attempt("grasp", 8.0)])
    s = mgr.summary()
    assert isinstance(s, MissionSummary)
    assert s.state is Phase.SUCCEEDED and s.outcome is Outcome.SUCCESS
    assert s.first_descent_start_t == s.times["descent_start"][0]
    assert s.robot_mass_est_kg == s.hanging_load_n / GRAVITY_MPS2
    d = s.to_dict()
    assert d["state"] == "succeeded" and d["outcome"] == "success"
    assert d["attempts"] == 2 and d["retries"] == 1
    assert d["retry_reasons"] == ["retry_request:unstable"]
    assert d["drop_points"][0] == [0.0, 0.0]
    assert d["transitions"] == mgr.transitions
    assert json.loads(json.dumps(d)) == d


# --- flight control (an autopilot that can say it does not follow us) -------------------------


class SupervisedWorld(FakeWorld):
    """FakeWorld whose autopilot reports status(); `takeovers` are (from, to) times."""

    takeovers: list[tuple[float, float]] = []

    def status(self):
        from spibot.devices import FlightStatus

        taken = any(a <= self.t < b for a, b in self.takeovers)
        reason = "operator mode LOITER" if taken else None
        return FlightStatus(self.t, "LOITER" if taken else "GUIDED", True, not taken, reason, 0.1)


def run_supervised(takeovers, script, **kw):
    SupervisedWorld.takeovers = takeovers
    original = globals()["FakeWorld"]
    globals()["FakeWorld"] = SupervisedWorld
    try:
        return run(script, **kw)
    finally:
        globals()["FakeWorld"] = original


def test_a_short_takeover_holds_the_winch_then_the_mission_goes_on():
    held = []

    def watch(t, world, mgr):
        if 20.0 <= t < 24.0:
            held.append(world.cmd)

    mgr, world, link, trace = run_supervised([(20.0, 24.0)], [Attempt("grasp")], on_tick=watch)
    assert held and all(c == 0.0 for c in held)
    assert mgr.outcome is Outcome.SUCCESS


def test_a_long_takeover_gives_the_mission_up_and_reels_in():
    mgr, world, link, trace = run_supervised([(20.0, 1e9)], [Attempt("grasp", after_s=60.0)])
    assert mgr.outcome is Outcome.FLIGHT_CONTROL_LOST
    gave_up = [c for c in mgr.transitions if c["to"] == "abort_stow"]
    assert gave_up and gave_up[0]["t"] == pytest.approx(30.0, abs=0.1)
    assert "operator mode LOITER" in gave_up[0]["reason"]
    aborts = link.of_type(AbortMission)
    assert aborts and aborts[0][1].reason == "flight_control_lost"
    assert world.paid_out < 0.05  # reeled back in while someone else flies


# --- the robot's word on a case knocked out at the stop ---------------------------------------


def _drop_at_the_stop(attempt: int = 1):
    """An on_tick hook: on attempt `attempt`, at the stop, the case falls and the robot says so."""
    state = {"done": False}

    def hook(t, world, mgr):
        at_stop = mgr.phase.value == "stow" and world.paid_out < 0.02
        if at_stop and mgr.attempt == attempt and not state["done"]:
            world.holding_target = False
            mgr.link._queue.append(RetryRequest(RetryReason.TARGET_DROPPED, MISSION_ID, attempt))
            state["done"] = True
            state["t"] = t

    return hook, state


def test_success_is_claimed_only_after_the_confirmation_wait_at_the_stop():
    arrivals = []

    def watch(t, world, mgr):
        if mgr.phase.value == "stow" and world.paid_out < 0.02 and not arrivals:
            arrivals.append(t)

    mgr, world, _, _ = run([Attempt("grasp", 8.0)], on_tick=watch)
    s = mgr.summary()
    assert s.outcome is Outcome.SUCCESS
    succeeded = next(tr["t"] for tr in s.transitions if tr["to"] == "succeeded")
    assert succeeded - arrivals[0] >= DroneMissionParams().stow_confirm_s - 0.05


def test_a_case_the_robot_lost_at_the_stop_is_not_claimed_and_the_drone_tries_again():
    hook, dropped = _drop_at_the_stop(attempt=1)
    mgr, world, link, _ = run([Attempt("grasp", 8.0), Attempt("grasp", 8.0)], on_tick=hook)
    s = mgr.summary()
    assert dropped["done"]
    assert s.retry_reasons[0] == "target_dropped:robot"
    t_retract = next(tr["t"] for tr in s.transitions if tr["reason"] == "target_dropped:robot")
    assert t_retract - dropped["t"] < 0.1  # acted on at once, not at the end of the wait
    # the second attempt grasps, and that one is claimed (truth: held and stowed)
    assert s.outcome is Outcome.SUCCESS and s.attempts == 2 and s.claimed_success
    assert world.holding_target and world.paid_out < 0.02


def test_a_lost_case_on_the_last_attempt_ends_unclaimed():
    hook, _ = _drop_at_the_stop(attempt=1)
    params = DroneMissionParams(max_attempts=1)
    mgr, _, _, _ = run([Attempt("grasp", 8.0)], params=params, on_tick=hook)
    s = mgr.summary()
    assert s.outcome is Outcome.GAVE_UP_ATTEMPTS and s.claimed_success is False


# --- the stow seated by the winch's load, not the encoder ----------------------------------------


def test_a_healthy_stow_parks_at_the_encoder_length_and_reports_no_fault():
    mgr, world, _, trace = run([Attempt("grasp", 8.0)])
    s = mgr.summary()
    assert s.outcome is Outcome.SUCCESS and s.claimed_success
    # never reeled past the stowed length into the cradle (a seat would end below 0)
    assert min(paid for _, _, paid in trace) >= 0.0 and world.paid_out < 0.02
    assert mgr.fault_watch.detected == []


def test_a_slipping_drum_is_reported_and_the_robot_is_reeled_up_to_the_cradle():
    mgr, world, _, _ = run([Attempt("grasp", 8.0)], slip_mps=0.02)
    s = mgr.summary()
    assert world.slipped > 0.3  # the encoder's stowed length left the robot far below
    assert s.outcome is Outcome.SUCCESS and s.claimed_success
    assert world.paid_out < 0.0  # truth: in the cradle
    assert [(f.device, f.kind) for f in mgr.fault_watch.detected] == [("winch", "slip")]
    touchdown = mgr.summary().times["touchdown"][0]
    assert mgr.fault_watch.detected[0].t == pytest.approx(touchdown)  # seen on the way down


def test_a_robot_pulled_out_of_the_stop_gets_the_whole_confirmation_again():
    # A tilting drone squeezing the stowed robot back-drives the winch: the line runs out
    # of the stop, and the confirmation wait starts again once the robot is back.
    events: dict = {}

    def pull_out(t, world, mgr):
        at_stop = mgr.phase.value == "stow" and world.paid_out < 0.02
        if at_stop and "arrived" not in events:
            events["arrived"] = t
        elif "arrived" in events and "pulled" not in events and t > events["arrived"] + 2.0:
            world.paid_out = 0.06
            events["pulled"] = t
        elif "pulled" in events and at_stop and "back" not in events:
            events["back"] = t

    mgr, _, _, _ = run([Attempt("grasp", 8.0)], on_tick=pull_out)
    s = mgr.summary()
    assert s.outcome is Outcome.SUCCESS
    succeeded = next(tr["t"] for tr in s.transitions if tr["to"] == "succeeded")
    assert succeeded - events["back"] >= DroneMissionParams().stow_confirm_s - 0.05
