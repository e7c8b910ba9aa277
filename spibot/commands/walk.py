"""`spibot walk`: walk the simulated robot with the tripod gait and measure what it achieved.

The body is moved only by physics (feet pushing on the ground); the gait runs at 50 Hz and
commands the SimServoBus like the real bus (target + 20 ms move time).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from spibot.config import load_model
from spibot.core.gait import GaitParams, TripodGait, clip_command
from spibot.core.leg_geometry import JOINT_NAMES
from spibot.sim import scene
from spibot.sim.servo_bus import SimServoBus

SETTLE_S = 0.5  # stand still before walking (the robot drops 2 mm onto its feet)
FALL_TILT_RAD = np.deg2rad(45.0)
PROBE_EVERY = 5  # ticks between pose samples (0.1 s: yaw changes < 0.2 rad between samples)


class WalkProbe:
    """Body pose bookkeeping: body-frame forward/lateral displacement, yaw, tilt, falls."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model = model
        self.data = data
        self._body = model.body("spibot").id
        # Hull = body box and top plate; ground = every geom fixed to the world body.
        self._is_floor = model.geom_bodyid == 0
        self._is_hull = np.zeros(model.ngeom, dtype=bool)
        self._is_hull[[model.geom(n).id for n in ("body", "top_plate")]] = True
        self.reset()

    def reset(self) -> None:
        self.forward_m = 0.0
        self.lateral_m = 0.0
        self.yaw_change_rad = 0.0
        self.max_tilt_rad = 0.0
        self.hull_touched = False
        self._pos = self.data.xpos[self._body, :2].copy()
        self._yaw = self.yaw()

    def yaw(self) -> float:
        r = self.data.xmat[self._body].reshape(3, 3)
        return float(np.arctan2(r[1, 0], r[0, 0]))

    def tilt(self) -> float:
        return float(np.arccos(np.clip(self.data.xmat[self._body][8], -1.0, 1.0)))

    def update(self) -> None:
        pos = self.data.xpos[self._body, :2].copy()
        yaw = self.yaw()
        dyaw = (yaw - self._yaw + np.pi) % (2 * np.pi) - np.pi
        mid = self._yaw + dyaw / 2
        delta = pos - self._pos
        self.forward_m += float(delta @ (np.cos(mid), np.sin(mid)))
        self.lateral_m += float(delta @ (-np.sin(mid), np.cos(mid)))
        self.yaw_change_rad += dyaw
        self._pos, self._yaw = pos, yaw
        self.max_tilt_rad = max(self.max_tilt_rad, self.tilt())
        if self.data.ncon and not self.hull_touched:
            geoms = self.data.contact.geom
            hull = self._is_hull[geoms]
            floor = self._is_floor[geoms]
            touching = (hull[:, 0] & floor[:, 1]) | (hull[:, 1] & floor[:, 0])
            self.hull_touched = bool(touching.any())

    @property
    def fell(self) -> bool:
        return self.max_tilt_rad > FALL_TILT_RAD or self.hull_touched


def run_walk(
    terrain: str = "flat",
    v: float = 0.15,
    omega: float = 0.0,
    seconds: float = 5.0,
    seed: int = 0,
    gait_params: GaitParams | None = None,
    servo_substeps: int = 2,
) -> dict:
    """Walk for `seconds` after a short settle; speeds are measured after the stride ramp.

    servo_substeps: how many times per 20 ms tick the servo ramp is written to the actuators
    (10 = every physics step; 2 is indistinguishable in the gait and twice as fast).
    """
    gait = TripodGait(gait_params)
    if terrain not in scene.bench_scene_names():
        return _walk_in_world(terrain, v, omega, seconds, seed, gait)
    # No target case and a long slack tether: this measures walking only (the robot alone).
    model = scene.load_model(terrain, seed, {"with_target": False, "tether_length_m": 100.0})
    data = mujoco.MjData(model)
    bus = SimServoBus(model, data)
    tick = gait.params.tick_s
    steps = round(tick / model.opt.timestep)
    if steps % servo_substeps:
        raise ValueError(f"servo_substeps must divide the {steps} physics steps of a tick")
    chunk = steps // servo_substeps

    def advance() -> None:
        for _ in range(servo_substeps):
            bus.apply(data.time + chunk * model.opt.timestep / 2)  # mid-chunk setpoint
            mujoco.mj_step(model, data, nstep=chunk)

    stand = gait.joints_at(0.0)
    scene.place_robot(model, data)
    data.qpos[[model.jnt_qposadr[model.joint(n).id] for n in JOINT_NAMES]] = stand
    mujoco.mj_forward(model, data)
    bus.reset(stand)
    return _settle_and_measure(
        model, data, gait, bus.move, advance, terrain, v, omega, seconds, seed
    )


def run_walk_command(
    terrain: str, v: float, omega: float, seconds: float, seed: int, config_path: Path | None
) -> dict:
    """`spibot walk`: the gait parameters from `config_path` (YAML of GaitParams), then walk."""
    gait_params = load_model(GaitParams, config_path)
    return run_walk(terrain, v, omega, seconds, seed, gait_params=gait_params)


def _settle_and_measure(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    gait: TripodGait,
    move: Callable[[np.ndarray, float], None],
    advance: Callable[[], None],
    terrain: str,
    v: float,
    omega: float,
    seconds: float,
    seed: int,
) -> dict:
    """Settle, walk `seconds` with the gait, measure after the stride ramp; the result dict."""
    tick = gait.params.tick_s
    for _ in range(round(SETTLE_S / tick)):
        advance()
    probe = WalkProbe(model, data)
    n_ticks = round(seconds / tick)
    warmup = min(n_ticks // 2, round((gait.params.ramp_time_s + gait.params.period_s / 2) / tick))
    measured_from = data.time
    for k in range(n_ticks):
        if k == warmup:
            probe.reset()
            measured_from = data.time
        move(gait.step(v, omega), tick)
        advance()
        if k % PROBE_EVERY == 0 or k == n_ticks - 1:
            probe.update()
    duration = data.time - measured_from
    v_clip, w_clip = clip_command(v, omega, gait.params)
    return {
        "terrain": terrain,
        "seed": seed,
        "commanded_v_mps": v,
        "commanded_omega_radps": omega,
        "clipped_v_mps": v_clip,
        "clipped_omega_radps": w_clip,
        "seconds": seconds,
        "measured_s": duration,
        "forward_speed_mps": probe.forward_m / duration,
        "yaw_rate_radps": probe.yaw_change_rad / duration,
        "lateral_drift_m": probe.lateral_m,
        "max_tilt_deg": float(np.rad2deg(probe.max_tilt_rad)),
        "fell": probe.fell,
    }


def _walk_in_world(
    terrain: str, v: float, omega: float, seconds: float, seed: int, gait: TripodGait
) -> dict:
    """Walk on a retrieval-world terrain (heightfield, moving deck, wind on the robot).

    The robot stands at the episode's landing point facing away from the case, with the wire
    slack, so it walks free of the case for a few metres.
    """
    from spibot.sim.world import SimWorld
    from spibot.world.scenarios import sample_episode

    spec = sample_episode(terrain, seed)  # ConfigError for unknown names
    world = SimWorld(spec)
    model, data = world.model, world.data
    land = spec.landings[0]
    yaw = float(np.arctan2(land.y - spec.target.y, land.x - spec.target.x))
    z = world.surface_z_below(land.x, land.y) + scene.ROBOT_START_Z + 0.01
    scene.place_robot(model, data, land.x, land.y, yaw, z)
    world.winch.set_paid_out(world.winch.p.max_paid_out_m)
    stand = gait.joints_at(0.0)
    data.qpos[[model.jnt_qposadr[model.joint(n).id] for n in JOINT_NAMES]] = stand
    mujoco.mj_forward(model, data)
    world.servos.reset(stand)
    return _settle_and_measure(
        model, data, gait, world.servos.move, world.step, terrain, v, omega, seconds, seed
    )
