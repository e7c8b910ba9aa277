"""The MAVLink 2 replay rule, per signed stream, over timestamps that survive a restart.

MAVLink spec (link.md "Replay rules"): on a stream (link id, sysid, compid) timestamps must
strictly increase; a stream not seen before is accepted only if its timestamp is at most one
minute behind the receiver's local timestamp. The newest accepted timestamp of each stream
lives in a `SigningState`, so after a restart with a persisted state a frame captured in the
previous boot is "not newer" and rejected, rather than "a new stream within the minute".

Only frames whose signature has already been verified reach `accept` (a forged frame must not
move a stream forward: link.md pitfall 2).
"""

from __future__ import annotations

from spibot.link.signing_state import SigningState, Stream

TIMESTAMP_UNITS_PER_S = 100_000  # signing timestamps count 10 us units
NEW_STREAM_WINDOW_S = 60.0  # MAVLink spec: a new stream may be at most 1 minute stale
NEW_STREAM_WINDOW = round(NEW_STREAM_WINDOW_S * TIMESTAMP_UNITS_PER_S)


class ReplayGuard:
    """Accept a verified timestamp only if it is newer than everything seen on its stream."""

    def __init__(self, state: SigningState, new_stream_window: int = NEW_STREAM_WINDOW) -> None:
        self.state = state
        self.new_stream_window = new_stream_window

    def is_fresh(self, stream: Stream, timestamp: int, local_timestamp: int) -> bool:
        newest = self.state.rx.get(stream)
        if newest is not None:
            return timestamp > newest
        return timestamp + self.new_stream_window >= local_timestamp

    def accept(self, stream: Stream, timestamp: int) -> None:
        self.state.note_accepted(stream, timestamp)
