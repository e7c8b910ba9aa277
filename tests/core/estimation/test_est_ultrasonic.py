"""Over-target detection from the two HC-SR04s: voting, single-sensor fallback, health."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from spibot.core.estimation.ultrasonic import OverTargetDetector, RangeHealth, UltrasonicParams
from spibot.devices import RangeReading

BASE = 0.15  # sensor height above the ground while standing (m)
CASE = 0.098  # Pelican case height (m)


def run(detector, truth, t_end, rng, noise=0.003, dropout=0.05, moving=True, dead=(), stuck=()):
    """Fire front and rear in turn (8 Hz each), tick the detector at 50 Hz.

    truth(sensor, t) -> true distance; sensors in `dead` never echo, sensors in `stuck`
    repeat their first value. Returns the list of (t, over_target).
    """
    out = []
    next_fire = {"front": 0.0, "rear": 0.0625}
    stuck_val = {}
    t = 0.0
    while t < t_end:
        for name, tf in next_fire.items():
            if tf <= t:
                next_fire[name] = tf + 0.125
                if name in dead or rng.random() < dropout and name not in stuck:
                    d = None
                else:
                    d = round(truth(name, tf) + rng.normal(0, noise), 4)
                    if name in stuck:
                        d = stuck_val.setdefault(name, d)
                detector.on_range(RangeReading(tf, name, d), moving=moving)
        out.append((t, detector.update(t)))
        t = round(t + 0.02, 6)
    return out


def walk_over(t_front, t_rear):
    """The case comes under the front sensor at t_front and under the rear at t_rear."""

    def truth(name, t):
        start = t_front if name == "front" else t_rear
        return BASE - CASE if t >= start else BASE

    return truth


def first_true(trace):
    return next((t for t, v in trace if v), None)


def test_both_sensors_required_when_healthy():
    det = OverTargetDetector()
    det.start_baseline()
    trace = run(det, walk_over(3.0, 5.0), 7.0, np.random.default_rng(1))
    t_on = first_true(trace)
    assert t_on is not None and 5.0 < t_on < 5.8  # not when only the front saw it
    assert det.rule == "both"
    assert abs(det.sensors["front"].baseline_m - BASE) < 0.01


def test_one_sensor_dead_other_still_detects():
    det = OverTargetDetector()
    det.start_baseline()
    trace = run(det, walk_over(3.0, 3.0), 6.0, np.random.default_rng(2), dead=("rear",))
    assert det.sensors["rear"].health(6.0) == RangeHealth.DEAD
    assert det.status(6.0)["rear"]["health"] == "dead"
    assert det.rule == "single:front"
    t_on = first_true(trace)
    p = UltrasonicParams()
    # stricter rule: needs more votes and a dwell time, so it is later than a vote_on count
    assert t_on is not None and 3.0 + p.single_dwell_s < t_on < 4.5


def test_single_sensor_rule_rejects_a_short_blip():
    det = OverTargetDetector()
    det.start_baseline()

    def truth(name, t):  # case-like return for 3 readings only (spurious echoes)
        return BASE - CASE if 3.0 <= t < 3.3 else BASE

    trace = run(det, truth, 6.0, np.random.default_rng(3), dropout=0.0, dead=("rear",))
    assert first_true(trace) is None


def test_front_sensor_alone_waits_for_the_body_to_advance():
    p = UltrasonicParams()
    det = OverTargetDetector(p)
    det.start_baseline()
    rng = np.random.default_rng(8)
    speed = 0.1  # m/s, forward approach
    next_fire, t, t_on, travel_on = 0.0, 0.0, None, None
    while t < 6.0:
        if next_fire <= t:
            d = BASE - CASE if t >= 3.0 else BASE
            det.on_range(RangeReading(next_fire, "front", round(d + rng.normal(0, 0.003), 4)))
            next_fire += 0.125
        travel = speed * t
        if det.update(t, travel_m=travel) and t_on is None:
            t_on, travel_on = t, travel
        t = round(t + 0.02, 6)
    assert det.rule == "single:front"
    assert t_on is not None
    assert travel_on - speed * 3.0 >= p.single_front_advance_m - 1e-9


def test_stuck_sensor_detected_while_moving_and_other_takes_over():
    det = OverTargetDetector()
    det.start_baseline()
    trace = run(det, walk_over(3.0, 3.0), 6.0, np.random.default_rng(4), stuck=("front",))
    assert det.sensors["front"].health(6.0) == RangeHealth.STUCK
    assert det.rule == "single:rear"
    assert first_true(trace) is not None


def test_identical_values_while_standing_are_not_stuck():
    det = OverTargetDetector()
    det.start_baseline()
    run(det, walk_over(99, 99), 4.0, np.random.default_rng(5), moving=False, stuck=("front",))
    assert det.sensors["front"].health(4.0) == RangeHealth.OK


def test_out_of_range_readings_make_a_sensor_implausible():
    det = OverTargetDetector()
    det.start_baseline()

    def truth(name, t):
        return 5.5 if name == "rear" and t > 1.0 else BASE  # beyond 4 m: garbage

    run(det, truth, 3.0, np.random.default_rng(6), dropout=0.0)
    assert det.sensors["rear"].health(3.0) == RangeHealth.IMPLAUSIBLE
    assert det.sensors["front"].health(3.0) == RangeHealth.OK


def test_spike_rejected_and_real_step_accepted():
    det = OverTargetDetector()
    s = det.sensors["front"]
    s.start_baseline()
    for k in range(10):
        s.update(RangeReading(0.125 * k, "front", 0.15), moving=False)
    n = s.n_implausible
    s.update(RangeReading(1.25, "front", 2.5), moving=False)  # multipath spike
    s.update(RangeReading(1.375, "front", 0.15), moving=False)
    assert s.n_implausible == n + 1
    s.update(RangeReading(1.5, "front", 1.0), moving=False)  # real step (lifted)
    s.update(RangeReading(1.625, "front", 1.01), moving=False)
    assert s._last_accepted == (1.625, 1.01)


def test_leaves_over_target_after_the_case_is_gone():
    det = OverTargetDetector()
    det.start_baseline()

    def truth(name, t):
        return BASE - CASE if 2.0 <= t < 4.0 else BASE

    trace = run(det, truth, 6.0, np.random.default_rng(7))
    on = [t for t, v in trace if v]
    assert on and on[0] < 2.8 and 4.0 < on[-1] < 5.2


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), base=st.floats(0.10, 0.22), noise=st.floats(0.0, 0.006))
def test_no_false_detection_on_plain_ground(seed, base, noise):
    det = OverTargetDetector()
    det.start_baseline()
    trace = run(det, lambda n, t: base, 4.0, np.random.default_rng(seed), noise=noise, dropout=0.2)
    assert first_true(trace) is None


def pass_over(t_front_on, t_front_off, t_rear_on):
    """The case passes under the front sensor, leaves it, then reaches the rear one."""

    def truth(name, t):
        if name == "front":
            return BASE - CASE if t_front_on <= t < t_front_off else BASE
        return BASE - CASE if t >= t_rear_on else BASE

    return truth


def test_case_handed_from_front_to_rear_sensor_counts_as_centred():
    # The 172 mm side along the 0.16 m sensor spacing: both sensors see the case together for
    # ~1 cm of travel only. The rear seeing it just after the front did means it is under the body.
    det = OverTargetDetector()
    det.start_baseline()
    trace = run(det, pass_over(3.0, 4.0, 4.05), 6.0, np.random.default_rng(3))
    t_on = first_true(trace)
    assert t_on is not None and 4.05 < t_on < 4.7


def test_rear_sensor_long_after_the_front_is_not_a_handoff():
    det = OverTargetDetector(UltrasonicParams(handoff_s=1.0))
    det.start_baseline()
    trace = run(det, pass_over(3.0, 3.5, 6.0), 8.0, np.random.default_rng(4))
    assert first_true(trace) is None


def test_hold_keeps_over_target_while_the_legs_move():
    # Closing the legs lifts the body 1-3 cm: readings over the case drift to the ground level.
    det = OverTargetDetector()
    det.start_baseline()
    run(det, walk_over(1.0, 1.0), 2.5, np.random.default_rng(5))
    assert det.over_target
    base = {n: s.baseline_m for n, s in det.sensors.items()}
    det.set_hold(True)
    trace = run(det, lambda name, t: BASE - 0.01, 2.0, np.random.default_rng(6))
    assert all(v for _, v in trace)
    assert {n: s.baseline_m for n, s in det.sensors.items()} == base  # baseline frozen
    det.set_hold(False)
    trace = run(det, lambda name, t: BASE, 2.0, np.random.default_rng(7))
    assert not trace[-1][1]
