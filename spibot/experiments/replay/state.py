"""One logged simulation state (`/sim/state`): what it takes to redraw the world at time t.

The mission log writes, about 30 times a second, `{t, qpos, qvel, mocap_pos, mocap_quat}` of
the MuJoCo data (mocap bodies: the drone, and whatever else is driven kinematically). Set on a
model rebuilt from the same scenario and seed and followed by `mj_forward`, it gives every body
pose of that moment: the picture, and the ground truth it came from.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

SIM_STATE_TOPIC = "/sim/state"


@dataclass(frozen=True)
class SimState:
    """The MuJoCo state of one instant (arrays are copies, never views of live data)."""

    t: float
    qpos: np.ndarray
    qvel: np.ndarray
    mocap_pos: np.ndarray  # (nmocap, 3)
    mocap_quat: np.ndarray  # (nmocap, 4), w x y z

    @classmethod
    def of_data(cls, data: mujoco.MjData) -> SimState:
        """The state of live MuJoCo data now."""
        return cls(
            t=float(data.time),
            qpos=data.qpos.copy(),
            qvel=data.qvel.copy(),
            mocap_pos=data.mocap_pos.copy(),
            mocap_quat=data.mocap_quat.copy(),
        )

    @classmethod
    def from_message(cls, payload: dict[str, Any], t: float | None = None) -> SimState:
        """A `/sim/state` message (its own `t`, else the log time `t`). KeyError if incomplete."""
        stamp = payload.get("t", t)
        if stamp is None:
            raise KeyError("t")
        return cls(
            t=float(stamp),
            qpos=np.asarray(payload["qpos"], dtype=float),
            qvel=np.asarray(payload["qvel"], dtype=float),
            mocap_pos=np.asarray(payload["mocap_pos"], dtype=float).reshape(-1, 3),
            mocap_quat=np.asarray(payload["mocap_quat"], dtype=float).reshape(-1, 4),
        )

    def to_message(self) -> dict[str, Any]:
        """The `/sim/state` payload (JSON lists)."""
        return {
            "t": self.t,
            "qpos": self.qpos.tolist(),
            "qvel": self.qvel.tolist(),
            "mocap_pos": self.mocap_pos.tolist(),
            "mocap_quat": self.mocap_quat.tolist(),
        }

    def fits(self, model: mujoco.MjModel) -> bool:
        """Whether the arrays have the sizes of `model` (the same scene)."""
        return (
            self.qpos.shape == (model.nq,)
            and self.qvel.shape == (model.nv,)
            and self.mocap_pos.shape == (model.nmocap, 3)
            and self.mocap_quat.shape == (model.nmocap, 4)
        )

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Write the state into `data` and recompute every derived quantity (mj_forward)."""
        if not self.fits(model):
            raise ValueError(
                f"state of sizes nq={self.qpos.size}, nv={self.qvel.size}, "
                f"nmocap={len(self.mocap_pos)} does not fit the model (nq={model.nq}, "
                f"nv={model.nv}, nmocap={model.nmocap})"
            )
        data.time = self.t
        data.qpos[:] = self.qpos
        data.qvel[:] = self.qvel
        data.mocap_pos[:] = self.mocap_pos
        data.mocap_quat[:] = self.mocap_quat
        mujoco.mj_forward(model, data)
