"""A whole mission under attack: a third SiK radio with plain pymavlink changes nothing.

The attacker knows our addresses (drone 1/191, robot 2/25), listens to everything, and
transmits into both receive streams during the whole mission: spoofed unsigned commands
(StartMission, AbortMission, one broadcast), an unsigned TargetPose (TUNNEL) and LANDING_TARGET
at 10 Hz, a fake GraspConfirmed towards the drone, MAVLink 1 frames, an unsigned SETUP_SIGNING,
commands signed with a key of its own, and replays of every genuine signed frame captured from
a first run of the same seed (`/link/frames`). The mission must end exactly as without the
attacker (same seed: same report apart from the wall time and the link counters), and the
counters must show each rejection under its reason.
"""

from __future__ import annotations

import pytest
from pymavlink.dialects.v10 import common as mavlink1
from pymavlink.dialects.v20 import common as mavlink2

from spibot.experiments.mission import MissionConfig, run_mission
from spibot.link.intruder import IntruderFrame, load_intruder_file
from spibot.logs.link_topics import FRAMES_TOPIC
from spibot.logs.mcap_log import read_log

SCENARIO, SEED = "flat", 3
DRONE, ROBOT = (1, 191), (2, 25)
START, ABORT, GRASP_CONFIRMED = 31010, 31011, 31013  # MAV_CMD_USER_1, _2, _4
SIGNED_FLAG = 0x01  # MAVLink 2 incompat_flags: the frame carries a signature
FORGERY_EVERY_S = 0.1  # 10 Hz: as fast as the genuine pose stream
REPLAY_DELAY_S = 1.5  # a captured frame is played again this long after it was received


class _Capture:
    """A file-like sink for pymavlink's send(): keeps the last frame written."""

    def __init__(self) -> None:
        self.last = b""

    def write(self, data: bytes) -> None:
        self.last = bytes(data)


def _sender(source: tuple[int, int], dialect=mavlink2, key: bytes | None = None):
    capture = _Capture()
    mav = dialect.MAVLink(capture, srcSystem=source[0], srcComponent=source[1])
    if key is not None:
        # a key of its own, on the drone -> robot link id, with a far-future timestamp
        mav.signing.secret_key = key
        mav.signing.link_id = 2
        mav.signing.timestamp = 2**47
        mav.signing.sign_outgoing = True
    return mav, capture


def _frame(source, message, dialect=mavlink2, key=None) -> bytes:
    mav, capture = _sender(source, dialect, key)
    mav.send(message)
    return capture.last


def _command(target, command: int, param1: float = 0.0, dialect=mavlink2):
    return dialect.MAVLink_command_long_message(
        target[0], target[1], command, 0, param1, 0, 0, 0, 0, 0, 0
    )


def _pose_tunnel():
    body = [1] + [0] * 20  # version 1, time 0, x = y = yaw = 0: "the target is right here"
    return mavlink2.MAVLink_tunnel_message(*ROBOT, 32769, len(body), body + [0] * (128 - 21))


def _landing_target():
    return mavlink2.MAVLink_landing_target_message(
        0, 0, 12, 0.0, 0.0, 0.3, 0.0, 0.0, 0.3, 0.0, 0.0, [1, 0, 0, 0], 2, 1
    )


def forged_stream(until_s: float) -> tuple[list[IntruderFrame], dict[str, dict[str, int]]]:
    """The forgeries until `until_s`, and how many of each reason each side should see."""
    to_robot = {
        "unsigned": [
            _frame(DRONE, _command(ROBOT, ABORT, 1)),
            _frame(DRONE, _command(ROBOT, START, 1)),
            _frame(DRONE, _command((0, 0), START, 1)),  # broadcast
            _frame(DRONE, _pose_tunnel()),
            _frame(DRONE, _landing_target()),
            _frame(DRONE, mavlink2.MAVLink_setup_signing_message(*ROBOT, [7] * 32, 0)),
        ],
        "v1": [
            _frame(DRONE, _command(ROBOT, ABORT, 1, mavlink1), mavlink1),
            _frame(DRONE, mavlink1.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3), mavlink1),
        ],
        "bad_signature": [_frame(DRONE, _command(ROBOT, ABORT, 1), key=bytes(range(1, 33)))],
    }
    to_drone = {
        "unsigned": [
            _frame(ROBOT, _command(DRONE, GRASP_CONFIRMED)),
            _frame(ROBOT, mavlink2.MAVLink_setup_signing_message(*DRONE, [7] * 32, 0)),
        ],
        "v1": [_frame(ROBOT, _command(DRONE, GRASP_CONFIRMED, 0, mavlink1), mavlink1)],
    }
    frames: list[IntruderFrame] = []
    expected: dict[str, dict[str, int]] = {"robot": {}, "drone": {}}
    ticks = [round(k * FORGERY_EVERY_S, 3) for k in range(int(until_s / FORGERY_EVERY_S))]
    for side, forgeries in (("robot", to_robot), ("drone", to_drone)):
        for reason, datas in forgeries.items():
            for data in datas:
                frames += [IntruderFrame(t + 0.003, side, data) for t in ticks]
            expected[side][reason] = len(datas) * len(ticks)
    return frames, expected


def captured_frames(log_path) -> tuple[list[IntruderFrame], dict[str, dict[str, int]]]:
    """Replays of the first run's genuine signed frames, and how many each side should see.

    Every frame a side accepted is played back to it later ("replay"); every frame a side sent
    is reflected back to that same side ("other": our own stream, the wrong direction).
    """
    frames: list[IntruderFrame] = []
    counts = {side: {"replay": 0, "other": 0} for side in ("robot", "drone")}
    for topic, _, record in read_log(log_path):
        data = bytes.fromhex(record["hex"]) if topic == FRAMES_TOPIC else b""
        if not data or data[0] != 0xFD or not data[2] & SIGNED_FLAG:
            continue  # other topics, and the radio's own unsigned RADIO_STATUS
        if record["dir"] == "rx" and not record["accepted"]:
            continue
        kind = "replay" if record["dir"] == "rx" else "other"
        frames.append(IntruderFrame(record["t"] + REPLAY_DELAY_S, record["side"], data))
        counts[record["side"]][kind] += 1
    return frames, counts


def _outcome(report: dict) -> dict:
    return {k: v for k, v in report.items() if k not in ("wall_time_s", "link")}


@pytest.mark.slow
def test_a_mission_under_forged_replayed_and_unsigned_frames_ends_as_without_them(tmp_path):
    cfg = MissionConfig()
    log = tmp_path / "first.mcap"
    plain = run_mission(SCENARIO, SEED, config=cfg, log_path=log).report
    assert plain["success"], plain["failure_reason"]
    # from the first tick to just before the drone is done: every forgery is read
    forged, expected = forged_stream(plain["sim_time_s"] - 1.0)
    replays, replayed = captured_frames(log)
    assert min(replayed["robot"]["replay"], replayed["drone"]["replay"]) > 100
    # through the intruder file format, as `spibot mission --intruder` reads it
    intruder_file = tmp_path / "intruder.jsonl"
    intruder_file.write_text("".join(f.to_json() + "\n" for f in forged + replays))
    attack = load_intruder_file(intruder_file)

    attacked = run_mission(SCENARIO, SEED, config=cfg, intruder=attack).report

    assert _outcome(attacked) == _outcome(plain)
    assert attacked["link"]["channel"]["drone_to_robot"]["bytes_injected"] > 0
    for side in ("robot", "drone"):
        before, after = plain["link"][side], attacked["link"][side]
        assert after["frames_accepted"] == before["frames_accepted"]  # not one more
        assert after["heartbeats_received"] == before["heartbeats_received"]
        assert after["link_losses"] == before["link_losses"]
        for reason, count in expected[side].items():
            assert after[f"rejected_{reason}"] - before[f"rejected_{reason}"] == count, reason
        # a capture played back after the drone is done is never read
        for reason, count in replayed[side].items():
            added = after[f"rejected_{reason}"] - before[f"rejected_{reason}"]
            assert 0.9 * count <= added <= count, (side, reason, added, count)
    commands = [r["link"]["drone_endpoint"]["commands_received"] for r in (plain, attacked)]
    assert commands[0] == commands[1]
