"""The robot's fault watch on scripted inputs: each fault once, in time; none when healthy."""

import numpy as np

from spibot.core.estimation.estimator import MissionStateEstimator
from spibot.devices import ForceReading, ImuReading
from spibot.robot.fault_watch import RobotFaultWatch


def imu(t):
    return ImuReading(t=t, accel_mps2=(0.0, 0.0, 9.81), gyro_radps=(0.001 * t, 0.0, 0.0))


def feed(est, t, with_imu=True):
    if with_imu:
        est.on_imu(imu(t))
    est.on_force(ForceReading(t=t, adc_counts=9000 + int(t * 50) % 7))
    est.state(t)


def test_healthy_servos_and_imu_report_nothing():
    est, watch = MissionStateEstimator(), RobotFaultWatch()
    q = np.zeros(12)
    for k in range(300):
        t = k * 0.02
        feed(est, t)
        watch.update(t, est, q + 0.1 * np.sin(t), q, tracking_expected=True)
    assert [(r.device, r.kind) for r in watch.detected] == []


def test_imu_silence_bus_silence_and_a_dead_servo_are_reported_once():
    est, watch = MissionStateEstimator(), RobotFaultWatch()
    q = np.zeros(12)
    for k in range(300):
        t = k * 0.02
        feed(est, t, with_imu=t < 3.0)
        reads = q.copy()
        reads[2:4] = np.nan  # the lm servos do not answer
        watch.update(t, est, None if t > 4.0 else reads, q, tracking_expected=True)
    found = {(r.device, r.kind): r.t for r in watch.detected}
    assert found[("servo:lm", "no_reply")] <= 1.6
    assert 3.0 < found[("imu", "dead")] <= 3.3
    assert 4.4 < found[("servo_bus", "silent")] <= 4.6
    assert len(watch.detected) == 3 and watch.bus_silent(6.0)


def test_a_leg_that_does_not_follow_is_reported_after_the_dwell():
    est, watch = MissionStateEstimator(), RobotFaultWatch()
    cmd = np.zeros(12)
    for k in range(200):
        t = k * 0.02
        feed(est, t)
        meas = cmd.copy()
        meas[0] = 0.6 if t > 2.0 else 0.0  # lf coxa jammed away from its command
        watch.update(t, est, meas, cmd, tracking_expected=True)
    (report,) = watch.detected
    assert report.device == "servo:lf" and report.kind == "not_following"
    assert 3.0 <= report.t <= 3.2


def test_a_sagging_supply_is_reported_once_after_three_low_readings_in_a_second():
    watch = RobotFaultWatch()
    for k in range(100):
        t = 1.0 + k * 0.02
        volts = 8.5 if k in (10, 40, 70) else 11.2  # three dips, too far apart
        assert watch.supply(t, volts) == []
    assert not watch.supply_sags
    found = [r for k in range(5) for r in watch.supply(4.0 + k * 0.02, 8.5 if k < 3 else None)]
    assert [(r.device, r.kind) for r in found] == [("battery", "sag")]
    assert watch.supply_sags and watch.supply(5.0, 8.0) == []  # once
