"""A link no stranger can steer: an attacker with a second SiK radio and plain pymavlink.

Each test forges or captures frames the way such an attacker would (see link_fakes.Forger)
and checks that the endpoint drops them, counted under the right reason, while the genuine
traffic keeps flowing.
"""

import pytest
from link_fakes import KEY, Clock, Forger, command, now_ts, pair, rx_records
from pymavlink.dialects.v20 import common as mavlink2

from spibot.core.messages import (
    AbortMission,
    GraspConfirmed,
    RetryReason,
    RetryRequest,
    StartMission,
    TargetPose,
)
from spibot.link import codec
from spibot.link.endpoint import LinkEndpoint
from spibot.link.keys import generate_key, load_key
from spibot.link.signing import LINK_IDS, HardenedMAVLink, sim_clock
from spibot.link.sik_channel import LinkParams, SikChannel

BROADCAST = codec.Identity("any", 0, 0, 0)
CLEAN = dict(loss_good=0.0, burst_enabled=False, byte_flip_rate=0.0, radio_status_rate_hz=0.0)


def reasons(endpoint) -> list:
    return [(f.accepted, f.reason) for f in rx_records(endpoint)]


def test_spoofed_unsigned_commands_with_the_drones_address_are_rejected():
    _, rp, _, robot = pair()
    attacker = Forger(codec.DRONE)
    for msg in (StartMission(1), AbortMission("operator")):
        rp.inbox += attacker.frame(command(msg))
    assert robot.poll(0.0) == []
    assert robot.stats["rejected_unsigned"] == 2 and robot.stats["frames_accepted"] == 0
    assert reasons(robot) == [(False, "unsigned"), (False, "unsigned")]
    assert robot.pending_commands == [] and robot.stats["frames_sent"] == 0  # not even acked


def test_broadcast_commands_are_rejected_even_correctly_signed():
    _, rp, _, robot = pair()
    rp.inbox += Forger(codec.DRONE).frame(command(StartMission(1), target=BROADCAST))
    insider = Forger(codec.DRONE, key=KEY)  # a frame signed with the real key, but broadcast
    rp.inbox += insider.frame(command(StartMission(2), target=BROADCAST), timestamp=now_ts(1))
    assert robot.poll(1.0) == []
    assert robot.stats["rejected_unsigned"] == 1 and robot.stats["rejected_other"] == 1
    assert [f.detail for f in rx_records(robot)] == ["unsigned", "not_addressed"]


def test_fake_landing_target_and_target_pose_are_rejected():
    _, rp, _, robot = pair()
    attacker = Forger(codec.DRONE)
    landing = mavlink2.MAVLink_landing_target_message(
        0, 0, 12, 0, 0, 1.0, 0, 0, 1.0, 0.0, 0.0, [1, 0, 0, 0], 2, 1
    )
    rp.inbox += attacker.frame(landing)
    rp.inbox += attacker.frame(codec.to_mavlink(TargetPose(0, 0.2, 0, 0), codec.ROBOT))
    assert robot.poll(0.0) == []
    assert robot.stats["rejected_unsigned"] == 2
    # LANDING_TARGET is not our message at all any more, even signed with the key
    signed = Forger(codec.DRONE, key=KEY).frame(landing, timestamp=now_ts())
    rp.inbox += signed
    assert robot.poll(0.1) == []
    assert rx_records(robot)[-1].detail == "unknown_message"


def test_target_pose_goes_addressed_so_an_autopilot_ignores_it():
    dp, _, drone, _ = pair()
    drone.send(TargetPose(1.0, 2.0, 0.5, 0.1), 1.0)
    (m,) = mavlink2.MAVLink(None).parse_buffer(dp.sent[0])
    assert m.get_type() == "TUNNEL"  # not LANDING_TARGET (no target ids: PLND_TYPE=1 takes it)
    assert (m.target_system, m.target_component) == (codec.ROBOT.sysid, codec.ROBOT.compid)
    assert m.payload_type >= 32768  # MAVLink's local/private payload range


def test_fake_grasp_confirmed_and_retry_to_the_drone_are_rejected():
    _, _, drone, _ = pair()
    dp_in = drone._port  # the attacker transmits into the drone's receive stream
    attacker = Forger(codec.ROBOT)
    for msg in (GraspConfirmed(), RetryRequest(RetryReason.UNSTABLE)):
        dp_in.inbox += attacker.frame(command(msg, target=codec.DRONE))
    assert drone.poll(0.0) == []
    assert drone.stats["rejected_unsigned"] == 2


def test_wrong_key_is_a_bad_signature():
    _, rp, _, robot = pair()
    rp.inbox += Forger(codec.DRONE, key=bytes(range(32, 64))).frame(
        command(StartMission(1)), timestamp=now_ts(1)
    )
    assert robot.poll(0.0) == []
    assert robot.stats["rejected_bad_signature"] == 1


def captured_command(dp, index: int = 0) -> bytes:
    frames = [f for f in dp.sent if mavlink2.MAVLink(None).parse_buffer(f)[0].command]
    return frames[index]


def test_replay_of_a_captured_signed_frame_within_a_boot_is_rejected():
    dp, rp, drone, robot = pair()
    drone.send(AbortMission("operator", mission_id=9, attempt=1), 1.0)
    frame = dp.sent[0]
    assert robot.poll(1.0) == [AbortMission("operator", mission_id=9, attempt=1)]
    sent_before = robot.stats["frames_sent"]
    rp.inbox += frame  # the attacker plays the captured frame again
    assert robot.poll(1.5) == []
    assert robot.stats["rejected_replay"] == 1
    assert robot.stats["frames_sent"] == sent_before  # no ack for a replay either


def test_old_command_is_not_acceptable_again_after_256_others():
    dp, rp, drone, robot = pair()
    for k in range(300):
        drone.send(StartMission(k), k * 0.01)
        robot.poll(k * 0.01)
    assert robot.stats["commands_received"] == 300
    rp.inbox += dp.sent[0]  # the first StartMission: out of the 256-key dedupe window now
    assert robot.poll(3.0) == []
    assert robot.stats["rejected_replay"] == 1


def test_without_signing_the_dedupe_window_alone_would_let_it_through():
    """Why signing is on: the unsigned link accepts the old command again."""
    dp, rp, drone, robot = pair(key=None)
    for k in range(300):
        drone.send(StartMission(k), 0.0)
        robot.poll(0.0)
    rp.inbox += dp.sent[0]
    assert robot.poll(3.0) == [StartMission(0)]


def boot(key_path, clock, role="robot"):
    from link_fakes import PipePort

    port = PipePort()
    port.peer = PipePort()
    return port, LinkEndpoint(port, role, key=load_key(key_path), clock=clock)


def test_replay_after_a_restart_with_the_same_key_is_rejected(tmp_path):
    key_path = generate_key(tmp_path / "link.key")
    clock = Clock(10.0)
    drone_port, drone = boot(key_path, clock, "drone")
    robot_port, robot = boot(key_path, clock)
    drone.send(StartMission(1, mission_id=5), 10.0)
    captured = drone_port.sent[0]
    robot_port.inbox += captured
    assert robot.poll(10.0) == [StartMission(1, mission_id=5)]
    # no close(): the robot crashes; the accepted command was persisted at once
    clock.t = 15.0  # 5 s later: well inside the 60 s new-stream window
    robot_port, robot = boot(key_path, clock)
    robot_port.inbox += captured
    assert robot.poll(15.0) == []
    assert robot.stats["rejected_replay"] == 1
    # the genuine drone, still running, is not affected
    drone.send(StartMission(2, mission_id=5), 15.0)
    robot_port.inbox += drone_port.sent[-1]
    assert robot.poll(15.1) == [StartMission(2, mission_id=5)]


def test_without_the_state_only_the_one_minute_window_protects(tmp_path):
    """The documented limit: a lost .state file leaves the spec's 60 s new-stream window."""
    key_path = generate_key(tmp_path / "link.key")
    clock = Clock(10.0)
    drone_port, drone = boot(key_path, clock, "drone")
    drone.send(StartMission(1), 10.0)
    captured = drone_port.sent[0]
    state_file = tmp_path / "link.key.state"
    clock.t = 80.0  # 70 s later, the robot boots with no state at all
    state_file.unlink(missing_ok=True)
    robot_port, robot = boot(key_path, clock)
    robot_port.inbox += captured
    assert robot.poll(80.0) == []
    assert robot.stats["rejected_replay"] == 1  # a new stream more than 60 s stale


def test_downgrade_to_mavlink1_is_rejected():
    _, rp, _, robot = pair()
    attacker = Forger(codec.DRONE)
    rp.inbox += attacker.frame(command(StartMission(1)), v1=True)
    rp.inbox += attacker.frame(codec.heartbeat(codec.DRONE), v1=True)
    assert robot.poll(0.0) == []
    assert robot.stats["rejected_v1"] == 2 and robot.stats["frames_rejected_v1"] == 2
    assert robot.stats["heartbeats_received"] == 0


def setup_signing(target=codec.ROBOT):
    return mavlink2.MAVLink_setup_signing_message(
        target.sysid, target.compid, list(bytes(range(7, 39))), 0
    )


def test_setup_signing_is_never_taken_from_the_air():
    dp, rp, drone, robot = pair()
    rp.inbox += Forger(codec.DRONE).frame(setup_signing())
    # signed with the real key (10 ms old, so the drone's next frame is newer)
    rp.inbox += Forger(codec.DRONE, key=KEY).frame(setup_signing(), timestamp=now_ts(-0.01))
    assert robot.poll(1.0) == []
    assert robot.stats["rejected_unsigned"] == 1 and robot.stats["rejected_other"] == 1
    assert rx_records(robot)[-1].detail == "setup_signing"
    drone.send(StartMission(3), 1.1)  # the link still uses the original key
    assert robot.poll(1.2) == [StartMission(3)]


def test_forged_future_timestamp_does_not_block_the_genuine_stream():
    dp, rp, drone, robot = pair()
    drone.send(StartMission(1), 0.0)
    assert robot.poll(0.0) == [StartMission(1)]
    forged = Forger(codec.DRONE, key=bytes(range(32, 64)))
    forged.mav.signing.link_id = LINK_IDS["drone"]
    rp.inbox += forged.frame(codec.heartbeat(codec.DRONE), timestamp=now_ts(10**6))
    assert robot.poll(0.1) == []
    assert robot.stats["rejected_bad_signature"] == 1
    drone.send(StartMission(2), 0.2)
    assert robot.poll(0.3) == [StartMission(2)]


@pytest.mark.parametrize("hardened", [True, False])
def test_pymavlink_alone_is_blocked_by_one_forged_future_frame(hardened):
    """pymavlink records the stream timestamp before checking the hash (link.md pitfall 2)."""
    tx = Forger(codec.DRONE, key=KEY)
    rx = HardenedMAVLink(None) if hardened else mavlink2.MAVLink(None)
    rx.robust_parsing = True
    rx.signing.secret_key = KEY
    hb = codec.heartbeat(codec.DRONE)
    assert rx.parse_buffer(tx.frame(hb, timestamp=1000))[0].get_type() == "HEARTBEAT"
    attacker = Forger(codec.DRONE, key=bytes(range(32, 64)))
    assert rx.parse_buffer(attacker.frame(hb, timestamp=10**12))[0].get_type() == "BAD_DATA"
    genuine = rx.parse_buffer(tx.frame(hb))[0].get_type()
    assert genuine == ("HEARTBEAT" if hardened else "BAD_DATA")


def test_a_frame_reflected_back_to_its_sender_is_rejected():
    dp, rp, drone, robot = pair()
    robot.send(GraspConfirmed(), 0.0)
    rp.inbox += rp.sent[0]  # the robot's own signed frame, sent back to the robot
    assert robot.poll(0.1) == []
    assert robot.stats["rejected_other"] == 1
    assert rx_records(robot)[-1].detail == "wrong_stream"


def test_only_the_local_radios_radio_status_passes_unsigned():
    _, rp, _, robot = pair()
    status = mavlink2.MAVLink_radio_status_message(1, 2, 3, 4, 5, 6, 7)
    rp.inbox += Forger(codec.Identity("radio", 51, 68, 0)).frame(status)
    rp.inbox += Forger(codec.Identity("radio", 77, 68, 0)).frame(status)  # another source
    wrong = Forger(codec.Identity("radio", 51, 68, 0), key=bytes(range(32, 64)))
    rp.inbox += wrong.frame(status, timestamp=now_ts())  # pitfall 3: wrongly signed
    assert robot.poll(0.0) == []
    assert robot.stats["radio_status_received"] == 1
    assert robot.stats["rejected_unsigned"] == 1 and robot.stats["rejected_bad_signature"] == 1


def test_malformed_signed_payload_is_rejected_other_never_raises():
    _, rp, _, robot = pair()
    bad_pose = mavlink2.MAVLink_tunnel_message(2, 25, codec.TARGET_POSE_PAYLOAD_TYPE, 21, [1] * 128)
    bad_pose.payload[9:13] = [0xFF, 0xFF, 0xC0, 0x7F]  # x = NaN
    rp.inbox += Forger(codec.DRONE, key=KEY).frame(bad_pose, timestamp=now_ts())
    assert robot.poll(0.0) == []
    assert robot.stats["rejected_other"] == 1
    assert rx_records(robot)[-1].detail == "bad_content"


def test_intruder_on_the_simulated_channel_cannot_steer_the_robot():
    ch = SikChannel(LinkParams(**CLEAN), seed=1)
    clock = sim_clock(lambda: ch.now)
    drone = LinkEndpoint(ch.drone_port, "drone", key=KEY, clock=clock)
    robot = LinkEndpoint(ch.robot_port, "robot", key=KEY, clock=clock)
    attacker = Forger(codec.DRONE)
    ch.inject(0.5, "robot", attacker.frame(command(AbortMission("operator"))))
    ch.inject(0.6, "robot", attacker.frame(command(StartMission(7)), v1=True))
    got = []
    for k in range(100):
        t = k * 0.02
        ch.advance(t)
        got += robot.poll(t)
        drone.poll(t)
        if k == 10:
            drone.send(StartMission(1), t)
        drone.tick(t), robot.tick(t)
    assert got == [StartMission(1)]
    assert robot.stats["rejected_unsigned"] == 1 and robot.stats["rejected_v1"] == 1
    assert ch.stats["drone_to_robot"]["bytes_injected"] > 0
