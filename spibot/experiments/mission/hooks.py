"""Callbacks a caller can hang on a mission's loop: progress, video frames, test probes."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from spibot.robot.runtime import TickRecord
from spibot.sim.world import SimWorld


@dataclass
class MissionHooks:
    """Called after every tick, in this order: frame (at its period), on_tick, on_step."""

    on_tick: Callable[[float, str], None] | None = None  # (t, timeline label): progress bars
    frame_callback: Callable[[SimWorld], None] | None = None  # video capture
    frame_period_s: float = 0.1
    on_step: Callable[[SimWorld, TickRecord], None] | None = None  # tests and tools
    _t_next_frame: float = field(default=0.0, repr=False)

    def after_tick(self, t: float, label: str, world: SimWorld, record: TickRecord) -> None:
        if self.frame_callback is not None and t >= self._t_next_frame:
            self._t_next_frame += self.frame_period_s
            self.frame_callback(world)
        if self.on_tick is not None:
            self.on_tick(t, label)
        if self.on_step is not None:
            self.on_step(world, record)
