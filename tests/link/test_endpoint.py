"""LinkEndpoint: delivery, commands (retransmit/ack/dedupe), heartbeat and link state, frame
records, bounded memory, over a signed link (the attacks are in test_security.py)."""

import tracemalloc

import pytest
from link_fakes import KEY, Clock, Forger, PipePort, pair, pipe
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
from spibot.link.endpoint import EndpointParams, LinkEndpoint
from spibot.link.keys import KeyFileError, ephemeral_key
from spibot.link.serial_port import SerialRadioPort
from spibot.link.signing import sim_clock
from spibot.link.sik_channel import LinkParams, SikChannel

NEW_STATS = (
    "rejected_unsigned",
    "rejected_bad_signature",
    "rejected_replay",
    "rejected_v1",
    "rejected_other",
    "frames_accepted",
    "heartbeats_received",
    "link_losses",
)


def test_all_app_messages_delivered_both_ways_signed():
    dp, rp, drone, robot = pair()
    to_robot = [
        StartMission(1, mission_id=42),
        TargetPose(0.5, 1.0, 0.25, 0.0),
        AbortMission("operator", mission_id=42, attempt=1),
    ]
    to_drone = [
        RetryRequest(RetryReason.UNSTABLE, mission_id=42, attempt=1),
        GraspConfirmed(mission_id=42, attempt=1),
        RobotStatus("grasping", "slack", 0.0),
    ]
    for m in to_robot:
        drone.send(m, 0.0)
    for m in to_drone:
        robot.send(m, 0.0)
    assert all(frame[2] & 0x01 for frame in dp.sent + rp.sent)  # every frame signed
    assert robot.poll(0.1) == to_robot
    assert drone.poll(0.1) == to_drone
    drone.poll(0.2), robot.poll(0.2)  # acks
    assert drone.stats["commands_acked"] == 2 and robot.stats["commands_acked"] == 2
    assert drone.pending_commands == [] and robot.pending_commands == []
    assert robot.stats["frames_accepted"] == drone.stats["frames_accepted"] == 3 + 2  # + acks


def test_stats_keep_old_keys_and_add_the_security_ones():
    _, _, drone, _ = pair()
    for name in (*NEW_STATS, "frames_ok", "frames_bad_crc", "frames_bad_signature"):
        assert name in drone.stats
    assert drone.stats["signing_enabled"] == 1


def test_a_key_is_required_unless_insecure():
    dp, _ = pipe()
    with pytest.raises(ValueError, match="signing key is required"):
        LinkEndpoint(dp, "drone")
    with pytest.raises(ValueError, match="not both"):
        LinkEndpoint(dp, "drone", key=KEY, insecure=True)
    with pytest.raises(KeyFileError):
        LinkEndpoint(dp, "drone", key=b"*" * 31)
    with pytest.raises(KeyFileError):
        LinkEndpoint(dp, "drone", key=bytes(32))  # all zeros = "no signing" in MAVLink
    assert LinkEndpoint(dp, "drone", insecure=True).stats["signing_enabled"] == 0


def test_insecure_mode_keeps_the_unsigned_behaviour():
    dp, rp, drone, robot = pair(key=None)
    drone.send(StartMission(1), 0.0)
    assert not dp.sent[0][2] & 0x01
    assert robot.poll(0.1) == [StartMission(1)]


def test_abort_detail_sent_as_readable_event():
    _, _, drone, robot = pair()
    drone.send(AbortMission("retry_request:unstable"), 0.0)
    assert robot.poll(0.1) == [AbortMission("retry_request")]
    assert robot.drain_texts() == [(0.1, 4, "abort: retry_request:unstable")]
    assert robot.drain_texts() == []


def test_sending_a_message_of_the_other_role_is_an_error():
    _, _, drone, _ = pair()
    with pytest.raises(ValueError):
        drone.send(GraspConfirmed(), 0.0)


def test_command_retransmitted_until_acked_and_delivered_once():
    dp, rp, drone, robot = pair()
    acks_to_drop = [3]

    def drop_first_acks(data: bytes) -> bool:
        (m,) = mavlink2.MAVLink(None).parse_buffer(data)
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
    dp, rp, drone, robot = pair(command_max_retransmits=4)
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


def run_heartbeats(drone, robot, t0: float, t1: float, dt: float = 0.02):
    k = 0
    while (t := t0 + k * dt) < t1:
        drone.tick(t), robot.tick(t)
        drone.poll(t), robot.poll(t)
        k += 1


def test_heartbeat_both_ways_and_link_state():
    dp, rp, drone, robot = pair()
    assert not drone.link_alive(0.0) and not robot.link_alive(0.0)
    run_heartbeats(drone, robot, 0.0, 2.0)
    for end in (drone, robot):
        assert end.stats["heartbeats_received"] == 2  # t = 0 and 1 s: 1 Hz
        assert end.link_alive(2.0) and end.link_lost_for(2.0) == 0.0
        assert end.link_alive(1.0 + 5.0)  # default timeout 5 s (ArduPilot GCS failsafe)
        assert not end.link_alive(1.0 + 5.1)
    dp.drop = rp.drop = lambda data: True  # the radio goes quiet both ways
    run_heartbeats(drone, robot, 2.0, 10.0)
    assert drone.stats["link_losses"] == 1 and robot.stats["link_losses"] == 1
    assert drone.link_lost_for(10.0) == pytest.approx(10.0 - (1.98 + 5.0) + 0.98, abs=0.05)
    dp.drop = rp.drop = None
    run_heartbeats(drone, robot, 10.0, 12.0)
    assert drone.link_alive(12.0) and drone.link_lost_for(12.0) == 0.0
    assert drone.stats["link_losses"] == 1  # counts transitions, not ticks


def test_link_lost_for_counts_from_start_when_no_heartbeat_ever_came():
    _, _, drone, _ = pair()
    drone.tick(3.0)
    assert drone.link_lost_for(7.0) == 0.0
    assert drone.link_lost_for(10.0) == pytest.approx(2.0)
    assert drone.stats["link_losses"] == 0


def test_corrupted_bytes_counted_dropped_and_later_frames_pass():
    dp, _, drone, robot = pair()
    for k in range(4):
        drone.send(TargetPose(k, 1.0, 0.0, 0.0), 0.0)
    good = [bytes(f) for f in dp.sent]
    robot.poll(0.0)  # the genuine copies arrived already: start from a fresh robot
    _, rp2, _, robot = pair()
    bad = bytearray(good[1])
    bad[20] ^= 0x55
    rp2.inbox += b"\x00\x13garbage" + good[0] + bytes(bad) + good[2] + good[3]
    got = robot.poll(0.0)
    assert [m.t_capture for m in got] == [0.0, 2.0, 3.0]
    s = robot.stats
    assert s["frames_bad_crc"] == 1 and s["bytes_dropped"] >= 9 + len(bad)
    assert s["rejected_other"] == 2  # the junk run and the bad CRC
    reasons = [(f.accepted, f.reason, f.detail) for f in robot.drain_frames() if f.dir == "rx"]
    assert reasons == [
        (False, "other", "junk"),
        (True, None, None),
        (False, "other", "bad_crc"),
        (True, None, None),
        (True, None, None),
    ]


def test_frame_records_carry_side_direction_hex_and_verdict():
    dp, rp, drone, robot = pair()
    drone.send(StartMission(1), 0.5)
    rp.inbox += Forger(codec.DRONE).frame(codec.heartbeat(codec.DRONE))  # unsigned: rejected
    robot.poll(0.6)
    (tx,) = drone.drain_frames()
    assert (tx.side, tx.dir, tx.accepted, tx.reason, tx.msg_type) == (
        "drone",
        "tx",
        True,
        None,
        "COMMAND_LONG",
    )
    assert tx.to_log() == {
        "t": 0.5,
        "side": "drone",
        "dir": "tx",
        "hex": dp.sent[0].hex(),
        "accepted": True,
        "reason": None,
    }
    records = robot.drain_frames()
    assert [(f.dir, f.msg_type, f.accepted, f.reason) for f in records] == [
        ("rx", "COMMAND_LONG", True, None),
        ("tx", "COMMAND_ACK", True, None),
        ("rx", "BAD_DATA", False, "unsigned"),
    ]
    assert all(f.side == "robot" for f in records)
    assert robot.drain_frames() == []


def test_default_sik_channel_end_to_end_signed():
    ch = SikChannel(LinkParams(), seed=4)
    key, clock = ephemeral_key(), sim_clock(lambda: ch.now)
    drone = LinkEndpoint(ch.drone_port, "drone", key=key, clock=clock)
    robot = LinkEndpoint(ch.robot_port, "robot", key=key, clock=clock)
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
    assert robot.stats["radio_status_received"] > 50  # the SiK radio's frames pass unsigned
    for end in (drone, robot):
        s = end.stats
        assert s["rejected_replay"] == s["rejected_unsigned"] == s["rejected_v1"] == 0
        assert s["rejected_bad_signature"] <= 3  # a byte flip in the signature block


def test_bounded_memory_under_a_flood_of_100k_statustext():
    params = dict(frame_log_max=1000, text_log_max=64)
    _, rp, _, robot = pair(key=None, **params)
    frame = Forger(codec.DRONE).frame(codec.status_text("flood " * 8))
    chunk = frame * 1000

    def flood(chunks: int, k0: int) -> None:
        for k in range(k0, k0 + chunks):  # never drained
            rp.inbox += chunk
            robot.poll(k * 0.01)

    flood(90, 0)
    # traced over the last 10k only (tracing all 100k takes ~20 s); the first 5k refill the
    # buffers with traced objects, the next 5k must not grow memory at all
    tracemalloc.start()
    flood(5, 90)
    base = tracemalloc.get_traced_memory()[0]
    flood(5, 95)
    grown = tracemalloc.get_traced_memory()[0] - base
    tracemalloc.stop()
    assert robot.stats["texts_received"] == 100_000
    assert len(robot._texts) == 64 and len(robot._frames) == 1000
    assert robot.stats["text_log_overflow"] == 100_000 - 64
    assert robot.stats["frame_log_overflow"] == 100_000 - 1000
    assert grown < 50_000  # 5k more frames kept would be > 1 MB
    assert len(robot.drain_texts()) == 64


def test_bounded_memory_for_rejected_frames_too():
    _, rp, _, robot = pair(frame_log_max=500)
    frame = Forger(codec.DRONE).frame(codec.status_text("x"))  # unsigned: rejected
    for k in range(20):
        rp.inbox += frame * 500
        robot.poll(k * 0.01)
    assert robot.stats["rejected_unsigned"] == 10_000
    assert len(robot.drain_frames()) == 500
    assert robot.stats["frame_log_overflow"] == 10_000 - 500


def test_serial_port_over_pyserial_loop():
    with SerialRadioPort("loop://") as port:
        assert port.read() == b""
        drone = LinkEndpoint(port, "drone", key=KEY, clock=Clock())
        drone.send(StartMission(4), 0.0)
        drone.tick(0.0)
        data = port.read()
        rx = mavlink2.MAVLink(None)
        types = [m.get_type() for m in rx.parse_buffer(data)]
        assert types == ["COMMAND_LONG", "HEARTBEAT"]
        assert data[0] == 0xFD and port.bytes_written == len(data)


def test_pipe_port_type_is_a_radio_port():
    port = PipePort()
    port.peer = PipePort()
    port.write(b"x")
    assert port.peer.read() == b"x"


def test_params_bound_the_persist_period():
    with pytest.raises(ValueError):
        EndpointParams(signing_persist_period_s=61.0)


def test_foreign_unknown_and_wrong_direction_frames_are_dropped():
    _, rp, _, robot = pair()
    insider = Forger(codec.DRONE, key=KEY)  # right key and address, wrong content
    ts = robot.signing_timestamp
    status = codec.to_mavlink(RobotStatus("idle", "slack", 0.0), codec.ROBOT)
    rp.inbox += insider.frame(status, timestamp=ts)  # a robot message from the drone
    user5 = mavlink2.MAVLink_command_long_message(2, 25, 31014, 0, 0, 0, 0, 0, 0, 0, 5)
    rp.inbox += insider.frame(user5, timestamp=ts + 1)
    stranger = Forger(codec.Identity("drone", 77, 1, 2), key=KEY)  # a third party with the key
    rp.inbox += stranger.frame(codec.heartbeat(codec.DRONE), timestamp=ts + 2)
    assert robot.poll(0.0) == []
    s = robot.stats
    assert (s["messages_wrong_direction"], s["messages_dropped_unknown"], s["frames_foreign"]) == (
        1,
        1,
        1,
    )
    assert s["rejected_other"] == 3
    details = [f.detail for f in robot.drain_frames() if f.dir == "rx"]
    assert details == ["wrong_direction", "unknown_command", "wrong_stream"]
    _, rp, _, robot = pair(key=None)  # unsigned link: the sender check itself
    rp.inbox += Forger(codec.Identity("drone", 77, 1, 2)).frame(codec.heartbeat(codec.DRONE))
    robot.poll(0.0)
    assert robot.drain_frames()[0].detail == "foreign_sender"
