"""Drone mission parameters: winch sizing from the one WinchMotorSpec, and their validation."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from spibot.core.winch_motor import WinchMotorSpec
from spibot.drone.params import DroneMissionParams


def test_default_winch_sizing_figures():
    p = DroneMissionParams()
    assert p.winch_motor == WinchMotorSpec()  # one copy of the motor figures
    assert p.no_load_line_speed_mps == pytest.approx(0.1215, abs=1e-4)
    assert p.stall_tension_n == pytest.approx(275.0)
    assert p.design_load_n <= 0.2 * p.stall_tension_n
    assert p.line_speed_limit_mps == pytest.approx(0.0987, abs=1e-3)


def test_figures_come_from_the_winch_motor():
    motor = WinchMotorSpec(drum_radius_m=0.015)
    p = DroneMissionParams(winch_motor=motor, descent_speed_mps=0.07, lift_speed_mps=0.07)
    assert p.no_load_line_speed_mps == motor.no_load_line_speed_mps
    assert p.stall_tension_n == motor.stall_tension_n


def test_params_reject_a_drum_too_large_for_the_servo_and_speeds_over_limit():
    with pytest.raises(ValidationError, match="winch_motor.drum_radius_m"):
        DroneMissionParams(winch_motor=WinchMotorSpec(drum_radius_m=0.03))
    with pytest.raises(ValidationError, match="winch_motor.drum_radius_m"):
        DroneMissionParams(winch_motor={"drum_radius_m": 0.03})  # as from YAML
    with pytest.raises(ValidationError, match="descent_speed_mps"):
        DroneMissionParams(descent_speed_mps=0.12)
    with pytest.raises(ValidationError):
        DroneMissionParams(unknown_field=1)


@pytest.mark.parametrize(
    "old_name", ["servo_no_load_rpm", "servo_stall_torque_nm", "continuous_torque_fraction"]
)
def test_old_motor_field_names_are_rejected(old_name):
    with pytest.raises(ValidationError, match=old_name):
        DroneMissionParams(**{old_name: 1.0})
