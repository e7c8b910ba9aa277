"""Wind: mean, spread and correlation time as configured; drone station-keeping error."""

import numpy as np
import pytest

from spibot.world.wind import DroneHoverParams, DroneStationKeeping, WindField, WindParams

T = np.arange(0.0, 1200.0, 0.02)


def test_mean_and_spread_match_configuration():
    params = WindParams(mean_speed_mps=5.0, direction_rad=2.0, gust_std_mps=1.0)
    wind = WindField(params, 1)
    v = wind.velocity(T)
    along = np.array([np.cos(2.0), np.sin(2.0), 0.0])
    cross = np.array([-np.sin(2.0), np.cos(2.0), 0.0])
    # 1200 s is ~300 correlation times (tau = 20 m / 5 m/s = 4 s): ~6 % error on the std.
    assert (v @ along).mean() == pytest.approx(5.0, abs=0.2)
    assert (v @ cross).mean() == pytest.approx(0.0, abs=0.2)
    assert (v @ along).std() == pytest.approx(1.0, rel=0.15)
    assert (v @ cross).std() == pytest.approx(0.8, rel=0.15)
    assert v[:, 2].std() == pytest.approx(0.5, rel=0.15)


def test_turbulence_intensity_default_and_time_constant():
    params = WindParams(mean_speed_mps=4.0, turbulence_intensity=0.25)
    assert params.sigma()[0] == pytest.approx(1.0)
    assert params.tau() == pytest.approx(5.0)
    assert WindParams(mean_speed_mps=0.0).tau() == pytest.approx(10.0)
    gust = WindField(params, 2).gust_wind_frame(T)[:, 0]
    lag = int(round(params.tau() / 0.02))
    corr = np.corrcoef(gust[:-lag], gust[lag:])[0, 1]
    assert corr == pytest.approx(np.exp(-1.0), abs=0.1)


def test_same_seed_same_wind_regardless_of_query_order():
    params = WindParams(mean_speed_mps=3.0)
    a = WindField(params, 7)
    b = WindField(params, 7)
    late = b.velocity(150.0)  # b extends far first, a step by step
    for t in np.arange(0.0, 151.0, 10.0):
        a.velocity(t)
    np.testing.assert_array_equal(a.velocity(150.0), late)
    np.testing.assert_array_equal(a.velocity(T[:3000]), b.velocity(T[:3000]))
    assert not np.allclose(WindField(params, 8).velocity(T[:100]), a.velocity(T[:100]))


def test_calm_air_is_still():
    v = WindField(WindParams(), 3).velocity(T[:1000])
    assert np.all(v == 0.0)


def _hover(speed, seed=4, **kw):
    wind = WindField(WindParams(mean_speed_mps=speed, gust_std_mps=0.2 * speed), seed)
    return DroneStationKeeping(DroneHoverParams(**kw), wind, seed + 100)


def test_station_keeping_error_in_moderate_wind():
    hover = _hover(6.0, nav_wander_std_m=0.0)
    off = hover.drone_offset(T)
    horizontal = np.hypot(off[:, 0] - off[:, 0].mean(), off[:, 1] - off[:, 1].mean())
    rms = np.sqrt(np.mean(horizontal**2))
    assert 0.08 <= rms <= 0.35  # task brief: ~0.1-0.3 m in moderate wind
    # The integrator trims out the mean wind: no large steady offset downwind.
    assert np.hypot(*off[:, :2].mean(axis=0)) < 0.05


def test_station_keeping_error_grows_with_wind():
    rms = []
    for speed in (2.0, 5.0, 8.0):
        off = _hover(speed, nav_wander_std_m=0.0, vertical_nav_wander_std_m=0.0).drone_offset(T)
        rms.append(np.sqrt(np.mean(np.sum(off[:, :2] ** 2, axis=1))))
    assert rms[0] < rms[1] < rms[2]


def test_no_wind_leaves_only_navigation_wander():
    hover = _hover(0.0, nav_wander_std_m=0.05)
    off = hover.drone_offset(T)
    assert off[:, 0].std() == pytest.approx(0.05, rel=0.35)
    # Following a slow wander needs almost no tilt (< 0.6 deg).
    assert np.all(np.abs(hover.drone_rpy(T)[:, :2]) < 0.01)


def test_wander_is_flown_through_the_position_loop():
    # The airframe follows its estimate's wander through its loop: smooth, no white-noise
    # velocity (added straight to the position, the 3 cm vertical wander gave ~0.1 m/s
    # velocity jumps every 20 ms, i.e. ~5 m/s^2 of shaking at the winch).
    hover = _hover(0.0, nav_wander_std_m=0.05, vertical_nav_wander_std_m=0.03)
    t = np.arange(10.0, 200.0, 0.02)
    off = hover.drone_offset(t)
    accel = np.diff(off, n=2, axis=0) / 0.02**2
    assert np.sqrt(np.mean(accel**2, axis=0)).max() < 0.1
    assert off[:, 2].std() == pytest.approx(0.03, rel=0.5)
    fd = np.gradient(off, 0.02, axis=0)
    np.testing.assert_allclose(hover.drone_velocity(t)[5:-5], fd[5:-5], atol=0.005)


def test_tilt_leans_into_the_wind():
    hover = _hover(8.0, nav_wander_std_m=0.0)
    rpy = hover.drone_rpy(T[:5000])
    # Wind blowing along +x pushes the drone; the thrust must tilt towards -x: pitch < 0.
    drag = 0.5 * 1.225 * 0.25 * 64.0
    assert rpy[:, 1].mean() == pytest.approx(-np.arctan(drag / (8.0 * 9.81)), abs=0.03)


def test_velocity_consistent_with_offset():
    hover = _hover(5.0, nav_wander_std_m=0.0, vertical_nav_wander_std_m=0.0)
    t = np.arange(10.0, 20.0, 0.02)
    off = hover.drone_offset(t)
    vel = hover.drone_velocity(t)
    fd = np.gradient(off, 0.02, axis=0)
    np.testing.assert_allclose(vel[5:-5], fd[5:-5], atol=0.02)
