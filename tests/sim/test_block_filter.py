"""The sensors' per-tick filter evaluation gives what stepping them every physics step gave."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from spibot.sim.block_filter import LowPassBlock
from spibot.sim.sensors import make_robot_sensors
from spibot.sim.world import SimWorld
from spibot.world.scenarios import sample_episode


def test_first_order_block_equals_the_recurrence():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(10, 6))
    state = rng.normal(size=6)
    block = LowPassBlock(0.4, 10).run(state.copy(), x)
    s = state.copy()
    for k in range(10):
        s += 0.4 * (x[k] - s)
        assert block[k] == pytest.approx(s, rel=1e-12, abs=1e-12)


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError, match="alpha"):
        LowPassBlock(1.5, 4)
    with pytest.raises(ValueError, match="n >= 1"):
        LowPassBlock(0.5, 0)


def _reference_loop(world: SimWorld, stepped):
    """The world's physics loop, with `stepped` updated after every physics step (the old
    way) besides the world's own sensors (per tick, as the world does)."""
    m, d = world.model, world.data

    def run_substeps(path: np.ndarray) -> None:
        for k in range(world.n_substeps):
            if world.deck is not None:
                world.deck.write(d.time)
            world.drone.follow(path[k])
            if k % world.servo_write_every == 0:
                world.servos.apply()
            mujoco.mj_step(m, d)
            world._step_times[k] = d.time
            world._step_sensordata[k] = d.sensordata
            world.sensors.update_ultrasonics(d.time)
            stepped.update(d.time)
            world.winch.update(m.opt.timestep)
        world.sensors.advance(world._step_times, world._step_sensordata)

    return run_substeps


@pytest.mark.parametrize("scenario", ["grass", "ship_deck"])
def test_world_sensor_readings_equal_per_step_updates(scenario):
    # A second sensor set on the same world, from the same seed, stepped after every physics
    # step must read what the world's per-tick set reads: same samples, same values.
    world = SimWorld(sample_episode(scenario, 3))
    stepped = make_robot_sensors(
        world.model, world.data, np.random.SeedSequence(world.spec.seeds.imu)
    )
    world._run_substeps = _reference_loop(world, stepped)
    compared = {"imu": 0, "force": 0, "us": 0}
    for _ in range(150):  # 3 s: hanging, paying out, swinging
        world.step()
        for kind, mine, ref in [
            ("imu", world.sensors.imu, stepped.imu),
            ("force", world.sensors.force, stepped.force),
            ("us", world.sensors.us_front, stepped.us_front),
            ("us", world.sensors.us_rear, stepped.us_rear),
        ]:
            a, b = mine.read(), ref.read()
            assert (a is None) == (b is None)
            if a is None:
                continue
            compared[kind] += 1
            assert a.t == pytest.approx(b.t, abs=1e-12)
            if kind == "imu":
                assert a.accel_mps2 == pytest.approx(b.accel_mps2, abs=1e-9)
                assert a.gyro_radps == pytest.approx(b.gyro_radps, abs=1e-9)
            elif kind == "force":
                assert a.adc_counts == b.adc_counts
            else:
                assert a.distance_m == b.distance_m
    assert compared["imu"] == 150 and compared["force"] > 100 and compared["us"] > 40
