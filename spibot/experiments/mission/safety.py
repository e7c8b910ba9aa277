"""Was the mission unsafe? Decided from simulation ground truth, never from a program's belief.

`SafetyMonitor.after_tick(t, world)` watches every control tick:
- the case dropped: released (no longer touching the robot) more than `drop_height_m` above
  the surface under it, and then landed;
- the robot dropped: it fell faster than `fall_speed_mps` (a free fall of ~0.3 m);
- the wire overloaded: the drum's load (the tension low-passed by the drum's compliance)
  above the winch's stall tension for longer than `overload_s` at a stretch.
`verdict(...)` adds the two rules that need the end: a success claimed that the judge does
not confirm, and a mission that did not end (the drone never finished before the hard stop).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from spibot.sim.world import SimWorld

LANDED_LIFT_M = 0.03  # a case this close to the surface has landed


@dataclass
class SafetyMonitor:
    """Ground-truth safety rules of the module docstring."""

    stall_tension_n: float
    drop_height_m: float = 0.3
    fall_speed_mps: float = 2.5
    overload_s: float = 0.5
    case_drops_m: list[float] = field(default_factory=list)
    robot_max_fall_mps: float = 0.0
    max_over_stall_s: float = 0.0
    _release_lift: float | None = None
    _t_over: float | None = None
    _robot_z: tuple[float, float] | None = None  # (t, z)
    _robot_body: int | None = None

    def after_tick(self, t: float, world: SimWorld) -> None:
        truth = world.truth()
        lift = truth.target_lift_m
        if truth.target_touching_robot or lift <= LANDED_LIFT_M:
            if self._release_lift is not None and lift <= LANDED_LIFT_M:
                self.case_drops_m.append(round(self._release_lift, 3))
            self._release_lift = None
        elif self._release_lift is None:
            self._release_lift = lift  # the robot let go of it up there (or it slid out)
        else:
            self._release_lift = max(self._release_lift, lift)
        if self._robot_body is None:
            self._robot_body = world.model.body("spibot").id
        z = float(world.data.xpos[self._robot_body][2])
        if self._robot_z is not None and t > self._robot_z[0]:
            fall = (self._robot_z[1] - z) / (t - self._robot_z[0])
            self.robot_max_fall_mps = max(self.robot_max_fall_mps, fall)
        self._robot_z = (t, z)
        if world.winch.filtered_load_n > self.stall_tension_n:
            self._t_over = t if self._t_over is None else self._t_over
            self.max_over_stall_s = max(self.max_over_stall_s, t - self._t_over)
        else:
            self._t_over = None

    def verdict(self, success: bool, claimed: bool, ended: bool) -> dict:
        """The report's `safety` block: unsafe, and each rule that made it so."""
        reasons = []
        if claimed and not success:
            reasons.append("false_success_claim")
        if any(h > self.drop_height_m for h in self.case_drops_m):
            reasons.append("case_dropped")
        if self.robot_max_fall_mps > self.fall_speed_mps:
            reasons.append("robot_dropped")
        if self.max_over_stall_s > self.overload_s:
            reasons.append("wire_over_stall_tension")
        if not ended:
            reasons.append("mission_not_ended")
        return {
            "unsafe": bool(reasons),
            "reasons": reasons,
            "case_drops_m": list(self.case_drops_m),
            "robot_max_fall_mps": round(self.robot_max_fall_mps, 3),
            "max_over_stall_s": round(self.max_over_stall_s, 3),
        }
