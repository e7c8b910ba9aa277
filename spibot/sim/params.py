"""Parameters of the simulated retrieval world (`SimWorld`): winch, sensor faults, drone, deck.

One flat pydantic model, so a mission config sets any of them as `world.<field>`. The parts
of the world that read them: `sim.winch` (winch), `sim.sensors` (faults), `sim.wind_drag`
(drag area), `sim.drone` (flight limits and sag), `sim.deck` (table chunk) and `sim.solver`
(the airborne noslip and cone switches).
"""

from __future__ import annotations

from pydantic import Field

from spibot.config import ParamsModel
from spibot.sim.winch import SimWinchParams
from spibot.world.faults import SensorFaults


class WorldParams(ParamsModel):
    """Everything of the simulated world that is not in the scene or the episode spec."""

    winch: SimWinchParams = Field(default_factory=SimWinchParams)
    faults: SensorFaults = Field(default_factory=SensorFaults)
    robot_drag_area_m2: float = Field(
        0.085, gt=0, description="Cd x frontal area of the hanging robot: 1.05 x 0.3 x 0.27 m."
    )
    drone_transit_speed_mps: float = Field(
        0.5, gt=0, description="Horizontal speed when repositioning with the robot hanging (est.)."
    )
    drone_climb_speed_mps: float = Field(
        0.3, gt=0, description="Vertical speed of the autopilot with the robot hanging (est.)."
    )
    drone_horizontal_accel_mps2: float = Field(
        0.5,
        gt=0,
        description="Horizontal acceleration limit with the load hanging (est., as the "
        "vertical): a set-point jumping to the transit speed in one tick kicked the stowed "
        "robot on its 0.15 m wire into the cradle, where it stuck (the drone's weighing failed).",
    )
    drone_vertical_accel_mps2: float = Field(
        0.5, gt=0, description="Vertical acceleration limit with the load hanging (est.)."
    )
    deck_table_chunk_s: float = Field(10.0, gt=0, description="Deck motion precomputed per chunk.")
    airborne_noslip_iterations: int = Field(
        4,
        ge=0,
        description="MuJoCo noslip passes while the robot holds the case off the ground "
        "(touching it, touching no terrain): soft contacts let a held case creep ~0.5-1 mm/s down the feet, a numerical "
        "slip that rubber on plastic at a tenth of its friction budget does not have; noslip "
        "removes it. Off on the ground, where it costs 3-4x the step time on heightfields.",
    )
    airborne_elliptic_cones: bool = Field(
        True,
        description="Elliptic friction cones while the robot holds the case off the ground: "
        "the scene's pyramidal cones (cheaper on the ground's many contacts) cap friction at "
        "mu/sqrt(2) along their diagonals, 29 % under the real Coulomb cone; lightly pressed "
        "legs of an off-centre grip then slid and the case crept out during the 30 s reel-in "
        "(the 5 false-claim seeds probed all became retrievals; on 70 development missions "
        "false claims went 6 -> 1).",
    )
    drone_sag: bool = Field(
        True,
        description="Let the drone give vertically under wire tension (DroneSag). Off = an "
        "immovable anchor: 27 of 40 terrain seeds retrieved vs 33 of 40 with it.",
    )
    drone_mass_kg: float = Field(
        10.0,
        gt=0,
        description="Carrier multirotor with its 404 x 502 mm landing gear and a 3 kg payload "
        "(est.): the mass the tether tugs on.",
    )
    drone_altitude_bandwidth_hz: float = Field(
        0.5,
        gt=0,
        description="Altitude-hold loop natural frequency of a loaded multirotor (est.; "
        "PX4-class position loops are ~0.5-1 Hz).",
    )
    drone_altitude_damping: float = Field(0.7, gt=0, description="Altitude loop damping ratio.")
    drone_max_sag_m: float = Field(
        0.25, gt=0, description="Altitude error the autopilot tolerates before it fights hard."
    )
    drone_trim_tau_s: float = Field(
        2.0,
        gt=0,
        description="Time constant with which thrust trim (integrator) absorbs a steady wire "
        "load: a hanging robot does not pull the drone down for good.",
    )
