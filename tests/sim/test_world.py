"""The retrieval world: scenes, tether and winch, deck drive, truth."""

from __future__ import annotations

import numpy as np
import pytest

from spibot.sim.world import SimWorld
from spibot.world.scenarios import sample_episode, scenario_names

G = 9.81


def _warnings(world: SimWorld) -> int:
    return int(sum(world.data.warning[i].number for i in range(len(world.data.warning))))


@pytest.mark.parametrize("scenario", scenario_names())
def test_every_world_builds_and_steps_without_warnings(scenario):
    world = SimWorld(sample_episode(scenario, 5))
    for _ in range(50):
        world.step()
    assert _warnings(world) == 0
    truth = world.truth()
    assert np.isfinite(truth.robot_in_target).all()
    assert abs(truth.target_lift_m) < 0.02  # the case rests on the surface


def test_tether_holds_the_hanging_robot_and_goes_slack_after_touchdown():
    world = SimWorld(sample_episode("flat", 2))
    m = world.model
    robot_mass = m.body_subtreemass[m.body("spibot").id]
    # Lower the robot 0.6 m below the stowage cradle, stop, let it settle, then weigh it.
    world.winch.set_line_speed(0.1)
    for _ in range(300):
        world.step()
    world.winch.set_line_speed(0.0)
    tensions = []
    for _ in range(300):
        world.step()
        tensions.append(world.winch.filtered_load_n)  # instantaneous limit force chatters
    mean = np.mean(tensions[150:])
    assert mean == pytest.approx(robot_mass * G, rel=0.1)
    # Pay out far more line than the drop: the robot lands and the wire goes slack.
    world.winch.set_line_speed(world.winch.no_load_speed_mps)
    for _ in range(int(2.6 / world.winch.no_load_speed_mps / 0.02)):
        world.step()
    world.winch.set_line_speed(0.0)
    for _ in range(50):
        world.step()
    slack = []
    for _ in range(25):
        world.step()
        slack.append(world.winch.tension_n)
    assert max(slack) < 0.5
    assert world.truth().robot_tilt_rad < np.radians(20)


def test_winch_speed_respects_the_mx64_limit():
    world = SimWorld(sample_episode("flat", 2))
    world.winch.set_line_speed(5.0)  # far beyond what the servo can do
    speeds = []
    for _ in range(150):
        world.step()
        speeds.append(world.winch.line_speed_mps)
    limit = 58 / 60 * 2 * np.pi * world.winch.p.motor.drum_radius_m
    assert max(speeds) <= limit + 1e-9
    assert max(speeds) > 0.9 * limit  # and it does reach it
    world.winch.set_line_speed(-5.0)  # reel in against the hanging robot: slower
    up = []
    for _ in range(100):
        world.step()
        up.append(-world.winch.line_speed_mps)
    assert max(up) < limit


def test_moving_deck_follows_its_model():
    world = SimWorld(sample_episode("ship_deck", 1))
    deck = world.model.body("deck").id
    for _ in range(100):
        world.step()
    pos, rpy = world.deck.motion.pose(world.data.time - world.model.opt.timestep)
    assert np.allclose(world.data.xpos[deck], pos, atol=0.01)
    assert world.data.xpos[deck][2] != 0.0


def test_winch_gives_line_past_stall_and_the_drone_ignores_the_cradle_squeeze():
    """Reeling a robot hard into the stowage cradle: the wire never holds much more than the
    MX-64's stall tension for long, and the drone's sag sees only the robot's weight."""
    world = SimWorld(sample_episode("grass", 1034))
    stall = world.winch.stall_tension_n
    world.winch.set_line_speed(-0.1)  # keep pulling at the stop
    tensions, sags = [], []
    for _ in range(200):
        world.step()
        tensions.append(world.winch.filtered_load_n)
        sags.append(world.drone.sag.z)
    assert np.median(tensions[50:]) < stall
    # 10 kg drone, 2 kg robot: the trim must not have absorbed a kN-level cradle squeeze.
    assert world.drone.sag.trim_n < 2 * 9.81 * 3
    assert max(abs(z) for z in sags[50:]) < world.drone.sag.max_sag_m
