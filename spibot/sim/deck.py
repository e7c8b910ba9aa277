"""The moving deck's kinematic drive: the deck body follows its `DeckMotion` step by step.

A moving deck (pontoon, ship deck) is a heavy free body (joint `deck_root`) carrying the
terrain. Before every physics step its pose and velocity are written from a table of the
analytic motion, so contacts see the deck's real velocity and the robot and the case ride on
it by friction only.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from spibot.world.deck_motion import rotation_matrix

if TYPE_CHECKING:
    from spibot.world.deck_motion import DeckMotion


class DeckDrive:
    """Writes the deck's free joint from `motion`, tabulated `chunk_s` seconds at a time."""

    def __init__(
        self, model: mujoco.MjModel, data: mujoco.MjData, motion: DeckMotion, chunk_s: float
    ) -> None:
        self.model = model
        self.data = data
        self.motion = motion
        jid = model.joint("deck_root").id
        qadr, vadr = model.jnt_qposadr[jid], model.jnt_dofadr[jid]
        self._qpos = data.qpos[qadr : qadr + 7]
        self._qvel = data.qvel[vadr : vadr + 6]
        self._dt = model.opt.timestep
        self._chunk_n = round(chunk_s / self._dt)
        self._tables: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def _table(self, chunk: int) -> tuple[np.ndarray, np.ndarray]:
        """(qpos rows, qvel rows) of one chunk, one row per physics step."""
        table = self._tables.get(chunk)
        if table is None:
            n = self._chunk_n
            t = (chunk * n + np.arange(n)) * self._dt
            pos, _ = self.motion.pose(t)
            quat = self.motion.quat(t)
            lin, _ = self.motion.velocity(t)
            ang = self.motion.angular_velocity(t, "body")
            table = (np.hstack([pos, quat]), np.hstack([lin, ang]))
            self._tables = {chunk: table}  # keep only the current chunk
        return table

    def write(self, t: float) -> None:
        """Set the deck's pose and velocity for time t (a multiple of the timestep)."""
        n = self._chunk_n
        k = round(t / self._dt)
        qpos, qvel = self._table(k // n)
        self._qpos[:] = qpos[k % n]
        self._qvel[:] = qvel[k % n]

    def carry_onto_deck(self, body: int) -> None:
        """Carry a free body (the case) from the deck's rest frame into its pose at t = 0.

        The scene places the case on the terrain as if the deck were at rest; the deck starts
        wherever its motion is at t = 0 (up to ~0.3 m heave and a few degrees of roll/pitch
        at SS3-SS4). Left there, the case began buried up to 6 cm in the deck plating, the
        ultrasonic sensors saw a 4 cm "case" (under their 5 cm margin) and ship-deck missions
        ended in target_lost."""
        m, d = self.model, self.data
        jid = m.body_jntadr[body]
        adr, vadr = m.jnt_qposadr[jid], m.jnt_dofadr[jid]
        pos, rpy = self.motion.pose(0.0)
        lever = rotation_matrix(rpy) @ d.qpos[adr : adr + 3]  # deck origin -> case, world
        d.qpos[adr : adr + 3] = pos + lever
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, self.motion.quat(0.0), d.qpos[adr + 3 : adr + 7].copy())
        d.qpos[adr + 3 : adr + 7] = quat
        lin, _ = self.motion.velocity(0.0)  # the case rides along: no jolt at the first contact
        d.qvel[vadr : vadr + 3] = lin + np.cross(self.motion.angular_velocity(0.0, "world"), lever)
