"""`spibot/Retrieve-v0`: one ground phase of a simulated mission as a Gymnasium environment.

An episode starts where the robot's runtime receives StartMission (the drone has lowered it
about 1 m from the case; `reset` flies the mission up to there) and ends when the robot reports
to the drone: GraspConfirmed or a RetryRequest (terminated), or when `max_ground_s` of
simulated time have passed (truncated; the drone's own ground timeout is 60 s). Everything
else is the ordinary mission: the same world, radio, drone manager and robot runtime; only the
robot's planner is replaced by the agent's action.

Observation (float32, the robot's own estimates, never the simulator's truth):
    [heading_error_rad (signed, + = target to the left), distance_m, over_target (0/1),
     unstable (0/1), landed (0/1), tilt_rad, grasp_failed (0/1), time_on_ground_s]
Actions (`action_type`):
    "discrete": Discrete(6), the paper's actions in TABLE I order: stabilizing, aligning,
        approaching, forward_approaching, grasping, retry (each runs its behaviour).
    "walk": Box(3) in [-1, 1]: forward speed and turn rate as fractions of the gait's limits,
        and grasp (> 0: the grasping behaviour instead of walking).
Each step holds the action for `frame_skip` control ticks (default 5 = 0.1 s).
Reward (the simulator's truth is used here only): -0.02 per simulated second; at the end +1
for a GraspConfirmed while the case is in the legs (world truth: touching the robot), -1 for a
GraspConfirmed on nothing, -0.5 for a RetryRequest; nothing for a truncation.
`render_mode="rgb_array"`: the drone camera's view (the scene as the drone sees it).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from spibot.core.actions import SELECTABLE_ACTIONS, Action
from spibot.core.gait import max_forward_speed_mps, max_yaw_rate_radps
from spibot.core.mission_state import MissionState
from spibot.core.planners.base import Decision
from spibot.experiments.mission.config import MissionConfig
from spibot.experiments.mission.rig import MissionRig, RigTick, build_rig
from spibot.world.scenarios import SCENARIOS, sample_episode

TIME_PENALTY_PER_S = 0.02
GRASP_REWARD = 1.0
FALSE_GRASP_REWARD = -1.0
RETRY_REWARD = -0.5
MAX_DISTANCE_M = 10.0
START_TIMEOUT_S = 120.0  # the drone lowers the robot in ~40 s; beyond this, reset fails


class _AgentPlanner:
    """Stands in for the robot's planner: answers the action the agent chose."""

    name = "agent"

    def __init__(self) -> None:
        self.action = Action.STABILIZING

    def reset(self) -> None:
        pass

    def decide(self, state: MissionState, t: float) -> Decision:
        return Decision(self.action, {"source": "agent"})


class RetrieveEnv(gym.Env):
    """The ground phase: from StartMission to the robot's report (module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scenario: str = "pontoon",
        action_type: str = "discrete",
        frame_skip: int = 5,
        max_ground_s: float = 60.0,
        render_mode: str | None = None,
        config: MissionConfig | None = None,
        render_size: tuple[int, int] = (320, 240),
    ) -> None:
        if scenario not in SCENARIOS:
            raise ValueError(f"scenario: {scenario!r} is not one of {sorted(SCENARIOS)}")
        if action_type not in ("discrete", "walk"):
            raise ValueError(f"action_type: {action_type!r} is not 'discrete' or 'walk'")
        if frame_skip < 1:
            raise ValueError(f"frame_skip: {frame_skip} must be >= 1")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: {render_mode!r} is not None or 'rgb_array'")
        self.scenario = scenario
        self.action_type = action_type
        self.frame_skip = frame_skip
        self.max_ground_s = max_ground_s
        self.render_mode = render_mode
        self.config = config or MissionConfig()
        self.render_size = render_size
        high = np.array(
            [math.pi, MAX_DISTANCE_M, 1.0, 1.0, 1.0, math.pi, 1.0, max_ground_s + 1.0],
            dtype=np.float32,
        )
        low = np.array([-math.pi, 0, 0, 0, 0, 0, 0, 0], dtype=np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        if action_type == "discrete":
            self.action_space: spaces.Space = spaces.Discrete(len(SELECTABLE_ACTIONS))
        else:
            self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        gait = self.config.runtime.behaviours.gait
        self._v_max = max_forward_speed_mps(gait)
        self._w_max = max_yaw_rate_radps(gait)
        self._rig: MissionRig | None = None
        self._planner = _AgentPlanner()
        self._t_start = 0.0
        self._t = 0.0
        self._camera = None

    # --- Gymnasium API ---------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        """A new mission of the scenario, flown until the robot's StartMission.

        The mission's seed: `seed` if given, else one drawn from the environment's generator
        (itself seeded by the first `reset(seed=...)`), so a seed gives the same episode.
        """
        super().reset(seed=seed)
        mission_seed = int(seed if seed is not None else self.np_random.integers(2**31))
        self._close_camera()
        spec = sample_episode(self.scenario, mission_seed)
        self._rig = build_rig(spec, self.config, "affordance")
        self._rig.robot.planner = self._planner  # the agent decides from here on
        self._planner.action = Action.STABILIZING
        tick = None
        while self._rig.robot.mode != "ground":
            tick = self._rig.advance()
            if tick.t > START_TIMEOUT_S or self._rig.drone.done:
                raise RuntimeError(
                    f"{self.scenario} seed {mission_seed}: no StartMission by t = {tick.t:.1f} s"
                )
        assert tick is not None
        self._t_start = self._t = tick.t
        info = {"seed": mission_seed, "t": tick.t}
        return self._observation(tick), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._rig is None:
            raise RuntimeError("call reset() before step()")
        self._apply(action)
        reward, terminated, report = 0.0, False, None
        tick: RigTick | None = None
        for _ in range(self.frame_skip):
            tick = self._rig.advance()
            report = self._report_in(tick.record.sent)
            if report is not None:
                terminated = True
                break
        assert tick is not None
        dt = tick.t - self._t
        self._t = tick.t
        reward -= TIME_PENALTY_PER_S * dt
        info: dict[str, Any] = {"t": tick.t, "action": str(self._planner.action)}
        if report == "GraspConfirmed":
            held = self._rig.world.truth().target_touching_robot
            reward += GRASP_REWARD if held else FALSE_GRASP_REWARD
            info.update(report=report, case_held=held)
        elif report is not None:
            reward += RETRY_REWARD
            info["report"] = report
        truncated = not terminated and tick.t - self._t_start >= self.max_ground_s
        return self._observation(tick), float(reward), terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self._rig is None:
            return None
        import cv2

        from spibot.sim.drone_camera import SimDroneCamera

        if self._camera is None:
            w, h = self.render_size
            self._camera = SimDroneCamera.for_world(self._rig.world, w, h)
        grey = self._camera.grab(self._t).image
        return cv2.cvtColor(grey, cv2.COLOR_GRAY2RGB)

    def close(self) -> None:
        self._close_camera()
        self._rig = None

    # --- helpers ---------------------------------------------------------------------------
    def _apply(self, action: Any) -> None:
        assert self._rig is not None
        behaviours = self._rig.robot.behaviours
        if self.action_type == "discrete":
            self._planner.action = SELECTABLE_ACTIONS[int(action)]
            behaviours.walk_override = None
            return
        v, w, grasp = (float(x) for x in np.clip(np.asarray(action, dtype=float), -1.0, 1.0))
        if grasp > 0.0:
            self._planner.action = Action.GRASPING
            behaviours.walk_override = None
        else:
            self._planner.action = Action.APPROACHING
            behaviours.walk_override = (v * self._v_max, w * self._w_max)

    @staticmethod
    def _report_in(sent: list[str]) -> str | None:
        for label in sent:
            if label.startswith("GraspConfirmed"):
                return "GraspConfirmed"
            if label.startswith("RetryRequest"):
                return label
        return None

    def _observation(self, tick: RigTick) -> np.ndarray:
        assert self._rig is not None
        s = tick.record.state
        estimator = self._rig.robot.estimator
        obs = np.array(
            [
                s["heading_error_rad"],
                min(s["distance_m"], MAX_DISTANCE_M),
                float(s["over_target"]),
                float(s["unstable"]),
                float(s["landed"]),
                estimator.tilt.tilt_rad,
                float(estimator.grasp_failed),
                tick.t - self._t_start,
            ],
            dtype=np.float32,
        )
        return np.clip(obs, self.observation_space.low, self.observation_space.high)

    def _close_camera(self) -> None:
        if self._camera is not None:
            self._camera.close()
            self._camera = None
