"""Deck motion: configured amplitudes and periods, analytic velocity, seeded reproducibility."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spibot.world.deck_motion import (
    DOFS,
    SEA_STATE_PRESETS,
    DeckMotion,
    DeckMotionParams,
    DofMotion,
    rotation_matrix,
    rpy_to_quat,
)

T = np.arange(0.0, 2000.0, 0.05)


def _dominant_period(x: np.ndarray, dt: float) -> float:
    spectrum = np.abs(np.fft.rfft(x - x.mean()))
    freqs = np.fft.rfftfreq(x.size, d=dt)
    return 1.0 / freqs[np.argmax(spectrum[1:]) + 1]


def test_single_sine_std_is_amplitude_over_sqrt2_and_period_from_fft():
    params = DeckMotionParams(roll=DofMotion(amplitude=0.1, period_s=6.0), n_components=1)
    deck = DeckMotion(params, 0)
    roll = deck.pose(T)[1][:, 0]
    assert roll.std() == pytest.approx(0.1 / np.sqrt(2), rel=0.01)
    assert np.max(np.abs(roll)) == pytest.approx(0.1, rel=0.01)
    assert _dominant_period(roll, 0.05) == pytest.approx(6.0, rel=0.02)


@pytest.mark.parametrize("sea_state", ["pontoon", "SS2", "SS3", "SS4"])
def test_preset_statistics_match_configuration(sea_state):
    deck = DeckMotion(DeckMotionParams(sea_state=sea_state), 3)
    values = deck.dof_values(T)
    for i, dof in enumerate(DOFS):
        cfg = SEA_STATE_PRESETS[sea_state][dof]
        assert values[:, i].std() == pytest.approx(cfg.amplitude / np.sqrt(2), rel=0.1), dof
        assert _dominant_period(values[:, i], 0.05) == pytest.approx(cfg.period_s, rel=0.05), dof


def test_presets_inside_reference_ranges():
    deg = np.rad2deg
    for ss in ("SS2", "SS3", "SS4"):
        p = SEA_STATE_PRESETS[ss]
        assert 2.0 <= deg(p["roll"].amplitude) <= 10.0
        assert 1.0 <= deg(p["pitch"].amplitude) <= 5.0
        assert 0.1 <= p["heave"].amplitude <= 1.0
        assert all(4.0 <= p[d].period_s <= 10.0 for d in ("heave", "roll", "pitch"))
    pontoon = SEA_STATE_PRESETS["pontoon"]
    assert 1.0 <= deg(pontoon["roll"].amplitude) <= 2.0
    assert 0.02 <= pontoon["heave"].amplitude <= 0.05
    assert 2.0 <= pontoon["heave"].period_s <= 4.0


def test_ss0_is_still():
    deck = DeckMotion(DeckMotionParams(sea_state="SS0"), 1)
    pos, rpy = deck.pose(T[:100])
    assert np.all(pos == 0.0) and np.all(rpy == 0.0)


def test_jonswap_heave_has_configured_rms_and_peak():
    params = DeckMotionParams(sea_state="SS3", heave_model="jonswap", jonswap_components=60)
    deck = DeckMotion(params, 5)
    heave = deck.pose(T)[0][:, 2]
    amp = SEA_STATE_PRESETS["SS3"]["heave"].amplitude
    assert heave.std() == pytest.approx(amp / np.sqrt(2), rel=0.1)
    # Peak period of a broad spectrum: smoothed spectrum, loose tolerance.
    spec = np.abs(np.fft.rfft(heave)) ** 2
    smooth = np.convolve(spec, np.ones(201) / 201, mode="same")
    freqs = np.fft.rfftfreq(heave.size, d=0.05)
    peak = 1.0 / freqs[np.argmax(smooth[1:]) + 1]
    assert peak == pytest.approx(5.0, rel=0.2)


@pytest.mark.parametrize("centre", [(0.0, 0.0, 0.0), (1.5, -0.5, -2.0)])
def test_velocity_is_derivative_of_pose(centre):
    deck = DeckMotion(DeckMotionParams(sea_state="SS4", rotation_centre_m=centre), 11)
    t = np.linspace(0.0, 60.0, 301)
    h = 1e-5
    lin, rpy_rate = deck.velocity(t)
    p_plus, r_plus = deck.pose(t + h)
    p_minus, r_minus = deck.pose(t - h)
    np.testing.assert_allclose(lin, (p_plus - p_minus) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(rpy_rate, (r_plus - r_minus) / (2 * h), atol=1e-6)


def test_angular_velocity_matches_rotation_finite_difference():
    deck = DeckMotion(DeckMotionParams(sea_state="SS4"), 2)
    h = 1e-6
    for t in (0.3, 7.1, 42.0):
        r0 = rotation_matrix(deck.pose(t - h)[1])
        r1 = rotation_matrix(deck.pose(t + h)[1])
        skew = (r1 - r0) / (2 * h) @ rotation_matrix(deck.pose(t)[1]).T
        omega_fd = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
        np.testing.assert_allclose(deck.angular_velocity(t, "world"), omega_fd, atol=1e-6)
        body = rotation_matrix(deck.pose(t)[1]).T @ omega_fd
        np.testing.assert_allclose(deck.angular_velocity(t, "body"), body, atol=1e-6)


def test_point_velocity_is_derivative_of_point_position():
    deck = DeckMotion(DeckMotionParams(sea_state="SS3", rotation_centre_m=(0, 0, -1.5)), 4)
    p = np.array([0.8, -0.4, 0.1])
    h = 1e-5
    for t in (1.0, 13.3):
        fd = (deck.point_world(t + h, p) - deck.point_world(t - h, p)) / (2 * h)
        np.testing.assert_allclose(deck.point_velocity(t, p), fd, atol=1e-6)


@settings(max_examples=50, deadline=None)
@given(st.tuples(*[st.floats(-1.5, 1.5)] * 3))
def test_quaternion_matches_rotation_matrix(rpy):
    rpy = np.array(rpy)
    q = rpy_to_quat(rpy)
    w, x, y, z = q
    r_q = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    np.testing.assert_allclose(r_q, rotation_matrix(rpy), atol=1e-12)
    assert np.linalg.norm(q) == pytest.approx(1.0)


def test_same_seed_same_motion_different_seed_different_phase():
    params = DeckMotionParams(sea_state="SS3")
    a = DeckMotion(params, 9).pose(T[:500])
    b = DeckMotion(params, 9).pose(T[:500])
    c = DeckMotion(params, 10).pose(T[:500])
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.allclose(a[1], c[1])


def test_vectorised_matches_scalar():
    deck = DeckMotion(DeckMotionParams(sea_state="SS2"), 1)
    pos, rpy = deck.pose(np.array([0.5, 2.5]))
    for i, t in enumerate((0.5, 2.5)):
        ps, rs = deck.pose(t)
        np.testing.assert_allclose(pos[i], ps)
        np.testing.assert_allclose(rpy[i], rs)
    assert deck.quat(np.array([0.5, 2.5])).shape == (2, 4)


def test_invalid_sea_state_rejected():
    with pytest.raises(ValueError):
        DeckMotionParams(sea_state="SS9")
