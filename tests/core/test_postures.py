"""Postures: heights, the case straddle, feet that never collide, feasible move times."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from spibot.core import leg_geometry as geo
from spibot.core.postures import Posture, move_time_s, posture_joints

CASE_HALF = np.array([0.107, 0.086])  # Pelican case 214 x 172 mm


@pytest.mark.parametrize("posture", list(Posture))
def test_feet_keep_apart_and_joints_in_range(posture):
    q = posture_joints(posture)
    assert q.shape == (12,)
    assert np.all(np.abs(q[0::2]) <= np.deg2rad(45))
    assert np.all((q[1::2] >= np.deg2rad(-80)) & (q[1::2] <= np.deg2rad(90)))
    feet = geo.foot_positions(q)
    for a, b in itertools.combinations(range(6), 2):
        assert np.linalg.norm(feet[a] - feet[b]) > 2 * geo.FOOT_RADIUS + 0.005


def test_heights_order_and_case_straddle():
    clearance = {p: geo.ground_clearance(posture_joints(p)[1]) for p in Posture}
    assert clearance[Posture.OPEN] > 0.098 + 0.025
    assert clearance[Posture.RELEASE] > 0.098 + 0.015
    assert clearance[Posture.STABILIZING] < clearance[Posture.STAND] < clearance[Posture.OPEN]


def test_open_feet_outside_case_grasp_feet_inside():
    for yaw in (0.0, np.pi / 2):
        half = CASE_HALF[::-1] if yaw else CASE_HALF
        open_feet = geo.foot_positions(posture_joints(Posture.OPEN))[:, :2]
        grasp_feet = geo.foot_positions(posture_joints(Posture.GRASP))[:, :2]
        assert np.all(np.any(np.abs(open_feet) > half + geo.FOOT_RADIUS, axis=1))
        assert np.all(np.all(np.abs(grasp_feet) < half, axis=1))


def test_move_time_respects_servo_speed():
    start, goal = posture_joints(Posture.OPEN), posture_joints(Posture.GRASP)
    t = move_time_s(start, goal, speed_fraction=0.5)
    assert t == pytest.approx(1.0 / (0.5 * np.deg2rad(60) / 0.18))
    with pytest.raises(ValueError):
        move_time_s(start, goal, speed_fraction=0.0)
