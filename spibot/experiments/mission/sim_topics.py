"""The simulation's view topics: what the 3D panel draws and what a replay needs.

- `/sim/state` (JSON, `spibot.SimState`, at `sim_state_rate_hz`, 30 Hz): {t, qpos, qvel,
  mocap_pos [[x, y, z] per mocap body], mocap_quat [[w, x, y, z] ...]}: the MuJoCo state a
  replay sets before mj_forward (the contract of `spibot replay`; keep the names);
- `/tf` (`foxglove.FrameTransforms`, same rate): the frame tree (`frame_tree`);
- `/scene` (`foxglove.SceneUpdate`, `scene_rate_hz`, 10 Hz): robot body and legs, case and
  drone (frame-locked to `/tf`), and the tether as a line from the winch to the top plate;
- `/scene/terrain` (`foxglove.SceneUpdate`, once at the start): the ground mesh and floor.
  A topic of its own: Foxglove re-reads the last message of each topic when it seeks.

After mj_step, MjData's body poses are those of the step's start (a step computes them, then
integrates qpos); the frames are therefore computed from the state itself, with
mj_kinematics on a scratch MjData: `/tf` and `/scene` show exactly what a replay of
`/sim/state` shows. The mission's own MjData is only read: logging never changes the mission.
"""

from __future__ import annotations

import mujoco
from foxglove.messages import (
    FrameTransforms,
    LinePrimitive,
    LinePrimitiveLineType,
    SceneEntity,
    SceneUpdate,
)

from spibot.experiments.mission.config import MissionLogParams
from spibot.experiments.mission.frame_tree import FrameTree
from spibot.experiments.mission.scene_geometry import SceneModel
from spibot.logs.foxglove_msgs import WORLD_FRAME, color, point3
from spibot.logs.json_schema import array, number, obj
from spibot.logs.mcap_log import McapLog
from spibot.logs.tf_topic import TF_TOPIC, log_transforms

SIM_STATE_TOPIC = "/sim/state"
SCENE_TOPIC = "/scene"
TERRAIN_TOPIC = "/scene/terrain"
TETHER_RGBA = (0.85, 0.85, 0.85, 1.0)
TETHER_THICKNESS_M = 0.004

_ROWS = array(array(number()))  # arrays of arrays: valid JSON Schema Foxglove cannot type
# mocap_* sit in patternProperties: JSON Schema validators check them, Foxglove (which reads
# only `properties` and refuses arrays of arrays) still reads the rest.
SIM_STATE_SCHEMA = obj(
    {
        "t": number("simulation time, s"),
        "qpos": array(number(), "MjData.qpos"),
        "qvel": array(number(), "MjData.qvel"),
    },
    "MuJoCo state for replay: set qpos, qvel, mocap_pos, mocap_quat, then mj_forward.",
) | {
    "patternProperties": {"^mocap_pos$": _ROWS, "^mocap_quat$": _ROWS},
    "required": ["t", "qpos", "qvel", "mocap_pos", "mocap_quat"],
}


class SimTopics:
    """Writes the simulation's view topics of one world at their rates."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, params: MissionLogParams):
        self.model, self.data = model, data
        self._scratch = mujoco.MjData(model)  # kinematics of the logged state, never stepped
        self._scratch_time: float | None = None
        self.tree = FrameTree(model)
        self.scene = SceneModel(model, self.tree)
        self._state_period = 1.0 / params.sim_state_rate_hz
        self._scene_period = 1.0 / params.scene_rate_hz
        self._next_state = 0.0
        self._next_scene = 0.0
        self._winch = model.site("winch").id
        self._anchor = model.site("tether_anchor").id

    def declare(self, log: McapLog) -> None:
        """Register the topics (schemas) before the first message."""
        log.add_topic(SIM_STATE_TOPIC, SIM_STATE_SCHEMA, "spibot.SimState")
        log.add_message_topic(TF_TOPIC, FrameTransforms)
        log.add_message_topic(SCENE_TOPIC, SceneUpdate)
        log.add_message_topic(TERRAIN_TOPIC, SceneUpdate)

    def start(self, log: McapLog, t: float = 0.0) -> None:
        """The ground (sent once)."""
        self.declare(log)
        stamp = log.clock.timestamp(t)
        log.write_message(TERRAIN_TOPIC, t, SceneUpdate(entities=self.scene.ground_entities(stamp)))

    def tick(self, log: McapLog, t: float) -> None:
        """After a control tick at time t: whatever is due."""
        if t + 1e-9 >= self._next_state:
            self._next_state += self._state_period
            self.write_state(log, t)
        if t + 1e-9 >= self._next_scene:
            self._next_scene += self._scene_period
            self.write_scene(log, t)

    def kinematics(self) -> mujoco.MjData:
        """A scratch MjData whose frames (xpos, xquat, site_xpos) are those of the state now."""
        d, scratch = self.data, self._scratch
        if self._scratch_time != d.time:
            scratch.qpos[:] = d.qpos
            scratch.mocap_pos[:] = d.mocap_pos
            scratch.mocap_quat[:] = d.mocap_quat
            mujoco.mj_kinematics(self.model, scratch)
            self._scratch_time = d.time
        return scratch

    def write_state(self, log: McapLog, t: float) -> None:
        """`/sim/state` and `/tf` now."""
        d = self.data
        log.write(
            SIM_STATE_TOPIC,
            t,
            {
                "t": t,
                "qpos": d.qpos.tolist(),
                "qvel": d.qvel.tolist(),
                "mocap_pos": d.mocap_pos.tolist(),
                "mocap_quat": d.mocap_quat.tolist(),
            },
        )
        log_transforms(log, t, self.tree.links(self.kinematics()))

    def tether_entity(self, log: McapLog, t: float) -> SceneEntity:
        """The wire, winch to top plate, in the world frame."""
        frames = self.kinematics()
        line = LinePrimitive(
            type=LinePrimitiveLineType.LineStrip,
            thickness=TETHER_THICKNESS_M,
            points=[point3(frames.site_xpos[s]) for s in (self._winch, self._anchor)],
            color=color(TETHER_RGBA),
        )
        return SceneEntity(
            timestamp=log.clock.timestamp(t), frame_id=WORLD_FRAME, id="tether", lines=[line]
        )

    def write_scene(self, log: McapLog, t: float) -> None:
        """`/scene`: every body entity and the tether now."""
        entities = self.scene.body_entities(log.clock.timestamp(t))
        entities.append(self.tether_entity(log, t))
        log.write_message(SCENE_TOPIC, t, SceneUpdate(entities=entities))
