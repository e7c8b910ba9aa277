"""App messages <-> MAVLink 2: round trips, real wire bytes, frame conventions, bad content."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2

from spibot.core.messages import (
    AbortMission,
    GraspConfirmed,
    RetryReason,
    RetryRequest,
    RobotStatus,
    StartMission,
    TargetPose,
)
from spibot.link import codec

MESSAGES = [
    StartMission(attempt=3),
    TargetPose(t_capture=12.345678, x_m=0.75, y_m=-0.25, yaw_rad=0.5),
    AbortMission(reason="link_lost"),
    RetryRequest(reason=RetryReason.GRASP_FAILED),
    GraspConfirmed(),
    RobotStatus(action="forward_approaching", load_state="slack", tilt_rad=0.087),
]


def wire(msg, seq=7, confirmation=0, sender=codec.DRONE, target=codec.ROBOT) -> bytes:
    mav = mavlink2.MAVLink(None, sender.sysid, sender.compid)
    return codec.to_mavlink(msg, target, seq, confirmation).pack(mav)


def parse(data: bytes) -> list:
    """A separate pymavlink instance, as a third-party receiver would parse."""
    rx = mavlink2.MAVLink(None)
    rx.robust_parsing = True
    return rx.parse_buffer(data) or []


def assert_same(a, b):
    assert type(a) is type(b)
    if isinstance(a, TargetPose):
        assert b.t_capture == pytest.approx(a.t_capture, abs=1e-6)
        assert (b.x_m, b.y_m) == pytest.approx((a.x_m, a.y_m), abs=1e-5)
        assert math.remainder(b.yaw_rad - a.yaw_rad, 2 * math.pi) == pytest.approx(0, abs=1e-5)
    elif isinstance(a, RobotStatus):
        assert (b.action, b.load_state) == (a.action, a.load_state)
        assert b.tilt_rad == pytest.approx(a.tilt_rad, abs=5e-4)
    else:
        assert a == b


@pytest.mark.parametrize("msg", MESSAGES, ids=lambda m: type(m).__name__)
def test_round_trip_through_real_mavlink2_bytes(msg):
    data = wire(msg)
    assert data[0] == 0xFD  # MAVLink 2 magic
    (m,) = parse(data)
    assert m.get_type() != "BAD_DATA"
    assert_same(msg, codec.from_mavlink(m))


def test_standard_message_choices():
    ids = {type(msg).__name__: parse(wire(msg))[0].get_msgId() for msg in MESSAGES}
    assert ids["TargetPose"] == 149  # LANDING_TARGET
    assert ids["RobotStatus"] == 253  # STATUSTEXT
    for name in ("StartMission", "AbortMission", "RetryRequest", "GraspConfirmed"):
        assert ids[name] == 76  # COMMAND_LONG
    commands = {
        type(m).__name__: parse(wire(m))[0].command for m in MESSAGES if codec.is_command(m)
    }
    assert sorted(commands.values()) == [31010, 31011, 31012, 31013]


def test_landing_target_is_body_frd_vision_fiducial():
    (m,) = parse(wire(TargetPose(t_capture=2.5, x_m=1.0, y_m=0.4, yaw_rad=0.3)))
    assert m.frame == mavlink2.MAV_FRAME_BODY_FRD
    assert m.type == mavlink2.LANDING_TARGET_TYPE_VISION_FIDUCIAL
    assert m.position_valid == 1
    assert m.time_usec == 2_500_000
    # robot frame y left -> FRD y right; yaw left (CCW from above) -> negative about z down
    assert (m.x, m.y, m.z) == pytest.approx((1.0, -0.4, 0.0))
    assert 2 * math.atan2(m.q[3], m.q[0]) == pytest.approx(-0.3, abs=1e-6)
    assert m.distance == pytest.approx(math.hypot(1.0, 0.4))


@given(
    t=st.floats(0, 1e5),
    x=st.floats(-50, 50),
    y=st.floats(-50, 50),
    yaw=st.floats(-math.pi, math.pi),
)
def test_target_pose_round_trip_property(t, x, y, yaw):
    msg = TargetPose(t_capture=t, x_m=x, y_m=y, yaw_rad=yaw)
    back = codec.from_mavlink(parse(wire(msg))[0])
    assert back.t_capture == pytest.approx(t, abs=1e-6)
    assert (back.x_m, back.y_m) == pytest.approx((x, y), rel=1e-6, abs=1e-6)
    assert math.remainder(back.yaw_rad - yaw, 2 * math.pi) == pytest.approx(0, abs=1e-5)


def test_command_carries_sequence_and_confirmation():
    (m,) = parse(wire(StartMission(attempt=2), seq=4242, confirmation=3))
    assert (m.param1, m.param7, m.confirmation) == (2.0, 4242.0, 3)
    assert (m.target_system, m.target_component) == (codec.ROBOT.sysid, codec.ROBOT.compid)
    assert codec.command_seq_of(m) == 4242


def test_abort_reason_travels_as_its_category():
    back = codec.from_mavlink(parse(wire(AbortMission(reason="cosmic rays")))[0])
    assert back == AbortMission(reason="other")
    detailed = AbortMission(reason="grasp_not_verified:1.2N")
    back = codec.from_mavlink(parse(wire(detailed))[0])
    assert back == AbortMission(reason="grasp_not_verified")


def test_invalid_app_content_is_rejected():
    with pytest.raises(ValueError):
        codec.to_mavlink(RobotStatus(action="a" * 40, load_state="slack", tilt_rad=0), codec.DRONE)
    with pytest.raises(ValueError):
        codec.to_mavlink(RobotStatus(action="two words", load_state="x", tilt_rad=0), codec.DRONE)
    with pytest.raises(ValueError):
        codec.to_mavlink(TargetPose(0.0, float("nan"), 0.0, 0.0), codec.ROBOT)
    bad = mavlink2.MAVLink_command_long_message(2, 25, 31012, 0, 99.0, 0, 0, 0, 0, 0, 1.0)
    with pytest.raises(codec.CodecError):
        codec.from_mavlink(bad)
    text = mavlink2.MAVLink_statustext_message(6, b"RS approaching")
    with pytest.raises(codec.CodecError):
        codec.from_mavlink(text)


def test_human_readable_statustext_is_not_an_app_message():
    assert codec.from_mavlink(codec.status_text("landed at 12.3 s")) is None
