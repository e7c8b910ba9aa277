"""The human-readable STATUSTEXT in the link frames a side sent, for the log's `/log` lines.

The frames are parsed with pymavlink without their key (a signed frame parses; its
signature is not checked: these are our own sent frames, the verdicts are on
`/link/frames`). The twice-a-second RobotStatus (STATUSTEXT "RS ...") is left out.
"""

from __future__ import annotations

from collections.abc import Iterable

from pymavlink.dialects.v20 import common as mavlink2

from spibot.link import codec
from spibot.link.frames import FrameRecord


class StatusTexts:
    """The human-readable STATUSTEXT in the frames a side sent (RobotStatus left out)."""

    def __init__(self) -> None:
        self._parser = mavlink2.MAVLink(None)  # parses signed frames without checking them
        self._parser.robust_parsing = True

    def of(self, frames: Iterable[FrameRecord]) -> list[tuple[float, int, str]]:
        """(t, MAV_SEVERITY, text) of every event text in the tx frames among `frames`."""
        texts = []
        for frame in frames:
            if frame.direction != "tx" or frame.msg_type != "STATUSTEXT":
                continue
            for message in self._parser.parse_buffer(bytearray(frame.data)) or []:
                if message.get_type() != "STATUSTEXT":
                    continue
                text = codec.statustext_of(message)
                if not text.startswith(codec.ROBOT_STATUS_PREFIX + " "):
                    texts.append((frame.t, int(message.severity), text))
        return texts
