"""Target tracking: latency compensation, dead reckoning through occlusion, outlier gating."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from spibot.core.angles import wrap_angle
from spibot.core.estimation.target_tracker import TargetTracker, TrackerParams
from spibot.core.messages import TargetPose


class World:
    """A robot walking on a flat deck with a static target; the tracker is fed like onboard."""

    def __init__(self, target=(1.0, 0.3), params=None, gyro_bias=0.0, seed=0):
        self.tr = TargetTracker(params or TrackerParams())
        self.target = np.array(target, dtype=float)
        self.x = self.y = self.yaw = 0.0
        self.t = 0.0
        self.v = self.w = 0.0
        self.bias = gyro_bias
        self.rng = np.random.default_rng(seed)
        self.history = []  # true poses, for latency
        self.tr.on_motion_command(0.0, 0.0, 0.0)

    def command(self, v, w):
        self.v, self.w = v, w
        self.tr.on_motion_command(self.t, v, w)

    def body_of_target(self, pose):
        x, y, yaw = pose
        dx, dy = self.target - (x, y)
        c, s = math.cos(yaw), math.sin(yaw)
        return c * dx + s * dy, -s * dx + c * dy

    def step(self, dt=0.01, real_speed_factor=1.0):
        self.history.append((self.t, (self.x, self.y, self.yaw)))
        ds = self.v * real_speed_factor * dt
        self.x += ds * math.cos(self.yaw + 0.5 * self.w * dt)
        self.y += ds * math.sin(self.yaw + 0.5 * self.w * dt)
        self.yaw += self.w * dt
        self.t = round(self.t + dt, 9)
        self.tr.on_yaw_rate(self.t, self.w + self.bias + self.rng.normal(0, 0.002))

    def observe(self, latency=0.15, noise=0.0, offset=(0.0, 0.0)):
        tc = self.t - latency
        pose = min(self.history, key=lambda h: abs(h[0] - tc))[1] if self.history else (0, 0, 0)
        bx, by = self.body_of_target(pose)
        p = TargetPose(
            tc,
            bx + self.rng.normal(0, noise) + offset[0],
            by + self.rng.normal(0, noise) + offset[1],
            0.0,
        )
        return self.tr.on_target_pose(p, self.t)

    def truth(self):
        bx, by = self.body_of_target((self.x, self.y, self.yaw))
        return math.hypot(bx, by), math.atan2(by, bx)

    def run(self, seconds, observe_every=None, real_speed_factor=1.0, **obs):
        for k in range(int(round(seconds / 0.01))):
            self.step(real_speed_factor=real_speed_factor)
            if observe_every and k % observe_every == 0:
                self.observe(**obs)


def test_static_poses_give_distance_and_heading():
    w = World(target=(0.8, 0.4))
    w.run(2.0, observe_every=7, noise=0.03)
    d, h = w.tr.relative(w.t)
    dt, ht = w.truth()
    assert abs(d - dt) < 0.04 and abs(h - ht) < 0.05
    assert w.tr.pose_fresh(w.t)


def test_dead_reckoning_while_occluded_walking_straight():
    w = World(target=(1.0, 0.0), params=TrackerParams(speed_efficiency=1.0))
    w.run(1.0, observe_every=7, latency=0.2)
    d0, _ = w.tr.relative(w.t)
    sigma0 = w.tr.sigma_m(w.t)
    w.command(0.2, 0.0)
    w.run(2.0)  # no observations: occluded
    w.command(0.0, 0.0)
    d1, h1 = w.tr.relative(w.t)
    assert abs((d0 - d1) - 0.4) < 0.01  # 0.2 m/s for 2 s = 0.4 m closer
    assert abs(h1) < 0.02
    assert not w.tr.pose_fresh(w.t)
    assert w.tr.pose_age_s(w.t) > 2.0
    assert w.tr.sigma_m(w.t) > sigma0  # uncertainty grows with the distance walked
    assert not w.tr.lost(w.t)
    w.run(3.5)
    assert w.tr.lost(w.t)


def test_speed_efficiency_is_applied_and_fresh_poses_correct_slip():
    w = World(target=(1.0, 0.0))  # default efficiency 0.9
    w.run(1.0, observe_every=7)
    w.command(0.2, 0.0)
    w.run(2.0)  # the robot really moves at 100 %
    d, _ = w.tr.relative(w.t)
    assert abs(d - (1.0 - 0.36)) < 0.01  # dead reckoning believes 0.9 x 0.4 m
    w.command(0.0, 0.0)
    w.run(2.0, observe_every=7, noise=0.02)
    d, _ = w.tr.relative(w.t)
    assert abs(d - w.truth()[0]) < 0.03  # the drone's poses bring it back


def test_latency_compensated_while_turning():
    w = World(target=(1.0, 0.0))
    w.command(0.0, 0.5)
    w.run(1.0)
    # a pose captured 200 ms ago, when the target was at some bearing; the robot kept turning
    w.observe(latency=0.2)
    d, h = w.tr.relative(w.t)
    _, ht = w.truth()
    assert abs(h - ht) < 0.01
    naive = math.atan2(*reversed(w.body_of_target(w.history[-20][1])))  # uncompensated
    assert abs(naive - ht) > 0.09  # ~0.5 rad/s x 0.2 s = 0.1 rad would have been lost


def test_outliers_rejected_and_counted():
    w = World(target=(1.0, -0.2), seed=5)
    w.run(1.0, observe_every=7, noise=0.02)
    before = w.tr.relative(w.t)
    for _ in range(4):  # a few wild detections (a wrong blob) interleaved with good ones
        w.step()
        assert not w.observe(offset=(0.8, -0.6))
        w.run(0.07, observe_every=7, noise=0.02)
    after = w.tr.relative(w.t)
    assert w.tr.n_rejected == 4
    assert abs(after[0] - before[0]) < 0.03 and abs(after[1] - before[1]) < 0.05


def test_consistent_jump_reinitialises():
    w = World(target=(1.0, 0.0))
    w.run(0.5, observe_every=7)
    w.target = np.array([1.6, 0.5])  # the first fixes were wrong; the real target is here
    w.run(1.0, observe_every=7)
    d, _ = w.tr.relative(w.t)
    assert w.tr.n_reinit == 1 and abs(d - w.truth()[0]) < 0.03


def test_too_old_and_future_poses_refused():
    w = World()
    w.run(3.0)
    assert not w.tr.on_target_pose(TargetPose(w.t - 2.5, 1.0, 0.0, 0.0), w.t)
    assert not w.tr.on_target_pose(TargetPose(w.t + 0.5, 1.0, 0.0, 0.0), w.t)
    assert w.tr.n_too_old == 2


def test_gyro_bias_learnt_while_still_keeps_heading():
    w = World(target=(1.0, 0.0), gyro_bias=0.03)
    w.run(20.0)  # standing still: bias is learnt
    assert abs(w.tr.gyro_bias - 0.03) < 0.005
    w.observe(latency=0.1)
    w.run(3.0)  # occluded, still
    _, h = w.tr.relative(w.t)
    assert abs(h) < 0.01


def test_commanded_yaw_rate_used_when_gyro_is_missing():
    tr = TargetTracker(TrackerParams(yaw_efficiency=1.0))
    tr.on_motion_command(0.0, 0.0, 0.0)
    tr.on_target_pose(TargetPose(0.0, 1.0, 0.0, 0.0), 0.0)
    tr.on_motion_command(0.0, 0.0, 0.4)
    tr.on_motion_command(1.0, 0.0, 0.0)
    _, h = tr.relative(1.0)
    assert abs(h + 0.4) < 1e-6


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(-3, 3),
    y=st.floats(-3, 3),
    v=st.floats(-0.3, 0.3),
    w=st.floats(-1.5, 1.5),
    t_walk=st.floats(0, 10),
)
def test_heading_in_range_and_distance_nonnegative(x, y, v, w, t_walk):
    tr = TargetTracker()
    tr.on_motion_command(0.0, 0.0, 0.0)
    tr.on_target_pose(TargetPose(0.0, x, y, 0.0), 0.1)
    tr.on_motion_command(0.1, v, w)
    d, h = tr.relative(0.1 + t_walk)
    assert d >= 0.0 and -math.pi < h <= math.pi
    assert math.isfinite(d) and math.isfinite(h)


@given(st.floats(-1e4, 1e4))
def test_wrap_angle_range(a):
    r = wrap_angle(a)
    assert -math.pi < r <= math.pi
    assert abs(math.sin(r) - math.sin(a)) < 1e-6 and abs(math.cos(r) - math.cos(a)) < 1e-6
