"""Reliable commands over a lossy link: sequence numbers, retransmission, acks, dedupe.

The sender gives every command instance a sequence number (param7) and retransmits it with
`confirmation` + 1 every retry interval until a COMMAND_ACK naming (command, sequence) arrives
or the retry limit is reached. The receiver acks every copy and delivers each (command,
sequence) once, remembering the last `window` keys. The dedupe window is not a security
boundary: with signing, a replayed copy never gets this far (its timestamp is not newer), and
a genuine retransmission is a new frame with a new timestamp.

No I/O here: the endpoint builds and sends the frames.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from enum import StrEnum

from pymavlink.dialects.v20 import common as mavlink2

from spibot.core.messages import AppMessage
from spibot.link.commands import MAX_EXACT_FLOAT_INT

FAILED_KEPT = 256  # commands given up on, kept for drain_failed() (bounded)


@dataclass
class PendingCommand:
    msg: AppMessage
    command: int
    seq: int
    first_sent_t: float
    next_due_t: float
    confirmation: int = 0


class AckOutcome(StrEnum):
    ACKED = "acked"
    REJECTED = "rejected"
    IN_PROGRESS = "in_progress"
    STALE = "stale"  # names no pending command (a duplicate ack, or one we gave up on)


class CommandSender:
    """Commands in flight: what is due for retransmission, what was acked or failed."""

    def __init__(self, retry_interval_s: float, max_retransmits: int) -> None:
        self.retry_interval_s = retry_interval_s
        self.max_retransmits = max_retransmits
        self.pending: dict[int, PendingCommand] = {}
        self.failed: deque[AppMessage] = deque(maxlen=FAILED_KEPT)
        self.ack_latencies_s: deque[float] = deque(maxlen=1000)
        self._next_seq = 0

    def allocate_seq(self) -> int:
        seq = self._next_seq
        self._next_seq = (self._next_seq + 1) % MAX_EXACT_FLOAT_INT
        return seq

    def track(self, msg: AppMessage, command: int, seq: int, t: float) -> None:
        self.pending[seq] = PendingCommand(msg, command, seq, t, t + self.retry_interval_s)

    def due(self, t: float) -> tuple[list[PendingCommand], int]:
        """Commands to retransmit now (confirmation already raised), and how many gave up."""
        resend: list[PendingCommand] = []
        gave_up = 0
        for seq, p in list(self.pending.items()):
            if t < p.next_due_t:
                continue
            if p.confirmation >= self.max_retransmits:
                del self.pending[seq]
                self.failed.append(p.msg)
                gave_up += 1
                continue
            p.confirmation += 1
            p.next_due_t = t + self.retry_interval_s
            resend.append(p)
        return resend, gave_up

    def on_ack(self, command: int, seq: int, result: int, t: float) -> AckOutcome:
        p = self.pending.get(seq)
        if p is None or p.command != command:
            return AckOutcome.STALE
        if result == mavlink2.MAV_RESULT_IN_PROGRESS:
            p.next_due_t = t + self.retry_interval_s
            return AckOutcome.IN_PROGRESS
        del self.pending[seq]
        if result == mavlink2.MAV_RESULT_ACCEPTED:
            self.ack_latencies_s.append(t - p.first_sent_t)
            return AckOutcome.ACKED
        self.failed.append(p.msg)
        return AckOutcome.REJECTED

    def drain_failed(self) -> list[AppMessage]:
        out = list(self.failed)
        self.failed.clear()
        return out


class CommandDeduper:
    """Remembers the last `window` (command, sequence) keys delivered."""

    def __init__(self, window: int) -> None:
        self.window = window
        self._order: deque[tuple[int, int]] = deque()
        self._seen: set[tuple[int, int]] = set()

    def first_time(self, key: tuple[int, int]) -> bool:
        if key in self._seen:
            return False
        self._order.append(key)
        self._seen.add(key)
        if len(self._order) > self.window:
            self._seen.discard(self._order.popleft())
        return True
