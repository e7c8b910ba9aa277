"""Grasping the 1 kg Pelican case with six legs under the real servo torque, and holding it
while the winch lifts the robot by its top plate."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from spibot.core.grasp_check import GraspCheckParams, check_grasp
from spibot.core.postures import Posture, move_time_s, posture_joints
from spibot.sim import scene
from spibot.sim.servo_bus import SimServoBus

TICK = 0.02


def _run(model, data, bus, seconds, each_tick=None):
    for _ in range(round(seconds / TICK)):
        if each_tick:
            each_tick()
        bus.apply(data.time + TICK / 2)
        mujoco.mj_step(model, data, nstep=10)


def _close_legs(target_yaw=0.0, with_target=True):
    model = scene.load_model(
        "flat",
        options={"target_xy": (0.0, 0.0), "target_yaw_rad": target_yaw, "with_target": with_target},
    )
    data = mujoco.MjData(model)
    scene.place_robot(model, data)  # open posture, standing over the case
    bus = SimServoBus(model, data)
    _run(model, data, bus, 0.5)
    goal = posture_joints(Posture.GRASP)
    duration = move_time_s(bus.read_positions(), goal, speed_fraction=0.5)
    bus.move(goal, duration)
    _run(model, data, bus, duration + 0.5)
    return model, data, bus


@pytest.mark.parametrize("target_yaw", [0.0, np.pi / 2])
def test_grasp_confirmed_and_case_lifted_by_tether(target_yaw):
    model, data, bus = _close_legs(target_yaw)
    result = check_grasp(bus.target, bus.read_positions())
    assert result.confirmed and result.n_stalled == 6

    tether = model.tendon("tether").id
    case = model.body("target").id
    model.tendon_range[tether, 1] = data.ten_length[tether]  # take up the slack

    def reel_in():  # winch: 0.1 m/s line speed
        model.tendon_range[tether, 1] -= 0.1 * TICK

    _run(model, data, bus, 5.0, reel_in)
    heights = []
    _run(model, data, bus, 3.0, lambda: heights.append(data.xpos[case, 2]))
    bottom = np.array(heights) - 0.049
    assert bottom.min() >= 0.3  # case >= 0.3 m off the floor while held
    assert bottom[0] - bottom[-1] < 0.01  # and it does not slide out
    load = data.sensor("tether_force").data[0]
    assert load == pytest.approx(3.0 * 9.81, rel=0.15)  # robot 2 kg + case 1 kg
    # Still a confirmed grasp by position error while hanging.
    assert check_grasp(bus.target, bus.read_positions()).confirmed


def test_closing_on_nothing_is_not_a_grasp():
    model, data, bus = _close_legs(with_target=False)
    result = check_grasp(bus.target, bus.read_positions())
    assert not result.confirmed and result.n_stalled == 0
    assert max(abs(s) for s in result.shortfall_rad) < np.deg2rad(3)


def test_grasp_check_counts_stalled_legs():
    commanded = posture_joints(Posture.GRASP)
    measured = commanded.copy()
    measured[1::2][:3] += np.deg2rad(20)  # three legs stopped 20 deg short
    params = GraspCheckParams(min_stalled_legs=4)
    assert not check_grasp(commanded, measured, params).confirmed
    measured[1::2][3] += np.deg2rad(20)
    result = check_grasp(commanded, measured, params)
    assert result.confirmed and result.stalled == (True, True, True, True, False, False)
    # Overshoot (measured below command) is not contact.
    measured = commanded - np.deg2rad(20)
    assert check_grasp(commanded, measured).n_stalled == 0
