"""Tripod gait: clipping, tripod phasing, servo-speed feasibility, directions, smooth stop."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spibot.core import leg_geometry as geo
from spibot.core.gait import (
    TRIPOD_A,
    GaitParams,
    TripodGait,
    clip_command,
    max_forward_speed_mps,
    max_yaw_rate_radps,
)

P = GaitParams()


def test_top_speeds_match_reference_estimate():
    # hardware.md: 30 deg swing, ~120 mm radius, T = 0.6 s -> ~0.21 m/s; ~57 deg/s turning.
    assert max_forward_speed_mps(P) == pytest.approx(0.21, abs=0.01)
    assert np.rad2deg(max_yaw_rate_radps(P)) == pytest.approx(60, abs=6)
    assert max_forward_speed_mps(P) < 0.3


@given(st.floats(-2, 2), st.floats(-5, 5))
def test_clip_keeps_direction_and_fits(v, w):
    cv, cw = clip_command(v, w, P)
    vmax, wmax = max_forward_speed_mps(P), max_yaw_rate_radps(P)
    assert abs(cv) / vmax + abs(cw) / wmax <= 1 + 1e-9
    assert np.sign(cv) == np.sign(v) or cv == 0
    assert np.sign(cw) == np.sign(w) or cw == 0
    if abs(v) / vmax + abs(w) / wmax <= 1:
        assert (cv, cw) == pytest.approx((v, w))


@settings(max_examples=30, deadline=None)
@given(st.floats(-1, 1), st.floats(-3, 3), st.floats(0.5, 1.2))
def test_targets_within_joint_range_and_servo_speed(v, w, period):
    params = GaitParams(period_s=period)
    gait = TripodGait(params)
    prev = gait.joints_at(0.0)
    for _ in range(150):
        q = gait.step(v, w)
        assert np.all(np.abs(q[0::2]) <= params.coxa_amplitude_rad + 1e-9)
        assert np.all(q[1::2] >= params.stance_lift_rad - 1e-9)
        assert np.all(q[1::2] <= params.stance_lift_rad + params.lift_rad + 1e-9)
        assert np.all(np.abs(q - prev) / params.tick_s <= params.servo_max_speed_radps + 1e-6)
        prev = q


def test_period_too_short_for_servo_is_rejected():
    with pytest.raises(ValueError):
        GaitParams(period_s=0.2)


def test_one_tripod_always_on_the_ground():
    gait = TripodGait()
    for _ in range(200):
        q = gait.step(0.2, 0.0)
        lifted = q[1::2] > P.stance_lift_rad + 1e-9
        assert not (lifted[TRIPOD_A].any() and lifted[~TRIPOD_A].any())


def _stance_sweep(v, w):
    """Coxa change over a stance half-cycle of tripod A, after the stride ramp."""
    gait = TripodGait()
    for _ in range(100):
        gait.step(v, w)
    return gait.joints_at(0.49)[0::2] - gait.joints_at(0.0)[0::2]


def test_forward_sweeps_feet_backwards_turning_sweeps_tangentially():
    fwd = _stance_sweep(0.15, 0.0)[TRIPOD_A]  # lf, lr, rm
    assert fwd[0] > 0 and fwd[1] > 0 and fwd[2] < 0  # left CCW, right CW -> feet move back
    feet0 = geo.foot_positions(np.zeros(12))
    turn = _stance_sweep(0.0, 0.8)
    assert np.all(turn[TRIPOD_A] < 0)  # all feet clockwise -> body turns left
    assert np.all(np.abs(feet0[:, :2]).sum(axis=1) > 0)


def test_smooth_start_and_stop():
    gait = TripodGait()
    first = gait.step(0.2, 0.0)
    assert np.max(np.abs(first[0::2])) < 0.1 * P.coxa_amplitude_rad
    for _ in range(100):
        gait.step(0.2, 0.0)
    assert gait.moving
    for _ in range(round(P.ramp_time_s / P.tick_s) + 2):
        q = gait.step(0.0, 0.0)
    assert not gait.moving
    np.testing.assert_allclose(q[0::2], 0.0, atol=1e-9)
    np.testing.assert_allclose(q[1::2], P.stance_lift_rad, atol=1e-9)
