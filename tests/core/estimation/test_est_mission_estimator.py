"""MissionStateEstimator end to end on scripted readings: the whole ground phase and failures."""

import json
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from spibot.core.estimation import LoadState, MissionEvent, MissionStateEstimator
from spibot.core.messages import RetryReason, RetryRequest, StartMission, TargetPose
from spibot.devices import ForceReading, ImuReading, RangeReading

G = 9.81
STAND = 0.15  # sensor height above ground when standing (m)
CASE_H, CASE_L, CASE_W = 0.098, 0.214, 0.172
SENSOR_X = {"front": 0.08, "rear": -0.08}


class Script:
    """A scripted robot: hangs, touches down at t_land, walks to the target when started.

    fsr: "ok" | "dead" (no readings) | "stuck" (frozen at its value from t_fail on)
    range_dead: sensors that never echo. tilt_at: (t, deg) a tilt held from t on.
    """

    def __init__(
        self,
        seed=0,
        fsr="ok",
        t_fail=1.5,
        range_dead=(),
        tilt_at=None,
        t_land=3.0,
        t_start=3.6,
        target=(1.0, 0.08),
    ):
        self.rng = np.random.default_rng(seed)
        self.est = MissionStateEstimator()
        self.fsr, self.t_fail, self.range_dead, self.tilt_at = fsr, t_fail, range_dead, tilt_at
        self.t_land, self.t_start = t_land, t_start
        self.target = np.array(target)
        self.x = self.y = self.yaw = 0.0
        self.v = self.w = 0.0
        self.stuck_code = None
        self.hist = []
        self.trace = []
        self.next_range = {"front": 0.0, "rear": 0.0625}
        self.lifted_at = None

    def landed_true(self, t):
        return self.t_land <= t and (self.lifted_at is None or t < self.lifted_at)

    def case_under(self, name):
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        px = self.x + c * SENSOR_X[name] - self.target[0]
        py = self.y + s * SENSOR_X[name] - self.target[1]
        return abs(px) <= CASE_L / 2 and abs(py) <= CASE_W / 2

    def range_truth(self, name, t):
        if not self.landed_true(t):
            return max(2.3 - 0.7 * t, 0.3) if self.lifted_at is None else 0.6
        return STAND - CASE_H if self.case_under(name) else STAND

    def tick(self, t):
        est, rng = self.est, self.rng
        k = round(t * 100)
        # IMU 100 Hz: hanging swing before touchdown, standing (or tilted) after
        tilt = tilt_rate = 0.0
        if self.tilt_at and t >= self.tilt_at[0]:
            tilt = math.radians(self.tilt_at[1]) * min(1.0, (t - self.tilt_at[0]) / 0.3)
            if t - self.tilt_at[0] < 0.3:
                tilt_rate = math.radians(self.tilt_at[1]) / 0.3
        swing = 0.0 if self.landed_true(t) else 0.08 * math.sin(2 * math.pi * 0.35 * t)
        swing += tilt_rate
        acc = (0.0, G * math.sin(tilt), G * math.cos(tilt))
        gyro = (swing, 0.0, self.w)
        est.on_imu(
            ImuReading(
                t,
                tuple(np.add(acc, rng.normal(0, 0.05, 3))),
                tuple(np.add(gyro, rng.normal(0, 0.003, 3) + 0.01)),
            )
        )
        # FSR 50 Hz
        if k % 2 == 0 and self.fsr != "dead":
            load = 20000 if not self.landed_true(t) else 30
            if self.lifted_at is not None and t >= self.lifted_at:
                load = 21500
            code = int(load + rng.normal(0, 60 if load > 1000 else 3))
            if self.fsr == "stuck" and t >= self.t_fail:
                self.stuck_code = self.stuck_code or code
                code = self.stuck_code
            est.on_force(ForceReading(t, code))
        # HC-SR04s in turn, 8 Hz each
        for name, tf in self.next_range.items():
            if tf <= t + 1e-9:
                self.next_range[name] = tf + 0.125
                d = (
                    None
                    if name in self.range_dead or rng.random() < 0.05
                    else round(self.range_truth(name, t) + rng.normal(0, 0.003), 4)
                )
                est.on_range(RangeReading(t, name, d))
        # drone poses at 10 Hz, 150 ms latency, occluded when close, robot frame
        self.hist.append((t, self.x, self.y, self.yaw))
        if k % 10 == 0 and t > 0.5:
            tc = t - 0.15
            _, x, y, yaw = min(self.hist[-30:], key=lambda h: abs(h[0] - tc))
            dx, dy = self.target - (x, y)
            bx = math.cos(yaw) * dx + math.sin(yaw) * dy
            by = -math.sin(yaw) * dx + math.cos(yaw) * dy
            if math.hypot(bx, by) > 0.35:
                est.on_target_pose(
                    TargetPose(tc, bx + rng.normal(0, 0.03), by + rng.normal(0, 0.03), 0.0), t
                )
        if abs(t - self.t_start) < 0.005:
            est.on_event(StartMission(attempt=1), t)
        if k % 2 == 0:  # 50 Hz control tick
            s = est.state(t)
            self.trace.append((t, s))
            # a crude behaviour: walk to the target with heading hold, stop over it
            if s.mission_started and s.landed and not s.over_target and not s.unstable:
                self.v, self.w = 0.15, float(np.clip(1.5 * s.heading_error_rad, -0.6, 0.6))
            else:
                self.v, self.w = 0.0, 0.0
            est.on_motion_command(self.v, self.w, t)
        # world motion
        if self.landed_true(t):
            self.x += self.v * 0.95 * 0.01 * math.cos(self.yaw)
            self.y += self.v * 0.95 * 0.01 * math.sin(self.yaw)
            self.yaw += self.w * 0.01

    def run(self, t_end, t0=0.0):
        for k in range(round(t0 * 100), round(t_end * 100)):
            self.tick(k / 100)
        return self

    def first(self, pred):
        return next((t for t, s in self.trace if pred(s)), None)


def test_nominal_ground_phase():
    sc = Script(seed=1).run(14.0)
    est = sc.est
    t_landed = sc.first(lambda s: s.landed)
    assert t_landed is not None and sc.t_start <= t_landed < sc.t_start + 0.1
    assert not any(s.landed for t, s in sc.trace if t < sc.t_start)
    t_over = sc.first(lambda s: s.over_target)
    assert t_over is not None, est.status()
    # when declared over the target, the case really is under both sensors
    assert sc.case_under("front") and sc.case_under("rear")
    st_ = est.status()
    json.dumps(st_)
    assert st_["contact_source"] == "fsr" and st_["load_state"] == "slack"
    assert st_["ultrasonic"]["rule"] == "both"
    assert not st_["target"]["pose_fresh"]  # occluded at the end
    assert not st_["target_lost"]
    assert not any(s.unstable for _, s in sc.trace)
    # distance shrank while walking, and its estimate near the end is dead-reckoned
    d_start = next(s.distance_m for t, s in sc.trace if t > sc.t_start + 0.3)
    assert d_start > 0.8 and sc.trace[-1][1].distance_m < 0.15


def test_fsr_dead_falls_back_and_still_lands():
    sc = Script(seed=2, fsr="dead").run(8.0)
    st_ = sc.est.status()
    assert st_["load"]["health"] == "dead"
    assert st_["contact_source"] == "fallback"
    assert st_["fallback"]["landed"]
    t_landed = sc.first(lambda s: s.landed)
    assert t_landed is not None and t_landed < sc.t_start + 1.5


def test_fsr_stuck_falls_back_and_still_lands():
    sc = Script(seed=3, fsr="stuck", t_fail=1.5).run(8.0)
    st_ = sc.est.status()
    assert st_["load"]["health"] == "stuck"
    assert st_["contact_source"] == "fallback"
    assert sc.first(lambda s: s.landed) is not None


def test_one_ultrasonic_dead_still_finds_the_target():
    sc = Script(seed=4, range_dead=("rear",)).run(16.0)
    st_ = sc.est.status()
    assert st_["ultrasonic"]["rear"]["health"] == "dead"
    assert st_["ultrasonic"]["rule"] == "single:front"
    assert sc.first(lambda s: s.over_target) is not None
    assert sc.case_under("front")


def test_tilt_on_ground_latches_unstable_until_retry():
    sc = Script(seed=5, tilt_at=(6.0, 40.0)).run(7.5)
    t_un = sc.first(lambda s: s.unstable)
    assert t_un is not None and 6.9 < t_un < 7.3
    sc.est.on_event(RetryRequest(RetryReason.UNSTABLE), 7.5)
    s = sc.est.state(7.52)
    assert not s.mission_started and not s.unstable and not s.landed


def test_lift_off_with_target_ends_the_mission():
    sc = Script(seed=6).run(14.0)
    assert sc.first(lambda s: s.over_target) is not None
    sc.est.on_event(MissionEvent.GRASP_CONFIRMED, 14.0)
    sc.lifted_at = 14.0
    sc.run(17.0, t0=14.0)
    assert not sc.trace[-1][1].mission_started
    assert sc.est.load_state(17.0) == LoadState.HANGING_WITH_TARGET
    assert any(e[1] == "lift_off_detected" for e in sc.est.events)


def test_status_before_anything_is_serialisable():
    est = MissionStateEstimator()
    s = est.state(0.0)
    assert s.distance_m == est.p.unknown_distance_m and s.heading_error_rad == 0.0
    json.dumps(est.status(0.0))


reading = st.one_of(
    st.tuples(
        st.just("range"),
        st.sampled_from(["front", "rear"]),
        st.one_of(st.none(), st.floats(-1, 6, allow_nan=False)),
    ),
    st.tuples(st.just("force"), st.integers(-40000, 40000)),
    st.tuples(
        st.just("imu"), st.tuples(*[st.floats(-100, 100)] * 3), st.tuples(*[st.floats(-20, 20)] * 3)
    ),
    st.tuples(st.just("pose"), st.floats(-1.0, 0.5), st.floats(-5, 5), st.floats(-5, 5)),
    st.tuples(st.just("cmd"), st.floats(-0.3, 0.3), st.floats(-2, 2)),
    st.tuples(st.just("event"), st.sampled_from(list(MissionEvent))),
)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0.001, 0.3), reading), max_size=80))
def test_any_input_sequence_gives_a_valid_state(steps):
    est = MissionStateEstimator()
    t = 0.0
    for dt, (kind, *args) in steps:
        t += dt
        if kind == "range":
            est.on_range(RangeReading(t, args[0], args[1]))
        elif kind == "force":
            est.on_force(ForceReading(t, args[0]))
        elif kind == "imu":
            est.on_imu(ImuReading(t, args[0], args[1]))
        elif kind == "pose":
            est.on_target_pose(TargetPose(t + args[0], args[1], args[2], 0.0), t)
        elif kind == "cmd":
            est.on_motion_command(args[0], args[1], t)
        else:
            est.on_event(args[0], t)
        s = est.state(t)
        assert -math.pi < s.heading_error_rad <= math.pi
        assert s.distance_m >= 0.0 and math.isfinite(s.distance_m)
        assert not (s.landed and not s.mission_started)
    json.dumps(est.status(t))


def test_failed_grasp_is_unstable_until_the_next_start():
    # s_u = tilt OR a failed grasp, owned by the estimator (the runtime only reports the failure).
    est = MissionStateEstimator()
    assert not est.state(0.0).unstable
    est.on_grasp_failed(0.5)
    assert not est.state(0.6).unstable  # no mission running: nothing to retry
    est.on_event(StartMission(1), 1.0)
    assert not est.state(1.1).unstable
    est.on_grasp_failed(2.0)
    assert est.state(2.1).unstable
    est.on_event(StartMission(2), 3.0)
    assert not est.state(3.1).unstable  # a new attempt starts clean
