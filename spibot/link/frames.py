"""What an endpoint keeps of the traffic: every raw frame (bounded), received texts (bounded).

Every frame a side sends or receives becomes a `FrameRecord` (with its verdict) in a bounded
buffer the caller drains each loop iteration (`LinkEndpoint.drain_frames()`), e.g. into the
`/link/frames` MCAP topic as `FrameRecord.to_log()`. If the caller never drains, the oldest
records are dropped and counted: memory stays bounded whatever a transmitter sends. Received
human-readable STATUSTEXT goes to a ring buffer of its own; everything else is counters only.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Literal

Side = Literal["robot", "drone"]
Direction = Literal["tx", "rx"]
Reason = Literal["unsigned", "bad_signature", "replay", "v1", "other"]
REJECTION_REASONS: tuple[Reason, ...] = ("unsigned", "bad_signature", "replay", "v1", "other")


@dataclass(frozen=True)
class FrameRecord:
    """One raw frame sent or received by `side`, with what the endpoint made of it.

    `accepted` is always True for tx. For a rejected rx frame, `reason` is one of
    REJECTION_REASONS and `detail` says more (e.g. reason "other", detail "bad_crc").
    """

    t: float
    direction: Direction
    msg_type: str  # pymavlink type name; "BAD_DATA" for bytes that are not a whole frame
    sysid: int
    compid: int
    data: bytes
    side: Side = "robot"
    accepted: bool = True
    reason: Reason | None = None
    detail: str | None = None

    @property
    def dir(self) -> Direction:
        return self.direction

    @property
    def hex(self) -> str:
        return self.data.hex()

    def to_log(self) -> dict[str, object]:
        """The `/link/frames` MCAP message: {t, side, dir, hex, accepted, reason}."""
        return {
            "t": self.t,
            "side": self.side,
            "dir": self.direction,
            "hex": self.hex,
            "accepted": self.accepted,
            "reason": self.reason,
        }


class FrameLog:
    """A bounded FIFO of FrameRecords; the oldest are dropped (and counted) when full."""

    def __init__(self, max_records: int) -> None:
        self.max_records = max_records
        self._records: deque[FrameRecord] = deque(maxlen=max(max_records, 1))
        self.overflow = 0

    def append(self, record: FrameRecord) -> None:
        if self.max_records == 0:
            return
        if len(self._records) == self.max_records:
            self.overflow += 1
        self._records.append(record)

    def drain(self) -> list[FrameRecord]:
        out = list(self._records)
        self._records.clear()
        return out

    def __len__(self) -> int:
        return len(self._records)


class TextLog:
    """A ring buffer of received human-readable texts: (t, severity, text)."""

    def __init__(self, max_texts: int) -> None:
        self._texts: deque[tuple[float, int, str]] = deque(maxlen=max_texts)
        self.overflow = 0

    def append(self, t: float, severity: int, text: str) -> None:
        if self._texts.maxlen == 0:
            return
        if len(self._texts) == self._texts.maxlen:
            self.overflow += 1
        self._texts.append((t, severity, text))

    def drain(self) -> list[tuple[float, int, str]]:
        out = list(self._texts)
        self._texts.clear()
        return out

    def __len__(self) -> int:
        return len(self._texts)
