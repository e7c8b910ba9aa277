"""`spibot/Retrieve-v0`: the ground phase as a Gymnasium environment (spibot.learning)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import spibot  # noqa: F401  (registers the environment)
from spibot.learning import ENV_ID
from spibot.learning.policies import planner_policy
from spibot.learning.retrieve_env import RetrieveEnv

pytestmark = pytest.mark.slow


def _rollout(env: gym.Env, policy, seed: int, max_steps: int = 700):
    obs, _ = env.reset(seed=seed)
    total, steps, info = 0.0, 0, {}
    for steps in range(1, max_steps + 1):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        assert env.observation_space.contains(obs)
        if terminated or truncated:
            return total, steps, terminated, truncated, info
    raise AssertionError("the episode neither terminated nor truncated")


def test_the_environment_passes_gymnasiums_checker_and_renders_the_drone_camera():
    env = gym.make(ENV_ID, scenario="pontoon", render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=True)
    env.reset(seed=3)
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8 and frame.std() > 1.0
    env.close()


def test_the_affordance_rule_on_the_observation_grasps_the_case():
    env = RetrieveEnv("pontoon")
    _, start = env.reset(seed=1)
    total, steps, terminated, _, info = _rollout(env, planner_policy("affordance"), seed=1)
    assert terminated and info["report"] == "GraspConfirmed" and info["case_held"]
    ground_s = info["t"] - start["t"]
    assert 3.0 < ground_s < 40.0 and steps > 30
    assert total == pytest.approx(1.0 - 0.02 * ground_s, abs=1e-6)


def test_a_random_policy_episode_ends_and_the_same_seed_gives_the_same_episode():
    def run(seed: int) -> tuple:
        env = RetrieveEnv("pontoon", max_ground_s=8.0)
        env.action_space.seed(7)
        result = _rollout(env, lambda _obs: env.action_space.sample(), seed)
        env.close()
        return result

    first, second = run(11), run(11)
    assert first == second
    total, steps, terminated, truncated, info = first
    assert terminated or truncated
    assert total < 0.0 or info.get("case_held")


def test_walk_actions_move_the_robot_and_grasp_on_request():
    env = RetrieveEnv("flat", action_type="walk")
    obs, _ = env.reset(seed=2)
    assert env.action_space.shape == (3,)
    start = env._rig.world.truth().robot_xy
    for _ in range(30):  # 3 s at the gait's top speed, straight on
        obs, _, terminated, truncated, _ = env.step(np.array([1.0, 0.0, -1.0]))
        assert not (terminated or truncated)
    end = env._rig.world.truth().robot_xy
    assert np.hypot(end[0] - start[0], end[1] - start[1]) > 0.2
    with pytest.raises(ValueError, match="action_type"):
        RetrieveEnv("flat", action_type="joints")
    with pytest.raises(ValueError, match="scenario"):
        RetrieveEnv("moon")
