"""What the simulated sensors share: finding MuJoCo objects by name, their fault spec, their
sample clock.
"""

from __future__ import annotations

import math

import mujoco

from spibot.world.faults import FaultSpec, SensorFaults


def find_id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    """Id of the named object; KeyError naming what is missing."""
    idx = mujoco.mj_name2id(model, kind, name)
    if idx < 0:
        raise KeyError(f"MuJoCo model has no {kind.name.removeprefix('mjOBJ_').lower()} {name!r}")
    return idx


def pick_fault(faults: FaultSpec | SensorFaults | None, field: str) -> FaultSpec:
    """This sensor's fault spec: its field of a SensorFaults, or the spec itself."""
    if isinstance(faults, SensorFaults):
        return getattr(faults, field)
    return faults if faults is not None else FaultSpec()


def next_slot(t: float, first: float, period: float) -> float:
    """First time first + k*period (k integer >= 0) strictly after t."""
    if t < first:
        return first
    return first + (math.floor((t - first) / period + 1e-9) + 1) * period
