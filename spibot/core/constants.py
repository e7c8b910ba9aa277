"""Physical and timing constants shared by every layer: one place for each fact.

Two gravities on purpose: `GRAVITY_MPS2` is the world's (MuJoCo's default `opt.gravity`, 9.81),
used wherever a weight or a thrust is computed; `STANDARD_GRAVITY_MPS2` is the definition of
the unit "g" (9.80665, ISO 80000-3), used to convert datasheet figures given in g or mg (the
MPU6050's LSB/g, its noise in ug/sqrt(Hz)).
"""

from __future__ import annotations

GRAVITY_MPS2 = 9.81
STANDARD_GRAVITY_MPS2 = 9.80665

PHYSICS_TIMESTEP_S = 0.002
"""MuJoCo step (docs/architecture.md)."""

CONTROL_PERIOD_S = 0.02
"""Control tick of the robot, the drone manager and the world: 50 Hz, as the JetHexa's own loop."""

CONTROL_RATE_HZ = 1.0 / CONTROL_PERIOD_S
