"""The radio's MCAP topics: every raw MAVLink frame an endpoint sent or received.

`/link/<name>` (name = "robot" or "drone"): direction, message type, system/component id and
the frame's bytes in hex, stamped with the time the endpoint handled it.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING

from spibot.logs.mcap_log import McapLog

if TYPE_CHECKING:
    from spibot.link.endpoint import FrameRecord


def log_link_frames(log: McapLog, link_name: str, frames: Iterable[FrameRecord]) -> None:
    """Write `frames` (from `LinkEndpoint.drain_frames()`) on `/link/<link_name>`."""
    for frame in frames:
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
