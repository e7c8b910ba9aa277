"""The mission rig: one MuJoCo world and the two programs (robot, drone) wired to it.

The robot runtime and the drone's mission manager are the code that would run on the Jetson
and on the companion computer; here they see the world through the device protocols and talk
over a simulated SiK radio that carries real MAVLink 2 frames.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from spibot.core.planners import make_planner
from spibot.drone.mission_manager import MissionManager
from spibot.experiments.mission.config import MissionConfig
from spibot.experiments.mission.faults import MissionFaults
from spibot.experiments.mission.flight_bridge import MavlinkBridge, open_bridge
from spibot.experiments.mission.link_report import link_block
from spibot.experiments.mission.perception import NEEDED_PHASES, MissionPerception
from spibot.link import codec
from spibot.link.endpoint import LinkEndpoint
from spibot.link.intruder import IntruderFrame, schedule_intruder
from spibot.link.keys import LinkKey, ephemeral_key
from spibot.link.signing import sim_clock
from spibot.link.sik_channel import SikChannel
from spibot.robot.devices import RobotDevices
from spibot.robot.runtime import RobotRuntime, TickRecord
from spibot.sim.world import SimWorld
from spibot.world.scenarios import EpisodeSpec

# The drone's camera sees the case from above: its estimate of the target's world position is
# off by a few cm, drawn once per mission (the perception model's ground error).
TARGET_GUESS_SIGMA_M = 0.03


@dataclass(frozen=True)
class RigTick:
    """One control tick of the whole rig: the time, the robot's record, the drone's phase."""

    t: float
    record: TickRecord
    drone_phase: str


@dataclass
class MissionRig:
    """A world, the radio between the programs, the robot runtime and the drone manager."""

    world: SimWorld
    channel: SikChannel
    robot_link: LinkEndpoint
    drone_link: LinkEndpoint
    robot: RobotRuntime
    drone: MissionManager
    bridge: MavlinkBridge | None = None  # `flight: mavlink`: MAVLink between drone and world
    perception: MissionPerception | None = None  # the manager's detector (model or camera)
    faults: MissionFaults | None = None  # the fault plan, armed as its events happen

    def advance(self) -> RigTick:
        """Physics one control tick, then the radio, the robot and the drone, in that order.

        Raises SimulationDiverged (from the world) when MuJoCo had to reset.
        """
        t = self.world.step()
        if self.perception is not None:
            self.perception.after_step(t)  # camera frames when wanted; truth for the report
        self.channel.advance(t)
        record = self.robot.tick(t)
        if self.bridge is not None:
            self.bridge.step(t)  # the autopilot link: targets in, telemetry out
        phase = self.drone.step(t)
        if self.faults is not None:
            self.faults.after_tick(t, self)
        return RigTick(t, record, phase)

    def links(self) -> tuple[tuple[str, LinkEndpoint], ...]:
        """Both link endpoints, by the name their MCAP topic uses."""
        return (("robot", self.robot_link), ("drone", self.drone_link))

    def link_stats(self, drone_summary: object = None) -> dict:
        """The report's `link` block (spibot.experiments.mission.link_report).

        `drone_summary`: the drone's MissionSummary, whose link losses the block repeats.
        """
        return link_block(self.channel, self.robot_link, self.drone_link, self.robot, drone_summary)

    def close(self) -> None:
        """At mission end: both endpoints save their signing state (a key file's .state)."""
        self.robot_link.close()
        self.drone_link.close()
        if self.bridge is not None:
            self.bridge.close()
        if self.perception is not None:
            self.perception.close()

    def flight_stats(self) -> dict | None:
        """The report's `flight` block with `flight: mavlink` (None with `direct`)."""
        return None if self.bridge is None else self.bridge.report()


def build_rig(
    spec: EpisodeSpec,
    config: MissionConfig,
    planner: str,
    key: LinkKey | None = None,
    intruder: Iterable[IntruderFrame] | None = None,
) -> MissionRig:
    """Assemble the world of `spec` and both programs configured by `config`.

    `key`: the signing key both ends share (default: one drawn from the link seed);
    `intruder`: raw frames a third radio injects into the channel (spibot.link.intruder).
    """
    faults = MissionFaults(config.faults) if config.faults else None
    world = SimWorld(spec, config.world if faults is None else faults.world_params(config.world))
    channel = SikChannel(config.link, spec.seeds.link)
    if faults is not None:
        faults.attach(world, channel)
    if intruder is not None:
        schedule_intruder(channel, intruder)  # consumes no random draw of the channel
    if key is None:
        # A mission without a key file gets a key of its own, drawn from the link seed: the
        # run stays reproducible, and in simulation the key guards nothing real.
        key = ephemeral_key(np.random.default_rng([spec.seeds.link, 0x51C]))
    clock = sim_clock(lambda: channel.now)
    robot_link = LinkEndpoint(channel.robot_port, "robot", key=key, clock=clock)
    drone_link = LinkEndpoint(channel.drone_port, "drone", key=key, clock=clock)
    devices = RobotDevices(
        servos=world.servos,
        ranges=world.rangefinders,
        force=world.sensors.force,
        imu=world.sensors.imu,
    )
    robot = RobotRuntime(
        devices, robot_link, make_planner(planner, config.selection), config.runtime
    )
    rng = np.random.default_rng(spec.seeds.perception + 1)
    target_guess = (
        spec.target.x + rng.normal(0, TARGET_GUESS_SIGMA_M),
        spec.target.y + rng.normal(0, TARGET_GUESS_SIGMA_M),
    )
    landing = spec.landings[0]
    bridge = open_bridge(world, config.autopilot) if config.flight == "mavlink" else None
    perception = MissionPerception(world, config.perception, config.camera)
    detector = perception.detector
    if faults is not None:
        detector = faults.wrap_detector(detector, world)
    drone = MissionManager(
        world.winch,
        world.flight if bridge is None else bridge.flight,
        detector,
        drone_link,
        (landing.x, landing.y),
        config.drone,
        target_world_xy=lambda t: target_guess,
        target_xy_hint=target_guess,
        # seeded, so the same seed signs the same command bytes (and replays stay replays)
        mission_id=codec.new_mission_id(np.random.default_rng([spec.seeds.link, 0x1D])),
    )
    perception.needed = lambda: drone.phase in NEEDED_PHASES
    return MissionRig(
        world, channel, robot_link, drone_link, robot, drone, bridge, perception, faults
    )
