"""Simulated drone perception: rate, latency, noise, field of view, occlusion, motion."""

import numpy as np
import pytest

from spibot.config import ConfigError
from spibot.world.perception_model import (
    PerceptionParams,
    PerceptionTruth,
    PlanarPose,
    SimulatedTargetDetector,
    covered_fraction,
    perception_preset,
)

ROBOT_TOP = 0.2
TARGET_TOP = 0.098


def _truth(t, robot, target, camera=None, ang_vel=(0.0, 0.0, 0.0)):
    if camera is None:  # hover above the midpoint of robot and target, 2.5 m up
        camera = ((robot.x + target.x) / 2, (robot.y + target.y) / 2, 2.5)
    return PerceptionTruth(t, camera, (0.0, 0.0, 0.0), robot, target, camera_ang_vel=ang_vel)


def _run(params, robot, target, seconds=20.0, seed=0, **kw):
    det = SimulatedTargetDetector(params, seed)
    out = []
    for k in range(int(seconds / 0.02)):
        t = k * 0.02
        det.update(t, _truth(t, robot, target, **kw))
        obs = det.read()
        if obs is not None:
            out.append((t, obs))
    return det, out


def _true_rel(robot, target):
    dx, dy = target.x - robot.x, target.y - robot.y
    c, s = np.cos(robot.yaw), np.sin(robot.yaw)
    return np.array([c * dx + s * dy, -s * dx + c * dy])


ROBOT = PlanarPose(0.1, -0.2, 0.6, ROBOT_TOP)
TARGET = PlanarPose(ROBOT.x + np.cos(0.9), ROBOT.y + np.sin(0.9), -0.4, TARGET_TOP)  # 1 m


def test_rate_is_configured():
    det, out = _run(PerceptionParams(dropout_prob=0.0), ROBOT, TARGET, seconds=20.0)
    assert det.counts["frames"] == pytest.approx(300, abs=1)  # 15 Hz
    assert det.counts["ok"] == det.counts["frames"]
    # Several frames may be delivered within one 20 ms tick; read() keeps the newest.
    assert len(out) > 0.7 * 300


def test_latency_within_bounds_and_fifo():
    _, out = _run(PerceptionParams(dropout_prob=0.0), ROBOT, TARGET, seconds=10.0)
    lat = np.array([t - obs.t_capture for t, obs in out])
    assert lat.min() >= 0.10 - 1e-9
    assert lat.max() <= 0.25 + 0.02 + 1e-9  # + one update tick
    assert lat.max() - lat.min() > 0.08  # latency actually varies
    captures = [obs.t_capture for _, obs in out]
    assert captures == sorted(captures)


def _errors(params, seed=1, **kw):
    _, out = _run(params, ROBOT, TARGET, seconds=40.0, seed=seed, **kw)
    rel = _true_rel(ROBOT, TARGET)
    xy = np.array([[o.x_m, o.y_m] for _, o in out])
    bearing = np.arctan2(xy[:, 1], xy[:, 0]) - np.arctan2(rel[1], rel[0])
    dist = np.hypot(xy[:, 0], xy[:, 1]) - np.hypot(*rel)
    return xy - rel, bearing, dist, out


def test_nominal_noise_magnitude():
    err, bearing, dist, out = _errors(PerceptionParams())
    # Robot yaw from two tags: ~1.4 deg; dominates the bearing error at 1 m.
    assert 1.0 <= np.rad2deg(bearing.std()) <= 2.5
    assert 0.005 <= dist.std() <= 0.05  # altitude scale error (2 %) + pixel noise
    assert np.all(np.abs(err.mean(axis=0)) < 0.01)  # unbiased
    yaw_true = -0.4 - 0.6
    yaw_err = np.array([o.yaw_rad for _, o in out]) - yaw_true
    assert 1.0 <= np.rad2deg(yaw_err.std()) <= 6.0


def test_high_noise_preset_is_noisier_and_drops_more():
    _, b_nom, d_nom, out_nom = _errors(perception_preset("nominal"))
    _, b_hi, d_hi, out_hi = _errors(perception_preset("high_noise"))
    assert b_hi.std() > 1.5 * b_nom.std()
    assert d_hi.std() > 1.5 * d_nom.std()
    assert len(out_hi) < len(out_nom)


def test_errors_grow_with_drone_rotation():
    _, still, _, _ = _errors(PerceptionParams(dropout_prob=0.0))
    _, turning, _, _ = _errors(PerceptionParams(dropout_prob=0.0), ang_vel=(0.5, 0.3, 0.0))
    assert turning.std() > 1.5 * still.std()
    det, out = _run(PerceptionParams(), ROBOT, TARGET, seconds=2.0, ang_vel=(3.0, 0.0, 0.0))
    assert out == [] and det.counts["blur"] == det.counts["frames"]


def test_target_outside_field_of_view_is_lost():
    far_camera = (TARGET.x + 2.5, TARGET.y, 2.5)  # 80 deg diagonal: ~1.2-1.6 m half-width
    det, out = _run(PerceptionParams(), ROBOT, TARGET, seconds=3.0, camera=far_camera)
    assert out == [] and det.counts["fov"] == det.counts["frames"] > 0


def test_target_lost_when_robot_over_it_kept_when_one_metre_away():
    over = PlanarPose(TARGET.x + 0.02, TARGET.y - 0.01, 0.3, ROBOT_TOP)
    det, out = _run(PerceptionParams(dropout_prob=0.0), over, TARGET, seconds=3.0)
    assert out == [] and det.counts["occluded"] == det.counts["frames"] > 0
    det, out = _run(PerceptionParams(dropout_prob=0.0), ROBOT, TARGET, seconds=3.0)
    assert det.counts["occluded"] == 0 and len(out) > 20


def test_covered_fraction_grows_during_forward_approach():
    p = PerceptionParams()
    target = PlanarPose(0.0, 0.0, 0.0, TARGET_TOP)
    camera = np.array([-0.5, 0.0, 2.5])
    fractions = []
    for gap in (1.0, 0.5, 0.3, 0.2, 0.1, 0.0):  # robot centre this far behind the target
        robot = PlanarPose(-gap, 0.0, 0.0, ROBOT_TOP)
        fractions.append(covered_fraction(camera, robot, target, p))
    assert fractions[0] == 0.0 and fractions[-1] == 1.0
    assert all(a <= b for a, b in zip(fractions, fractions[1:], strict=False))
    assert 0.0 < fractions[3] < 1.0  # partly covered on the way


def test_symmetric_target_yaw_range_and_reproducible():
    _, a = _run(PerceptionParams(), ROBOT, TARGET, seconds=5.0, seed=3)
    _, b = _run(PerceptionParams(), ROBOT, TARGET, seconds=5.0, seed=3)
    assert a == b
    assert all(-np.pi / 2 <= o.yaw_rad < np.pi / 2 for _, o in a)


def test_dropout_rate():
    det, _ = _run(PerceptionParams(dropout_prob=0.3), ROBOT, TARGET, seconds=60.0)
    assert det.counts["dropout"] / det.counts["frames"] == pytest.approx(0.3, abs=0.05)


def test_unknown_preset_names_valid_ones():
    with pytest.raises(ConfigError, match="nominal"):
        perception_preset("perfect")
