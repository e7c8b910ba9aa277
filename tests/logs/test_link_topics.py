"""The link's MCAP topics: `/link/frames` (both sides, with verdicts) beside `/link/<side>`."""

from __future__ import annotations

from pathlib import Path

from spibot.link.frames import FrameRecord
from spibot.logs.link_topics import FRAMES_TOPIC, log_link_frames
from spibot.logs.mcap_log import McapLog, read_log


def test_every_frame_goes_on_its_side_topic_and_on_link_frames(tmp_path: Path):
    sent = FrameRecord(0.5, "tx", "HEARTBEAT", 2, 25, b"\xfd\x09", side="robot")
    refused = FrameRecord(
        0.7, "rx", "COMMAND_LONG", 1, 191, b"\xfd\x21", "robot", False, "unsigned", "unsigned"
    )
    accepted = FrameRecord(0.9, "rx", "HEARTBEAT", 2, 25, b"\xfd\x0a", side="drone")
    path = tmp_path / "l.mcap"
    with McapLog(path) as log:
        log_link_frames(log, "robot", [sent, refused])
        log_link_frames(log, "drone", [accepted])
    messages = list(read_log(path))
    frames = [m for topic, _, m in messages if topic == FRAMES_TOPIC]
    assert frames == [sent.to_log(), refused.to_log(), accepted.to_log()]
    assert frames[1] == {
        "t": 0.7,
        "side": "robot",
        "dir": "rx",
        "hex": "fd21",
        "accepted": False,
        "reason": "unsigned",
    }
    assert frames[0]["accepted"] and frames[0]["reason"] is None
    robot = [m for topic, _, m in messages if topic == "/link/robot"]
    assert [m["msg_type"] for m in robot] == ["HEARTBEAT", "COMMAND_LONG"]
    assert robot[1] == {
        "direction": "rx",
        "msg_type": "COMMAND_LONG",
        "sysid": 1,
        "compid": 191,
        "hex": "fd21",
    }
    assert [t for topic, t, _ in messages if topic == "/link/drone"] == [0.9]


def test_strict_json_text_writes_null_for_non_finite_numbers():
    from spibot.logs.mcap_log import strict_json_text

    assert (
        strict_json_text({"a": float("nan"), "b": [1.0, float("inf")]})
        == '{"a":null,"b":[1.0,null]}'
    )
    assert strict_json_text({"a": 1}, indent=1) == '{\n "a": 1\n}'
