"""Tilt from the IMU and the instability rule: a rolling deck never trips it, a real tilt does."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from spibot.core.estimation.tilt import TiltEstimator
from spibot.devices import ImuReading

G = 9.81


def rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def imu_samples(
    attitude,
    position,
    t_end,
    rng,
    rate=100.0,
    acc_noise=0.05,
    gyro_noise=0.005,
    gyro_bias=(0.02, -0.015, 0.01),
    vibration=0.0,
):
    """MPU6050-like samples of a rigid body: attitude(t) -> R (body to world), position(t).

    Specific force f = R^T (p'' + g_up); gyro = body rate; both with noise and bias.
    Yields (reading, true_tilt).
    """
    h = 1e-3
    bias = np.asarray(gyro_bias)
    for k in range(int(t_end * rate)):
        t = k / rate
        r = attitude(t)
        acc = (position(t + h) - 2 * position(t) + position(t - h)) / h**2
        f = r.T @ (acc + np.array([0, 0, G]))
        if vibration:
            f = f + vibration * np.array(
                [math.sin(2 * math.pi * 2 * t), 0, math.sin(4 * math.pi * 2 * t)]
            )
        w_skew = r.T @ (attitude(t + h) - attitude(t - h)) / (2 * h)
        w = np.array([w_skew[2, 1], w_skew[0, 2], w_skew[1, 0]])
        f = f + rng.normal(0, acc_noise, 3)
        w = w + bias + rng.normal(0, gyro_noise, 3)
        yield ImuReading(t, tuple(f), tuple(w)), math.acos(max(-1.0, min(1.0, r[2, 2])))


def deck(roll_deg=10.0, roll_T=6.0, pitch_deg=5.0, pitch_T=7.0, heave=0.5, height=2.0):
    """A rolling, pitching, heaving deck; the robot stands `height` above the roll centre."""

    def attitude(t):
        return rx(math.radians(roll_deg) * math.sin(2 * math.pi * t / roll_T)) @ ry(
            math.radians(pitch_deg) * math.sin(2 * math.pi * t / pitch_T + 1.0)
        )

    def position(t):
        z = heave * math.sin(2 * math.pi * t / 5.0 + 0.3)
        return attitude(t) @ np.array([0.0, 0.0, height]) + np.array([0.0, 0.0, z])

    return attitude, position


def still(t):
    return np.zeros(3)


def test_rolling_deck_never_trips_unstable():
    est = TiltEstimator(math.radians(30))
    att, pos = deck()
    worst_err = 0.0
    for reading, true_tilt in imu_samples(att, pos, 60.0, np.random.default_rng(1), vibration=0.8):
        est.on_imu(reading)
        assert not est.unstable(reading.t)
        if reading.t > 5.0:
            worst_err = max(worst_err, abs(est.tilt_rad - true_tilt))
    assert worst_err < math.radians(6)


def test_stronger_sea_still_does_not_trip():
    est = TiltEstimator(math.radians(25))
    att, pos = deck(roll_deg=12, roll_T=4.0, pitch_deg=6, pitch_T=5.0, heave=1.0, height=3.0)
    for reading, _ in imu_samples(att, pos, 40.0, np.random.default_rng(2), vibration=1.0):
        est.on_imu(reading)
        assert not est.unstable(reading.t)


def tip_over(angle_deg, t_start, ramp_s, hold_s):
    a = math.radians(angle_deg)

    def attitude(t):
        up = min(max((t - t_start) / ramp_s, 0.0), 1.0)
        down = min(max((t - t_start - ramp_s - hold_s) / ramp_s, 0.0), 1.0)  # back upright
        return rx(a * (up - down))

    return attitude


def run(attitude, t_end, seed=3):
    est = TiltEstimator(math.radians(30))
    trace = []
    for reading, _ in imu_samples(attitude, still, t_end, np.random.default_rng(seed)):
        est.on_imu(reading)
        trace.append((reading.t, est.tilt_rad, est.unstable(reading.t)))
    return est, trace


def test_forty_degrees_held_for_one_second_trips():
    _, trace = run(tip_over(40, 2.0, 0.3, 1.0), 3.5)
    trips = [t for t, _, u in trace if u]
    assert trips, "a 40 deg tilt held for 1 s must trip"
    assert 2.3 + 0.5 < trips[0] <= 3.3  # after the persistence, within the hold
    held = [tilt for t, tilt, _ in trace if 2.5 < t < 3.3]
    assert all(abs(x - math.radians(40)) < math.radians(3) for x in held)


def test_short_tilt_spike_does_not_trip():
    _, trace = run(tip_over(40, 2.0, 0.1, 0.3), 4.0)
    assert not any(u for _, _, u in trace)


def test_capsize_trips_quickly():
    _, trace = run(tip_over(180, 1.0, 0.4, 5.0), 2.0)
    trips = [t for t, _, u in trace if u]
    assert trips and trips[0] < 1.6


def test_gyro_bias_is_learnt_and_tilt_does_not_drift():
    est = TiltEstimator()
    for reading, _ in imu_samples(
        lambda t: np.eye(3), still, 60.0, np.random.default_rng(4), gyro_bias=(0.05, -0.04, 0.0)
    ):
        est.on_imu(reading)
    assert est.tilt_rad < math.radians(1.5)
    assert abs(est.gyro_bias[0] - 0.05) < 0.01 and abs(est.gyro_bias[1] + 0.04) < 0.01


@settings(max_examples=15, deadline=None)
@given(roll=st.floats(-1.4, 1.4), pitch=st.floats(-1.4, 1.4), seed=st.integers(0, 2**31))
def test_static_tilt_converges_to_truth(roll, pitch, seed):
    r = rx(roll) @ ry(pitch)
    est = TiltEstimator()
    for reading, _ in imu_samples(lambda t: r, still, 6.0, np.random.default_rng(seed)):
        est.on_imu(reading)
        assert 0.0 <= est.tilt_rad <= math.pi
    assert abs(est.tilt_rad - math.acos(r[2, 2])) < math.radians(1.5)
