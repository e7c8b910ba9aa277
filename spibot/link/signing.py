"""MAVLink 2 signing for the link: clocks, link ids, and pymavlink's parser with its flaws fixed.

Outgoing timestamps (MAVLink spec): units of 10 us since 2015-01-01 00:00 UTC, read from a
clock source passed in, a callable returning Unix seconds:
- hardware: `wall_clock` (time.time);
- simulation: `sim_clock(lambda: channel.now)`, i.e. `SIM_EPOCH_UNIX_S + t`, so a seeded
  mission signs the same bytes on every run.
The endpoint starts at max(now, last sent + 1, newest seen) from the persisted state and sends
ts = max(ts + 1, now) (pymavlink adds the +1 per frame; link.md pitfall 4).

Link ids, one per direction, so the two ends never share a stream and a frame reflected back
to its sender is recognisably "the wrong direction": robot -> drone 1, drone -> robot 2.

`HardenedMAVLink` is pymavlink's parser with:
- the hash verified BEFORE any timestamp is recorded (pymavlink records first: one forged
  frame with a future timestamp would block the genuine stream; link.md pitfall 2);
- the replay rule against a `ReplayGuard` whose timestamps are persisted across restarts;
- only the one expected incoming stream accepted (peer's link id, sysid, compid);
- every signature rejection tagged with its cause in the BAD_DATA reason
  ("Invalid signature: unsigned | bad_signature | replay | wrong_stream"), and on a frame
  the unsigned callback let through despite a failed check, in `m._signature_failure`.
"""

from __future__ import annotations

import hashlib
import hmac
import time
from collections.abc import Callable
from enum import StrEnum

from pymavlink.dialects.v20 import common as mavlink2

from spibot.link.replay import TIMESTAMP_UNITS_PER_S, ReplayGuard
from spibot.link.signing_state import SigningState, Stream

SIGNING_EPOCH_UNIX_S = 1420070400  # 2015-01-01 00:00 UTC (MAVLink signing epoch)
SIM_EPOCH_UNIX_S = 1735689600.0  # 2025-01-01 00:00 UTC: Unix time at simulated t = 0
LINK_IDS: dict[str, int] = {"robot": 1, "drone": 2}  # the link id each role signs with
SIGNATURE_BLOCK_BYTES = 13  # link id (1) + timestamp (6) + signature (6)
INVALID_SIGNATURE = "Invalid signature"  # pymavlink's MAVError text for a refused frame

Clock = Callable[[], float]  # returns Unix seconds


class SignatureFailure(StrEnum):
    UNSIGNED = "unsigned"
    BAD_SIGNATURE = "bad_signature"
    REPLAY = "replay"
    WRONG_STREAM = "wrong_stream"


def wall_clock() -> float:
    """Unix seconds from the system clock (hardware)."""
    return time.time()


def sim_clock(sim_time: Callable[[], float], epoch_unix_s: float = SIM_EPOCH_UNIX_S) -> Clock:
    """Unix seconds in a simulation: `epoch_unix_s + sim_time()` (deterministic)."""
    return lambda: epoch_unix_s + sim_time()


def signing_timestamp(unix_s: float) -> int:
    """A Unix time as a MAVLink signing timestamp (10 us units since 2015-01-01)."""
    return max(0, int((unix_s - SIGNING_EPOCH_UNIX_S) * TIMESTAMP_UNITS_PER_S))


def is_signed_frame(raw: bytes) -> bool:
    """The MAVLink 2 incompat flag 'signed' is set on this frame."""
    return len(raw) > 2 and raw[0] == mavlink2.PROTOCOL_MARKER_V2 and bool(raw[2] & 0x01)


def signature_failure_of(bad: mavlink2.MAVLink_bad_data) -> SignatureFailure | None:
    """The tagged cause of a BAD_DATA produced by a signature rejection, else None."""
    reason = str(bad.reason)
    if not reason.startswith(INVALID_SIGNATURE):
        return None
    tag = reason[len(INVALID_SIGNATURE) :].lstrip(": ")
    try:
        return SignatureFailure(tag)
    except ValueError:
        return SignatureFailure.BAD_SIGNATURE


class HardenedMAVLink(mavlink2.MAVLink):
    """pymavlink's MAVLink 2 parser/sender with a verify-first, persisted replay check."""

    def __init__(
        self,
        file: object,
        src_system: int = 0,
        src_component: int = 0,
        guard: ReplayGuard | None = None,
        expected_stream: Stream | None = None,
    ) -> None:
        super().__init__(file, src_system, src_component)
        self.robust_parsing = True  # bad input becomes BAD_DATA, never an exception
        self.guard = guard if guard is not None else ReplayGuard(SigningState())
        self.expected_stream = expected_stream
        self._failure: SignatureFailure | None = None

    def enable_signing(
        self,
        secret: bytes,
        link_id: int,
        initial_timestamp: int,
        allow_unsigned: Callable[[mavlink2.MAVLink, int], bool] | None = None,
    ) -> None:
        s = self.signing
        s.secret_key = secret
        s.sign_outgoing = True
        s.link_id = link_id
        s.timestamp = initial_timestamp
        # pymavlink also consults this for WRONGLY signed frames (link.md pitfall 3): the
        # endpoint re-checks every frame that comes through it unverified.
        s.allow_unsigned_callback = allow_unsigned

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:
        key = self.signing.secret_key
        assert key is not None
        expected = hashlib.sha256(key + bytes(msgbuf[:-6])).digest()[:6]
        if not hmac.compare_digest(expected, bytes(msgbuf[-6:])):
            self._failure = SignatureFailure.BAD_SIGNATURE
            return False
        link_id = msgbuf[-SIGNATURE_BLOCK_BYTES]
        timestamp = int.from_bytes(bytes(msgbuf[-12:-6]), "little")
        stream = (link_id, srcSystem, srcComponent)
        if self.expected_stream is not None and stream != self.expected_stream:
            self._failure = SignatureFailure.WRONG_STREAM
            return False
        if not self.guard.is_fresh(stream, timestamp, self.signing.timestamp):
            self._failure = SignatureFailure.REPLAY
            return False
        self.guard.accept(stream, timestamp)
        # the local timestamp advances only from correctly signed frames (MAVLink spec)
        self.signing.timestamp = max(self.signing.timestamp, timestamp)
        return True

    def decode(self, msgbuf: bytearray) -> mavlink2.MAVLink_message:
        self._failure = None
        try:
            m = super().decode(msgbuf)
            # a frame the unsigned callback let through keeps the cause of its failed check
            m._signature_failure = self._failure
            return m
        except mavlink2.MAVError as error:
            if error.message != INVALID_SIGNATURE:
                raise
            # check_signature was not consulted: the frame carried no signature at all
            failure = self._failure or SignatureFailure.UNSIGNED
            raise mavlink2.MAVError(f"{INVALID_SIGNATURE}: {failure}") from None
