"""App messages <-> MAVLink 2: round trips, real wire bytes, frame conventions, bad content."""

import math
import struct

import numpy as np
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
    StartMission(attempt=3, mission_id=4711),
    TargetPose(t_capture=12.345678, x_m=0.75, y_m=-0.25, yaw_rad=0.5),
    AbortMission(reason="link_lost", mission_id=4711, attempt=3),
    RetryRequest(reason=RetryReason.GRASP_FAILED, mission_id=4711, attempt=3),
    GraspConfirmed(mission_id=4711, attempt=3),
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
    assert ids["TargetPose"] == 385  # TUNNEL: has target ids (LANDING_TARGET has none)
    assert ids["RobotStatus"] == 253  # STATUSTEXT
    for name in ("StartMission", "AbortMission", "RetryRequest", "GraspConfirmed"):
        assert ids[name] == 76  # COMMAND_LONG
    commands = {
        type(m).__name__: parse(wire(m))[0].command for m in MESSAGES if codec.is_command(m)
    }
    assert sorted(commands.values()) == [31010, 31011, 31012, 31013]


def test_target_pose_is_a_tunnel_addressed_to_the_robot_with_a_private_payload_type():
    (m,) = parse(wire(TargetPose(t_capture=2.5, x_m=1.0, y_m=0.4, yaw_rad=0.3)))
    assert (m.target_system, m.target_component) == (codec.ROBOT.sysid, codec.ROBOT.compid)
    assert m.payload_type == codec.TARGET_POSE_PAYLOAD_TYPE >= 32768  # local/private range
    version, time_usec, x, y, yaw = struct.unpack("<BQfff", bytes(m.payload[:21]))
    assert (version, time_usec, m.payload_length) == (1, 2_500_000, 21)
    assert (x, y, yaw) == pytest.approx((1.0, 0.4, 0.3))  # robot frame (FLU), as is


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
    assert (back.x_m, back.y_m) == pytest.approx((x, y), rel=1e-6, abs=1e-6)  # float32
    assert math.remainder(back.yaw_rad - yaw, 2 * math.pi) == pytest.approx(0, abs=1e-5)


def tunnel(payload: bytes, payload_type=codec.TARGET_POSE_PAYLOAD_TYPE, length=None):
    body = list(payload) + [0] * (128 - len(payload))
    n = len(payload) if length is None else length
    return mavlink2.MAVLink_tunnel_message(2, 25, payload_type, n, body)


@pytest.mark.parametrize(
    "payload, length",
    [
        (struct.pack("<BQfff", 1, 0, float("nan"), 0, 0), None),
        (struct.pack("<BQfff", 1, 0, 0, float("inf"), 0), None),
        (struct.pack("<BQfff", 2, 0, 1, 0, 0), None),  # unknown version
        (struct.pack("<BQff", 1, 0, 1, 0), None),  # short
        (struct.pack("<BQfff", 1, 0, 1, 0, 0), 128),  # length field lies
        (b"", 0),
    ],
)
def test_malformed_target_pose_payloads_are_codec_errors(payload, length):
    with pytest.raises(codec.CodecError):
        codec.from_mavlink(tunnel(payload, length=length))


def test_other_tunnel_payload_types_are_not_app_messages():
    assert codec.from_mavlink(tunnel(b"\x01\x02", payload_type=32770)) is None
    assert codec.from_mavlink(tunnel(b"\x01\x02", payload_type=0)) is None


def test_landing_target_is_no_longer_an_app_message():
    lt = mavlink2.MAVLink_landing_target_message(
        0, 0, 12, 0, 0, 1, 0, 0, 1, 0, 0, [1, 0, 0, 0], 2, 1
    )
    assert codec.from_mavlink(lt) is None


def test_command_carries_scope_sequence_and_confirmation():
    (m,) = parse(wire(StartMission(attempt=2, mission_id=99), seq=4242, confirmation=3))
    assert (m.param1, m.param2, m.param3, m.param7, m.confirmation) == (0, 99, 2, 4242, 3)
    assert (m.target_system, m.target_component) == (codec.ROBOT.sysid, codec.ROBOT.compid)
    assert codec.command_seq_of(m) == 4242
    (m,) = parse(wire(AbortMission("unsafe", mission_id=7, attempt=1), seq=5))
    assert (m.param1, m.param2, m.param3) == (4, 7, 1)


def test_command_scope_and_mission_ids():
    assert codec.command_scope(GraspConfirmed(mission_id=5, attempt=2)) == (5, 2)
    assert codec.command_scope(StartMission(3)) == (0, 3)
    assert codec.command_scope(TargetPose(0, 0, 0, 0)) is None
    ids = {codec.new_mission_id() for _ in range(50)}
    assert len(ids) > 45 and all(0 < i < 2**24 for i in ids)
    seeded = [codec.new_mission_id(np.random.default_rng(3)) for _ in range(2)]
    assert seeded[0] == seeded[1]
    with pytest.raises(ValueError):
        codec.to_mavlink(StartMission(1, mission_id=2**24), codec.ROBOT)
    with pytest.raises(ValueError):
        codec.to_mavlink(GraspConfirmed(attempt=-1), codec.DRONE)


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
    for params in ((0, 0.5, 0), (0, 0, float("nan")), (0, -1, 0), (0.25, 0, 0)):
        bad = mavlink2.MAVLink_command_long_message(2, 25, 31010, 0, *params, 0, 0, 0, 1.0)
        with pytest.raises(codec.CodecError):
            codec.from_mavlink(bad)
    text = mavlink2.MAVLink_statustext_message(6, b"RS approaching")
    with pytest.raises(codec.CodecError):
        codec.from_mavlink(text)


def test_human_readable_statustext_is_not_an_app_message():
    assert codec.from_mavlink(codec.status_text("landed at 12.3 s")) is None
