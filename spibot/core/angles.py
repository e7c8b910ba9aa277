"""Angle helpers shared by every layer (one definition of "wrapped")."""

from __future__ import annotations

import math


def wrap_angle(a: float) -> float:
    """Angle into (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi
