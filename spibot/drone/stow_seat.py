"""Seating the stowed robot in the cradle: the stop found by the winch current, not the encoder.

The encoder counts drum turns. A drum that slips under load (fault `winch slip`) lets out line
it never counts, so "the encoder reads the stowed length" can leave the robot hanging below the
drone (the faults campaign: 12 of 12 such stows claimed). The stop itself is the second
reference: past the stowed length the wire pulls the top plate into the cradle and the motor
current rises above the hanging weight. So at the stowed length the drone creeps in until the
load shows the cradle and holds there, pressing again whenever the load falls back (a slipping
drum lets the robot sink).

If the encoder runs `search_m` past the stowed length without meeting the cradle, the drum has
slipped: that is reported once and the rest of the way is reeled at `slip_speed_mps` (creeping a
lost metre against the slip would take minutes). Pure: readings in, a line speed out.

The mission manager seats only when a slip is suspected: a touchdown far shorter than the
hover height allows (`touchdown_drop_m`, `slip_short_m`: the drone's second length reference,
on the way down). A healthy stow parks at the encoder's stowed length: pulling a robot that
still swings on the short wire into the flat cradle slams it in (the simulation's hard wire and
face gave 0.2-1 kN contacts, and knocked out 2 cases in 36 paper missions when every stow was
seated; capping the pull did not help: docs/results.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pydantic import Field

from spibot.config import ParamsModel
from spibot.core.dwell import Dwell


class StowSeatParams(ParamsModel):
    """When and how the drone finds the cradle at the end of a stow (est.; docs/parameters.md)."""

    touchdown_drop_m: float = Field(
        0.28,
        gt=0.0,
        description="The stowed robot's feet below the drone's hover height: winch site 0.05 + "
        "stowed wire 0.15 + anchor to feet 0.08 m; touchdowns on still ground came at "
        "2.16-2.30 m of line from the 2.5 m hover (12 landings).",
    )
    slip_short_m: float = Field(
        0.3,
        gt=0.0,
        description="A touchdown this much shorter than expected = the drum slipped on the "
        "way down (0.03 m/s of slip: ~0.4-0.55 m). The ship deck's heave gives up to ~0.4 m "
        "(then a needless seat, not a wrong claim).",
    )

    creep_speed_mps: float = Field(
        0.02,
        gt=0.0,
        description="Reel-in speed past the stowed length until the cradle is felt (the "
        "length goal's floor speed: a healthy stow meets the cradle within ~1 cm).",
    )
    search_m: float = Field(
        0.04,
        gt=0.0,
        description="Encoder travel past the stowed length within which a healthy stow meets "
        "the cradle (2 mm gap + 1 cm length tolerance + swing); beyond it the drum slips.",
    )
    slip_speed_mps: float | None = Field(
        None,
        gt=0.0,
        description="Reel-in speed once the drum is known to slip; default the lift speed "
        "(0.06 m/s kept the robot rocking on the short wire longer: 5 of 16 cases slid out).",
    )
    contact_margin_n: float = Field(
        15.0,
        gt=0.0,
        description="Load this far above robot + case = pulled against the cradle: stop "
        "pressing; half of it held for contact_s = seated. Hanging at the stop the reading "
        "swings +-10 N around the weight (simulation).",
    )
    contact_s: float = Field(
        0.2, gt=0.0, description="Contact held this long = seated (a swing's peak is shorter)."
    )
    max_overtravel_m: float = Field(
        6.0,
        gt=0.0,
        description="Encoder travel past the stowed length after which the cradle is not "
        "coming (more than the whole line): the stow has failed.",
    )


@dataclass
class StowSeat:
    """One stow's seating: `speed` each tick, then read `seated`, `slipping` and `failed`."""

    p: StowSeatParams = field(default_factory=StowSeatParams)
    slip_speed_mps: float = 0.09  # reel-in once slipping (the caller resolves the default)
    seated: bool = False  # the cradle felt for contact_s (latched: a later swing cannot undo it)
    slipping: bool = False  # the encoder passed the search window without the cradle
    failed: bool = False  # max_overtravel_m used up: no cradle to be found

    def __post_init__(self) -> None:
        self._contact = Dwell(self.p.contact_s)

    def speed(self, t: float, paid_m: float, stow_m: float, load_n: float, full_n: float) -> float:
        """Line speed this tick (negative = reel in; 0 = hold) at the stowed length.

        `paid_m`: the encoder's paid-out length; `stow_m`: its reading at the stowed stop;
        `load_n`: the winch's load reading; `full_n`: the load of robot + case hanging.
        """
        # Touching from half the margin: the press stops at the full margin and a slipping
        # drum lets the load fall back between presses, which must not read as lost contact.
        touching = load_n > full_n + 0.5 * self.p.contact_margin_n
        if self._contact.update(t, touching):
            self.seated = True
        if load_n > full_n + self.p.contact_margin_n:
            return 0.0  # the cradle takes the pull: do not squeeze harder
        overtravel = stow_m - paid_m
        if overtravel > self.p.max_overtravel_m:
            self.failed = True
            return 0.0
        if overtravel > self.p.search_m and not self.seated:
            self.slipping = True
        return -(self.slip_speed_mps if self.slipping else self.p.creep_speed_mps)
