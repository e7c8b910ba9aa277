"""The mission's fault plan wired to the simulated world: build, attach, arm on events, report.

`MissionFaults(events)` turns the plan (spibot.world.fault_plan) into what each injector
needs: sensor FaultSpecs in the world's parameters (before the world is built), armed faults
handed to the servo bus, the winch, the drone and the perception wrapper (after), radio
outages and bursts given to the channel. `after_tick(t, rig)` watches the mission's events
(first descent, first StartMission, first closing stroke, lift, stow) and arms the faults
that count from them. Without a plan none of this exists, and the mission is unchanged.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from spibot.drone.phases import Phase
from spibot.sim.params import WorldParams
from spibot.world.fault_plan import SENSOR_DEVICES, ArmedFault, FaultEvent
from spibot.world.faults import FaultSpec, SensorFaults
from spibot.world.perception_faults import FaultyDetector

if TYPE_CHECKING:
    from spibot.devices import TargetDetector
    from spibot.experiments.mission.rig import MissionRig
    from spibot.link.sik_channel import SikChannel
    from spibot.sim.world import SimWorld

FOREVER_S = 1e6  # the length of a permanent radio fault
DRONE_EVENTS = {"descent": Phase.LOWER, "ground": Phase.GROUND, "lift": Phase.LIFT}
DRONE_EVENTS["stow"] = Phase.STOW


def _sensor_fields(device: str) -> tuple[str, ...]:
    return ("us_front", "us_rear") if device == "ultrasonics" else (device,)


class MissionFaults:
    """The armed faults of one mission and the specs the sensors hold."""

    def __init__(self, events: list[FaultEvent]) -> None:
        self.armed = [ArmedFault(e) for e in events]
        self.specs: dict[int, list[FaultSpec]] = {}  # armed index -> the sensors' specs
        for i, fault in enumerate(self.armed):
            if fault.event.device in SENSOR_DEVICES:
                fields = _sensor_fields(fault.event.device)
                self.specs[i] = [fault.event.sensor_spec() for _ in fields]
        self.event_times: dict[str, float] = {"start": 0.0}
        self._channel: SikChannel | None = None

    def world_params(self, params: WorldParams) -> WorldParams:
        """The world's parameters with the plan's sensor faults in (the specs the sensors'
        injectors will hold: arming one later is seen by its sensor)."""
        faults = {name: getattr(params.faults, name) for name in SensorFaults.model_fields}
        for i, specs in self.specs.items():
            for name, spec in zip(_sensor_fields(self.armed[i].event.device), specs, strict=True):
                faults[name] = spec
        return params.model_copy(update={"faults": SensorFaults.model_construct(**faults)})

    def attach(self, world: SimWorld, channel: SikChannel) -> None:
        """Hand the faults to the devices that model them (the world is built)."""
        world.servos.set_faults(self.armed)
        world.winch.set_faults(self.armed)
        world.drone.set_faults(self.armed)
        self._channel = channel
        for fault in self.armed:
            if fault.armed:
                self._arm_radio(fault)

    def wrap_detector(self, detector: TargetDetector, world: SimWorld) -> TargetDetector:
        """The drone's detector behind the perception faults (itself if there are none)."""
        if not any(f.event.device == "perception" for f in self.armed):
            return detector
        return FaultyDetector(detector, self.armed, lambda: float(world.data.time))

    def _arm_radio(self, fault: ArmedFault) -> None:
        event = fault.event
        if event.device != "radio" or self._channel is None:
            return
        length = FOREVER_S if fault.t_off is None else fault.t_off - fault.t_on
        if event.kind == "outage":
            self._channel.add_outage(fault.t_on, length)
        else:
            self._channel.add_burst(fault.t_on, length, event.level)

    def after_tick(self, t: float, rig: MissionRig) -> None:
        """Arm the faults whose event happened this tick."""
        for name in self._events_now(rig):
            self.event_times[name] = t
            for i, fault in enumerate(self.armed):
                if fault.event.after != name or fault.armed:
                    continue
                fault.arm(t)
                for spec in self.specs.get(i, ()):
                    spec.arm(fault.t_on, fault.event.length_s)
                self._arm_radio(fault)

    def _events_now(self, rig: MissionRig) -> list[str]:
        new = []
        for name, phase in DRONE_EVENTS.items():
            if name not in self.event_times and rig.drone.phase is phase:
                new.append(name)
        grasp = rig.robot.behaviours.grasp
        if "grasp" not in self.event_times and grasp is not None and grasp.phase == "closing":
            new.append("grasp")
        return new

    def injected(self) -> list[dict]:
        """The plan as it happened: each fault, its onset and end (None: never armed / open)."""
        out = []
        for fault in self.armed:
            on = round(fault.t_on, 3) if fault.armed else None
            off = None if fault.t_off is None or not fault.armed else round(fault.t_off, 3)
            out.append(
                {
                    "name": fault.event.name,
                    "device": fault.event.device,
                    "kind": fault.event.kind,
                    "t_on": on,
                    "t_off": off,
                    "severity": fault.event.level,
                }
            )
        return out
