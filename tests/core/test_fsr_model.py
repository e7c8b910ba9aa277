"""FSR402 + platelet + divider + ADS1115 chain: datasheet fit, inverse, separation of loads."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spibot.core import fsr_model as fm

P = fm.ForceSensorParams()
ROBOT_KG, TARGET_KG = 2.0, 1.0


def test_default_power_law_is_the_datasheet_fit():
    k, b = fm.fit_power_law()
    assert P.law_k_ohm == pytest.approx(k, rel=1e-3)
    assert P.law_exponent == pytest.approx(b, abs=1e-3)
    for force, r in fm.DATASHEET_POINTS:
        assert fm.fsr_resistance_ohm(force, P) == pytest.approx(r, rel=0.25)


def test_divider_and_adc_match_the_reference_figures():
    # HW reference: 5 V, 10 kOhm pull-down: 30k -> 1.3 V (1.25), 6k -> 3.1 V, 1k -> 4.5 V.
    for r, v in ((30e3, 1.25), (6e3, 3.125), (1e3, 4.545), (250.0, 4.878)):
        assert fm.divider_voltage_v(r, 5.0, 10e3) == pytest.approx(v, abs=0.01)
    assert P.lsb_v == pytest.approx(187.5e-6)
    assert fm.adc_counts(1.0, P) == 5333
    assert fm.adc_counts(7.0, P) == 32767
    assert fm.adc_counts(-7.0, P) == -32768


def test_unloaded_and_below_actuation_read_open():
    assert fm.fsr_resistance_ohm(0.0, P) == P.r_open_ohm
    assert fm.fsr_resistance_ohm(0.9 * P.actuation_force_n, P) == P.r_open_ohm
    slack = fm.expected_counts_for_mass(0.0, P)
    assert 20 <= slack <= 35  # 5 mV through 10 MOhm / 10 kOhm
    assert fm.tether_force_from_counts(slack, P) == 0.0


@given(st.floats(0.0, 200.0), st.floats(0.0, 200.0), st.floats(0.9, 1.1))
def test_counts_never_decrease_with_load(f1, f2, gain):
    part = fm.FsrPart(gain=gain, supply_v=5.0, r_m_ohm=10e3)
    lo, hi = sorted((f1, f2))
    assert fm.counts_for_tether_force(lo, P, part) <= fm.counts_for_tether_force(hi, P, part)


@given(st.floats(4.0, 150.0))
def test_inverse_recovers_the_tether_force(force):
    counts = fm.counts_for_tether_force(force, P)
    # One count of quantisation is worth at most ~0.3 % of the load in this range.
    assert fm.tether_force_from_counts(counts, P) == pytest.approx(force, rel=0.01)


def corner_parts():
    for gain in (0.9, 1.1):
        for supply in (4.95, 5.05):
            for r_m in (9.9e3, 10.1e3):
                yield fm.FsrPart(gain=gain, supply_v=supply, r_m_ohm=r_m)


def test_hanging_levels_separate_across_the_whole_tolerance_box():
    robot = [fm.expected_counts_for_mass(ROBOT_KG, P, part) for part in corner_parts()]
    both = [fm.expected_counts_for_mass(ROBOT_KG + TARGET_KG, P, part) for part in corner_parts()]
    slack = [fm.expected_counts_for_mass(0.0, P, part) for part in corner_parts()]
    assert max(slack) < 100 < 10000 < min(robot)
    assert min(both) - max(robot) > 200  # worst corner against worst corner
    nominal_gap = fm.expected_counts_for_mass(3.0, P) - fm.expected_counts_for_mass(2.0, P)
    assert nominal_gap > 1800


def test_without_load_share_the_fsr_saturates():
    raw = P.model_copy(update={"load_share": 1.0})
    robot = [fm.expected_counts_for_mass(ROBOT_KG, raw, part) for part in corner_parts()]
    both = [fm.expected_counts_for_mass(ROBOT_KG + TARGET_KG, raw, part) for part in corner_parts()]
    assert min(both) < max(robot)  # the reason for the 1:20 load share


def test_mount_filter_step_response_and_mean():
    f = fm.MountFilter(0.05)
    for _ in range(25):  # one tau at 2 ms
        f.step(1.0, 0.002)
    assert f.value == pytest.approx(1.0 - 2.0 / math.e, abs=0.01)
    rng = np.random.default_rng(1)
    f = fm.MountFilter(0.05, 20.0)
    out = []
    spikes = np.where(rng.random(20000) < 0.05, 400.0, 0.0)  # mean 20 N, std 87 N, impulses
    out = np.array([f.step(x, 0.002) for x in spikes])
    assert out.mean() == pytest.approx(20.0, rel=0.05)
    assert out.std() < 0.15 * spikes.std()  # random impulses; periodic chatter fares far better


def test_repeatability_process_has_its_sigma():
    rng = np.random.default_rng(0)
    e, xs = 0.0, []
    for _ in range(20000):
        e = fm.repeatability_step(e, 0.02, P, rng)
        xs.append(e)
    assert np.std(xs) == pytest.approx(P.repeatability, rel=0.25)


def test_parts_are_seeded_and_within_tolerance():
    a = [fm.draw_part(P, np.random.default_rng(s)) for s in range(50)]
    b = [fm.draw_part(P, np.random.default_rng(s)) for s in range(50)]
    assert a == b
    assert all(0.9 <= p.gain <= 1.1 and 4.95 <= p.supply_v <= 5.05 for p in a)
    assert np.std([p.gain for p in a]) > 0.03


@settings(max_examples=50)
@given(st.floats(10.0, 60.0), st.integers(0, 2**31))
def test_noisy_sample_stays_near_the_noise_free_value(force, seed):
    rng = np.random.default_rng(seed)
    part = fm.draw_part(P, rng)
    expected = fm.counts_for_tether_force(force, P, part)
    got = fm.sample_counts(force, P, part, rng, slow_error=0.0)
    assert abs(got - expected) < 0.01 * expected
