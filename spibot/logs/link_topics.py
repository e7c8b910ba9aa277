"""The radio's MCAP topics: every raw MAVLink frame an endpoint sent or received.

- `/link/frames`: both sides on one topic, `FrameRecord.to_log()` = {t, side, dir ("tx" |
  "rx"), hex, accepted, reason}: what each side made of every frame (reason is one of
  unsigned, bad_signature, replay, v1, other, or null when accepted). A replay attack can
  be built from it (rx frames that were accepted), and an attack read from it.
- `/link/<name>` (name = "robot" or "drone"): direction, message type, system/component id
  and the frame's bytes in hex.

Both are stamped with the time the endpoint handled the frame, with explicit JSON schemas
(`spibot.LinkFrame`, `spibot.LinkSideFrame`).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING

from spibot.logs.json_schema import boolean, integer, number, obj, string
from spibot.logs.mcap_log import McapLog

if TYPE_CHECKING:
    from spibot.link.endpoint import FrameRecord

FRAMES_TOPIC = "/link/frames"
FRAME_SCHEMA = obj(
    {
        "t": number("time the endpoint handled the frame, s"),
        "side": string("robot | drone"),
        "dir": string("tx | rx"),
        "hex": string("the frame's bytes"),
        "accepted": boolean(),
        "reason": string("null, unsigned, bad_signature, replay, v1 or other"),
    }
)
SIDE_FRAME_SCHEMA = obj(
    {
        "direction": string("tx | rx"),
        "msg_type": string("pymavlink type name; BAD_DATA for bytes that are not a frame"),
        "sysid": integer(),
        "compid": integer(),
        "hex": string(),
    }
)


def declare_link_topics(log: McapLog, link_name: str) -> None:
    """Register `/link/frames` and `/link/<link_name>` now (else done by the first frame)."""
    if not log.has_topic(FRAMES_TOPIC):
        log.add_topic(FRAMES_TOPIC, FRAME_SCHEMA, "spibot.LinkFrame")
    topic = f"/link/{link_name}"
    if not log.has_topic(topic):
        log.add_topic(topic, SIDE_FRAME_SCHEMA, "spibot.LinkSideFrame")


def log_link_frames(log: McapLog, link_name: str, frames: Iterable[FrameRecord]) -> None:
    """Write `frames` (from `LinkEndpoint.drain_frames()`) on `/link/<link_name>` and
    `/link/frames`."""
    for frame in frames:
        declare_link_topics(log, link_name)
        log.write(
            f"/link/{link_name}",
            frame.t,
            {
                "direction": frame.direction,
                "msg_type": frame.msg_type,
                "sysid": frame.sysid,
                "compid": frame.compid,
                "hex": frame.data.hex(),
            },
        )
        log.write(FRAMES_TOPIC, frame.t, frame.to_log())
