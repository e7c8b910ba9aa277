"""LinkEndpoint: delivery, command retransmit/ack/dedupe, heartbeat, rejection rules, signing."""

import pytest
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
from spibot.link.endpoint import EndpointParams, LinkEndpoint, _HardenedMAVLink
from spibot.link.serial_port import SerialRadioPort
from spibot.link.sik_channel import LinkParams, SikChannel

KEY = bytes(range(32))


class PipePort:
    """In-memory RadioPort; `drop(data) -> bool` filters what this end writes."""

    def __init__(self):
        self.inbox = bytearray()
        self.peer: PipePort | None = None
        self.drop = None

    def write(self, data: bytes) -> None:
        if self.drop is None or not self.drop(data):
            self.peer.inbox += data

    def read(self) -> bytes:
        out = bytes(self.inbox)
        self.inbox.clear()
        return out


def pipe():
    a, b = PipePort(), PipePort()
    a.peer, b.peer = b, a
    return a, b


def pair(**kwargs):
    dp, rp = pipe()
    return dp, rp, LinkEndpoint(dp, "drone", **kwargs), LinkEndpoint(rp, "robot", **kwargs)


def peer_frame(msg, sender=codec.DRONE, v1=False, key=None, timestamp=None) -> bytes:
    mav = mavlink2.MAVLink(None, sender.sysid, sender.compid)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.timestamp = timestamp or 0
    return msg.pack(mav, force_mavlink1=v1)


def test_all_app_messages_delivered_both_ways():
    _, _, drone, robot = pair()
    to_robot = [StartMission(1), TargetPose(0.5, 1.0, 0.25, 0.0), AbortMission("operator")]
    to_drone = [
        RetryRequest(RetryReason.UNSTABLE),
        GraspConfirmed(),
        RobotStatus("grasping", "slack", 0.0),
    ]
    for m in to_robot:
        drone.send(m, 0.0)
    for m in to_drone:
        robot.send(m, 0.0)
    assert robot.poll(0.1) == to_robot
    assert drone.poll(0.1) == to_drone
    drone.poll(0.2), robot.poll(0.2)  # acks
    assert drone.stats["commands_acked"] == 2 and robot.stats["commands_acked"] == 2
    assert drone.pending_commands == [] and robot.pending_commands == []


def test_abort_detail_sent_as_readable_event():
    _, _, drone, robot = pair()
    drone.send(AbortMission("retry_request:unstable"), 0.0)
    assert robot.poll(0.1) == [AbortMission("retry_request")]
    assert robot.drain_texts() == [(0.1, 4, "abort: retry_request:unstable")]


def test_sending_a_message_of_the_other_role_is_an_error():
    _, _, drone, _ = pair()
    with pytest.raises(ValueError):
        drone.send(GraspConfirmed(), 0.0)


def test_command_retransmitted_until_acked_and_delivered_once():
    dp, rp, drone, robot = pair()
    acks_to_drop = [3]

    def drop_first_acks(data: bytes) -> bool:
        rx = mavlink2.MAVLink(None)
        (m,) = rx.parse_buffer(data)
        if m.get_type() == "COMMAND_ACK" and acks_to_drop[0] > 0:
            acks_to_drop[0] -= 1
            return True
        return False

    rp.drop = drop_first_acks
    drone.send(StartMission(2), 0.0)
    delivered = []
    t = 0.0
    while t < 5.0:
        delivered += robot.poll(t)
        drone.poll(t)
        drone.tick(t)
        robot.tick(t)
        t = round(t + 0.05, 6)
    assert delivered == [StartMission(2)]
    assert robot.stats["commands_duplicate"] == 3
    assert drone.stats["commands_retransmitted"] == 3 and drone.stats["commands_acked"] == 1
    sent = [f for f in drone.drain_frames() if f.direction == "tx" and f.msg_type == "COMMAND_LONG"]
    parser = mavlink2.MAVLink(None)
    assert [parser.parse_buffer(f.data)[0].confirmation for f in sent] == [0, 1, 2, 3]
    assert drone.ack_latencies_s[-1] == pytest.approx(3 * 0.6, abs=0.06)


def test_command_gives_up_after_retry_limit():
    dp, rp, drone, robot = pair(params=EndpointParams(command_max_retransmits=4))
    dp.drop = lambda data: True  # nothing reaches the robot
    drone.send(AbortMission("unsafe"), 0.0)
    for k in range(200):
        drone.tick(k * 0.05)
    assert drone.stats["commands_retransmitted"] == 4
    assert drone.stats["commands_failed"] == 1
    assert drone.drain_failed() == [AbortMission("unsafe")]
    assert drone.pending_commands == []


def test_second_command_of_same_type_is_not_a_duplicate():
    _, _, drone, robot = pair()
    drone.send(StartMission(1), 0.0)
    drone.send(StartMission(1), 0.1)  # a new command instance (new sequence number)
    assert robot.poll(0.2) == [StartMission(1), StartMission(1)]


def test_heartbeat_and_link_alive():
    _, _, drone, robot = pair()
    assert not drone.link_alive(0.0)
    for k in range(100):  # 2 s at 50 Hz
        t = k * 0.02
        robot.tick(t), drone.poll(t)
    assert drone.stats["heartbeats_received"] == 2
    assert drone.link_alive(2.0)
    assert drone.link_alive(1.0 + 5.0)
    assert not drone.link_alive(1.0 + 5.1)


def test_mavlink1_frames_are_rejected():
    dp, _, _, robot = pair()
    cmd = codec.to_mavlink(StartMission(1), codec.ROBOT, 0, 0)
    dp.write(peer_frame(cmd, v1=True))
    assert robot.poll(0.0) == []
    assert robot.stats["frames_rejected_v1"] == 1
    dp.write(peer_frame(cmd))  # the same command as MAVLink 2 goes through
    assert robot.poll(0.1) == [StartMission(1)]


def test_corrupted_bytes_counted_dropped_and_later_frames_pass():
    dp, _, _, robot = pair()
    good = [
        peer_frame(codec.to_mavlink(TargetPose(k, 1.0, 0.0, 0.0), codec.ROBOT)) for k in range(4)
    ]
    bad = bytearray(good[1])
    bad[20] ^= 0x55
    dp.write(b"\x00\x13garbage" + good[0] + bytes(bad) + good[2] + good[3])
    got = robot.poll(0.0)
    assert [m.t_capture for m in got] == [0.0, 2.0, 3.0]
    s = robot.stats
    assert s["frames_bad_crc"] == 1 and s["bytes_dropped"] >= 9 + len(bad)


def test_foreign_and_wrong_direction_frames_are_dropped():
    dp, _, _, robot = pair()
    stranger = codec.Identity("drone", 77, 1, 2)
    dp.write(peer_frame(codec.to_mavlink(TargetPose(0, 1, 0, 0), codec.ROBOT), sender=stranger))
    status = codec.to_mavlink(RobotStatus("idle", "slack", 0.0), codec.ROBOT)
    dp.write(peer_frame(status))  # a robot message coming from the drone's address
    unknown = peer_frame(
        mavlink2.MAVLink_command_long_message(2, 25, 31014, 0, 0, 0, 0, 0, 0, 0, 5)
    )
    dp.write(unknown)
    assert robot.poll(0.0) == []
    s = robot.stats
    assert (s["frames_foreign"], s["messages_wrong_direction"], s["messages_dropped_unknown"]) == (
        1,
        1,
        1,
    )


def test_default_sik_channel_end_to_end():
    ch = SikChannel(LinkParams(), seed=4)
    drone = LinkEndpoint(ch.drone_port, "drone")
    robot = LinkEndpoint(ch.robot_port, "robot")
    poses = statuses = 0
    commands = []
    n_steps = 3000  # 60 s at 50 Hz
    for k in range(n_steps):
        t = k * 0.02
        ch.advance(t)
        for m in robot.poll(t):
            poses += isinstance(m, TargetPose)
            commands += [m] if codec.is_command(m) else []
        statuses += sum(isinstance(m, RobotStatus) for m in drone.poll(t))
        if k % 5 == 0:  # 10 Hz detections
            drone.send(TargetPose(t, 1.0, 0.1, 0.0), t)
        if k % 25 == 0:  # 2 Hz status
            robot.send(RobotStatus("approaching", "slack", 0.02), t)
        if k % 500 == 0:
            drone.send(StartMission(k // 500), t)
        drone.tick(t), robot.tick(t)
    assert poses / (n_steps / 5) > 0.95
    assert statuses / (n_steps / 25) > 0.95
    assert commands == [StartMission(i) for i in range(6)]
    assert drone.link_alive(t) and robot.link_alive(t)
    assert robot.stats["radio_status_received"] > 50


def test_signed_link_works_and_rejects_unsigned_and_wrong_key():
    dp, rp, drone, robot = pair(signing_key=KEY)
    drone.send(StartMission(1), 1.0)
    assert robot.poll(1.0) == [StartMission(1)]
    assert drone.poll(1.1) == []
    assert drone.stats["commands_acked"] == 1
    cmd = codec.to_mavlink(StartMission(2), codec.ROBOT, 50, 0)
    dp.write(peer_frame(cmd))  # unsigned
    now = robot.signing_timestamp
    dp.write(peer_frame(cmd, key=bytes(32), timestamp=now + 10))  # wrong key
    assert robot.poll(1.2) == []
    assert robot.stats["frames_bad_signature"] == 2
    radio = mavlink2.MAVLink(None, 51, 68)
    dp.write(mavlink2.MAVLink_radio_status_message(1, 2, 3, 4, 5, 6, 7).pack(radio))
    robot.poll(1.3)
    assert robot.stats["radio_status_received"] == 1  # the SiK radio's frames pass unsigned


def test_signed_replay_rejected():
    dp, rp, drone, robot = pair(signing_key=KEY)
    drone.send(TargetPose(0.0, 1.0, 0.0, 0.0), 2.0)
    (frame,) = [f.data for f in drone.drain_frames() if f.msg_type == "LANDING_TARGET"]
    assert len(robot.poll(2.0)) == 1
    dp.peer.inbox += frame  # an attacker replays the captured frame
    assert robot.poll(2.1) == []
    assert robot.stats["frames_bad_signature"] == 1


@pytest.mark.parametrize("hardened", [True, False])
def test_forged_future_timestamp_does_not_block_genuine_stream(hardened):
    """pymavlink records the stream timestamp before checking the hash (link.md pitfall 2)."""
    tx = mavlink2.MAVLink(None, 1, 191)
    tx.signing.secret_key, tx.signing.sign_outgoing, tx.signing.timestamp = KEY, True, 1000
    rx = (_HardenedMAVLink if hardened else mavlink2.MAVLink)(None)
    rx.robust_parsing = True
    rx.signing.secret_key = KEY
    hb = codec.heartbeat(codec.DRONE)
    assert rx.parse_buffer(hb.pack(tx))[0].get_type() == "HEARTBEAT"
    forged = peer_frame(hb, key=bytes(32), timestamp=10**12)
    assert rx.parse_buffer(forged)[0].get_type() == "BAD_DATA"
    genuine = rx.parse_buffer(hb.pack(tx))[0].get_type()
    assert genuine == ("HEARTBEAT" if hardened else "BAD_DATA")


def test_signing_key_must_be_32_bytes():
    dp, _ = pipe()
    with pytest.raises(ValueError):
        LinkEndpoint(dp, "drone", signing_key=b"*" * 31)


def test_serial_port_over_pyserial_loop():
    with SerialRadioPort("loop://") as port:
        assert port.read() == b""
        drone = LinkEndpoint(port, "drone")
        drone.send(StartMission(4), 0.0)
        drone.tick(0.0)
        data = port.read()
        rx = mavlink2.MAVLink(None)
        types = [m.get_type() for m in rx.parse_buffer(data)]
        assert types == ["COMMAND_LONG", "HEARTBEAT"]
        assert data[0] == 0xFD and port.bytes_written == len(data)
