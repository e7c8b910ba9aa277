"""Parameters of the drone-side mission manager (winch sizing, thresholds, timeouts).

Defaults trace to ../shared/reference/*.md (HW = hardware.md, LINK = link.md) or the paper;
"(est.)" marks an engineering choice, explained in docs/parameters.md.
"""

from __future__ import annotations

from pydantic import Field, model_validator

from spibot.config import ParamsModel
from spibot.core.constants import GRAVITY_MPS2
from spibot.core.winch_motor import WinchMotorSpec
from spibot.drone.fault_watch import DroneFaultParams
from spibot.drone.stow_seat import StowSeatParams


class DroneMissionParams(ParamsModel):
    """Everything the drone's mission manager is tuned by (YAML section `drone`)."""

    # --- geometry of the mission ----------------------------------------------------------
    hover_altitude_m: float = Field(
        2.5,
        gt=0.5,
        le=3.4,  # the line: tether_length_m 3.5 must reach the surface from the hover
        description="Hover height above the surface (paper: ~2.5 m).",
    )
    arrive_tolerance_m: float = Field(
        0.2, gt=0.0, description="Horizontal distance that counts as 'over the point' (est.)."
    )
    arrive_tolerance_max_m: float = Field(
        0.6,
        gt=0.0,
        description="Widest 'over the point' radius in gusts (the tolerance grows to "
        "arrive_rms_factor x the RMS hold error, up to this); the robot lands <= this far from "
        "the planned point and walks the rest (est.).",
    )
    arrive_rms_factor: float = Field(
        1.5,
        gt=0.0,
        description="Tolerance = this x RMS distance while holding: a 2-D Gaussian error stays "
        "inside 1.5 RMS 89 % of the time (est.).",
    )
    pendulum_settle_s: float = Field(
        3.0,
        ge=0.0,
        description="Hold after arriving so the hanging robot stops swinging; > one period "
        "2*pi*sqrt(L/g) ~2.3 s at L = 1.3 m (est.).",
    )
    flight_timeout_s: float = Field(
        30.0, gt=0.0, description="Give up if the autopilot has not reached a point by then (est.)."
    )
    reposition_distance_m: float = Field(
        1.0, gt=0.0, description="New drop point's distance from the target (paper: ~1 m)."
    )
    reposition_bearing_step_deg: float = Field(
        120.0,
        description="Bearing change (around the target) between drop points: 3 attempts on 3 "
        "different sides (est.).",
    )

    # --- winch (Robotis MX-64AR on a drum) --------------------------------------------------
    winch_motor: WinchMotorSpec = Field(
        default_factory=WinchMotorSpec,
        description="The winch servo and its drum (spibot.core.winch_motor: HW, e-Manual); "
        "the same figures as the simulated winch and the hardware driver.",
    )
    robot_mass_design_kg: float = Field(
        2.5, gt=0.0, description="Upper end of the plausible robot mass 1.8-2.5 kg (HW est.)."
    )
    target_mass_kg: float = Field(1.0, gt=0.0, description="Pelican case ~1 kg (paper).")
    dynamic_load_factor: float = Field(
        1.5,
        ge=1.0,
        description="Margin on the static load for lift-off jerk and swinging (est.).",
    )
    descent_speed_mps: float = Field(
        0.09, gt=0.0, description="Pay-out speed; must be <= line_speed_limit_mps (est.)."
    )
    lift_speed_mps: float = Field(
        0.09, gt=0.0, description="Reel-in speed; must be <= line_speed_limit_mps (est.)."
    )
    length_gain_per_s: float = Field(
        1.0,
        gt=0.0,
        description="P-gain from length error to line speed when going to a length: slows "
        "within ~0.1 m of the goal (est.).",
    )
    length_min_speed_mps: float = Field(
        0.02,
        gt=0.0,
        description="Floor on the approach speed so a length goal is reached, not crept up on "
        "(est.).",
    )
    lift_climb_m: float = Field(
        1.0,
        ge=0,
        description="The drone climbs this much as the winch reels in, so the robot and case "
        "leave a heaving deck quickly (est.; a multirotor climbs at ~0.5 m/s with the load).",
    )
    overload_dwell_s: float = Field(
        1.5,
        gt=0,
        description="An overload must last this long to stop the mission: lifting off a "
        "heaving deck gives snatch loads above the design load for fractions of a second "
        "(seen in simulation at SS3), which the wire and winch take (the 51.5 N design load "
        "is 19 % of the winch's 275 N stall tension).",
    )
    takeup_zone_m: float = Field(
        0.15,
        ge=0,
        description="Within this much line of the touchdown length the wire may come taut: "
        "reel in at the take-up speed there until it carries the robot (est.).",
    )
    takeup_speed_mps: float = Field(
        0.03,
        gt=0,
        description="Slow take-up of the last slack: a stiff wire snatched at 0.09 m/s gave "
        "~80 N spikes on lift-off in simulation (est.).",
    )
    climb_taut_fraction: float = Field(
        0.5,
        gt=0,
        le=1.5,
        description="Start the climb once the tether load reaches this fraction of the "
        "robot's hanging weight (the slack is taken up; est.).",
    )
    climb_confirm_s: float = Field(
        0.5,
        ge=0,
        description="The load must read robot + case this long before the climb: a heaving "
        "deck pushing the case up into a taut wire gives load spikes above that level while "
        "the case still sits on the deck (seen in simulation on the pontoon: the climb began "
        "at a 40 N spike and pulled the case out of the legs).",
    )
    climb_after_reel_m: float = Field(
        0.1,
        ge=0,
        description="And the winch must have reeled this much line since the wire came taut, "
        "so the case is clear of the deck's heave (pontoon +-4 cm) before the drone climbs.",
    )
    lift_over_tolerance_m: float = Field(
        0.08,
        gt=0,
        description="Before lifting, fly over the grasped target to within this (a wire at an "
        "angle swings the robot and the case off on lift-off).",
    )
    lift_over_timeout_s: float = Field(
        15.0, gt=0, description="Lift anyway if the drone cannot get over the robot in time."
    )
    length_tolerance_m: float = Field(
        0.01, gt=0.0, description="A length goal counts as reached within this (est.)."
    )
    tether_length_m: float = Field(
        3.5,
        gt=0.0,
        description="Never pay out more; 2.5 m altitude + slack + reserve (est.).",
    )
    stow_zone_m: float = Field(
        0.05,
        gt=0.0,
        description="Within this much line of the stowed stop the load reading includes the "
        "stop's reaction; no overload check there (est.).",
    )
    winch_timeout_s: float = Field(
        1.0, gt=0.0, description="No winch reading for this long = winch fault (est.)."
    )

    # --- tether load estimate and classification -------------------------------------------
    load_median_window: int = Field(
        5, ge=1, description="Median prefilter length: rejects current/contact spikes (est.)."
    )
    load_filter_tau_s: float = Field(
        0.3,
        gt=0.0,
        description="Low-pass time constant on the current-derived load: cuts noise ~5x at "
        "20-50 Hz while touchdown still registers within ~0.5 s (est.).",
    )
    robot_mass_min_kg: float = Field(
        1.2, gt=0.0, description="Calibration sanity bound, below 1.8 kg (HW est.) with margin."
    )
    robot_mass_max_kg: float = Field(
        3.0, gt=0.0, description="Calibration sanity bound, above 2.5 kg (HW est.) with margin."
    )
    calib_payout_m: float = Field(
        0.3,
        gt=0.0,
        description="Lower this far off the stowed stop so the robot hangs free (est.).",
    )
    calib_settle_s: float = Field(
        0.7, ge=0.0, description="Skip the reversal jerk before averaging (est.)."
    )
    calib_window_s: float = Field(
        1.5, gt=0.0, description="Hanging-load averaging window while reeling in (est.)."
    )
    slack_fraction: float = Field(
        0.25,
        gt=0.0,
        lt=1.0,
        description="Load below this fraction of the hanging load = tether slack (est.).",
    )
    touchdown_dwell_s: float = Field(
        0.5, ge=0.0, description="Slack must last this long to count as touchdown (est.)."
    )
    ground_watch_fraction: float = Field(
        0.5,
        ge=0.0,
        le=1.0,
        description="While the robot walks, hover this far along the line from the drop point "
        "to the target (0 = stay over the drop point): with the camera fixed to the airframe "
        "and the drone tilted 10-20 deg by the wind, a drone over the drop point lost the case "
        "out of the frame as the robot neared it (est.).",
    )
    slack_payout_m: float = Field(
        0.4,
        ge=0.0,
        description="Extra line after touchdown: the robot can walk ~1.4 m from below the "
        "drone before the wire tightens (est.).",
    )
    target_margin_fraction: float = Field(
        0.5,
        gt=0.0,
        lt=1.0,
        description="Verified if load > hanging + this fraction of the target weight (est.).",
    )
    verify_height_m: float = Field(
        0.5,
        gt=0.0,
        description="Lift the robot this far above its touchdown length before judging the "
        "load (target ~0.1 m tall hangs below) (est.).",
    )
    verify_window_s: float = Field(
        1.5, gt=0.0, description="Load judged on the median of this window (est.)."
    )
    drop_dwell_s: float = Field(
        1.0,
        gt=0.0,
        description="Load back at robot-alone this long while stowing = target dropped (est.).",
    )
    stow_confirm_s: float = Field(
        3.0,
        ge=0.0,
        description="At the stop, wait this long for the robot to report the case knocked out "
        "against the cradle (RetryRequest target_dropped) before claiming the retrieval: "
        "its watch needs ~0.9 s (the fall to 0.5 m + 0.6 s) plus the link's latency, so a "
        "drop in the first ~2 s is caught. 2 s let a case knocked out 1.3 s after docking be "
        "claimed (faults campaign n = 12, radio_outage_grasp grass 20123) (est.).",
    )
    retract_clearance_m: float = Field(
        1.0, gt=0.0, description="Reel the robot this far above the surface to retry (est.)."
    )
    retract_check_s: float = Field(
        3.0,
        gt=0.0,
        description="After retracting, the load must read 'hanging' within this time, or the "
        "wire/robot is faulty (est.).",
    )

    # --- mission limits and link -----------------------------------------------------------
    max_attempts: int = Field(3, ge=1, le=20, description="Landings before giving up (est.).")
    mission_time_limit_s: float = Field(
        180.0, gt=0.0, le=3600.0, description="No new attempt or ground phase after this (est.)."
    )
    ground_timeout_s: float = Field(
        60.0,
        gt=0.0,
        description="Ground phase without grasp or retry = retry; paper averages ~13 s (est.).",
    )
    link_timeout_s: float = Field(
        5.0,
        gt=0.0,
        description="Nothing heard from the robot (HEARTBEAT 1 Hz, RobotStatus 2 Hz) this long "
        "= link lost: hold winch and station near the ground. ArduPilot GCS failsafe default "
        "5 s (LINK).",
    )
    flight_control_giveup_s: float = Field(
        10.0,
        gt=0.0,
        le=600.0,
        description="The autopilot not following the drone program this long (an operator's "
        "mode change, a disarm, a silent autopilot: `SupervisedFlight.status()`) = give the "
        "mission up: AbortMission to the robot, reel it in (est.). Until then the winch holds, "
        "as for a lost robot link: nobody lowers or lifts under a drone someone else flies.",
    )
    link_attempt_giveup_s: float = Field(
        30.0,
        gt=0.0,
        description="Nothing heard from the robot this long while holding for the link (lowering, "
        "paying slack, on the ground) = give the attempt up: retract, then wait for the link "
        "(est.). From the link_timeout_s (5 s) on the drone holds still, the robot having "
        "stopped at its own 3 s; a SiK drop re-syncs within a few seconds (LINK), so 30 s is "
        "many re-syncs, while costing 1/6 of the 180 s mission time; PX4's data-link loss "
        "timeout may be set to 5-300 s (LINK).",
    )
    link_recover_timeout_s: float = Field(
        20.0, gt=0.0, description="Wait this long, robot hanging, for the link to return (est.)."
    )
    message_repeats: int = Field(
        3,
        ge=1,
        description="StartMission/AbortMission sent this many times: SiK loses 0-2 %, bursts "
        "up to 63 % (LINK); the robot treats repeats idempotently.",
    )
    repeat_interval_s: float = Field(
        0.5, gt=0.0, description="Spacing of the repeats, > the SiK mean latency 132 ms (LINK)."
    )

    faults: DroneFaultParams = Field(
        default_factory=DroneFaultParams,
        description="The drone's fault detection thresholds (spibot.drone.fault_watch).",
    )
    stow_seat: StowSeatParams = Field(
        default_factory=StowSeatParams,
        description="Finding the cradle at the end of a stow by the winch's load "
        "(spibot.drone.stow_seat).",
    )

    # --- derived figures -------------------------------------------------------------------
    @property
    def no_load_line_speed_mps(self) -> float:
        """v0 = omega0 * r (the winch motor's)."""
        return self.winch_motor.no_load_line_speed_mps

    @property
    def stall_tension_n(self) -> float:
        """T_stall = tau_stall / r (the winch motor's)."""
        return self.winch_motor.stall_tension_n

    @property
    def design_load_n(self) -> float:
        """(robot + target) * g * dynamic factor."""
        return (
            (self.robot_mass_design_kg + self.target_mass_kg)
            * GRAVITY_MPS2
            * self.dynamic_load_factor
        )

    @property
    def line_speed_limit_mps(self) -> float:
        """Speed the servo can hold at the design load (linear torque-speed line)."""
        return self.no_load_line_speed_mps * (1.0 - self.design_load_n / self.stall_tension_n)

    @property
    def target_weight_n(self) -> float:
        return self.target_mass_kg * GRAVITY_MPS2

    @model_validator(mode="after")
    def _check_consistency(self) -> DroneMissionParams:
        continuous_fraction = self.winch_motor.continuous_torque_fraction
        if self.design_load_n > continuous_fraction * self.stall_tension_n:
            raise ValueError(
                f"design load {self.design_load_n:.1f} N exceeds "
                f"{continuous_fraction:.2f} x stall tension "
                f"{self.stall_tension_n:.1f} N: use a smaller winch_motor.drum_radius_m"
            )
        limit = self.line_speed_limit_mps
        for name in ("descent_speed_mps", "lift_speed_mps"):
            if getattr(self, name) > limit:
                raise ValueError(f"{name} exceeds the winch's loaded line speed {limit:.3f} m/s")
        if (self.stow_seat.slip_speed_mps or 0.0) > limit:
            raise ValueError(
                f"stow_seat.slip_speed_mps exceeds the winch's loaded line speed {limit:.3f} m/s"
            )
        if self.link_attempt_giveup_s < self.link_timeout_s:
            raise ValueError("link_attempt_giveup_s must not be shorter than link_timeout_s")
        if self.robot_mass_min_kg >= self.robot_mass_max_kg:
            raise ValueError("robot_mass_min_kg must be below robot_mass_max_kg")
        if self.calib_payout_m < (self.calib_settle_s + self.calib_window_s) * self.lift_speed_mps:
            raise ValueError("calib_payout_m too short for the settle + window reel-in")
        return self
