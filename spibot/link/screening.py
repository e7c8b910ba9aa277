"""The receive checks: what each incoming frame is, and why it is dropped if it is.

A verdict is (reason, detail): reason is one of frames.REJECTION_REASONS, counted as
`rejected_<reason>`; detail names the check (e.g. "bad_crc", "not_addressed"). Order matters:
authentication first (v1, unsigned, bad signature, replay are decided by the parser in
`spibot.link.signing`), then who sent it, then to whom, then what it says (the endpoint).

- v1: any MAVLink 1 frame (no authentication; a downgrade bypasses signing; link.md pitfall 5).
- unsigned: no signature, except RADIO_STATUS from the local SiK radio (51, 68), which the
  radio injects itself and which only feeds counters.
- bad_signature: wrong hash; also a wrongly signed RADIO_STATUS let through by pymavlink's
  unsigned-callback (link.md pitfall 3).
- replay: timestamp not newer on its stream, or a new stream more than 60 s stale.
- other: bad CRC, junk bytes, unknown id, SETUP_SIGNING (never over the air), a sender that
  is not the peer, a frame signed for the other direction, target ids that are not exactly
  ours (broadcast included), then (in the endpoint) unknown message, wrong direction, bad
  content.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

from spibot.link.addresses import RADIO_STATUS_MSG_ID, SIK_SOURCE, Identity
from spibot.link.frames import Reason
from spibot.link.signing import SignatureFailure, is_signed_frame, signature_failure_of

Verdict = tuple[Reason, str]

# The counters of the first version of the endpoint, still kept (stats keys are only added).
LEGACY_COUNTER: dict[str, str | None] = {
    "mavlink1": "frames_rejected_v1",
    "unsigned": "frames_bad_signature",
    "bad_signature": "frames_bad_signature",
    "replay": "frames_bad_signature",
    "wrong_stream": "frames_foreign",
    "bad_crc": "frames_bad_crc",
    "bad_data": "frames_bad_data",
    "junk": None,
    "unknown_id": "messages_dropped_unknown",
    "unknown_message": "messages_dropped_unknown",
    "unknown_command": "messages_dropped_unknown",
    "setup_signing": None,
    "foreign_sender": "frames_foreign",
    "not_addressed": "frames_foreign",
    "wrong_direction": "messages_wrong_direction",
    "bad_content": "messages_bad_content",
}


def is_v1(raw: bytes) -> bool:
    return raw[:1] == bytes([mavlink2.PROTOCOL_MARKER_V1])


def classify_bad_data(bad: mavlink2.MAVLink_bad_data) -> Verdict:
    """Why pymavlink refused these bytes."""
    raw = bytes(bad.data)
    if is_v1(raw):
        return ("v1", "mavlink1")
    failure = signature_failure_of(bad)
    if failure is SignatureFailure.UNSIGNED:
        return ("unsigned", "unsigned")
    if failure is not None:
        return _failed_check(failure)
    reason = str(bad.reason)
    if "CRC" in reason:
        return ("other", "bad_crc")
    if reason == "Bad prefix":
        return ("other", "junk")
    return ("other", "bad_data")


def _failed_check(failure: SignatureFailure | None) -> Verdict:
    if failure is SignatureFailure.WRONG_STREAM:
        return ("other", "wrong_stream")
    if failure is SignatureFailure.REPLAY:
        return ("replay", "replay")
    return ("bad_signature", "bad_signature")


def source_of(m: mavlink2.MAVLink_message) -> tuple[int, int]:
    header = m.get_header()
    return (header.srcSystem, header.srcComponent)


def is_radio_status(m: mavlink2.MAVLink_message) -> bool:
    """RADIO_STATUS from the local SiK radio: the one frame that may come unsigned."""
    return m.get_msgId() == RADIO_STATUS_MSG_ID and source_of(m) == SIK_SOURCE


def screen(
    m: mavlink2.MAVLink_message, raw: bytes, me: Identity, peer: Identity, signing: bool
) -> Verdict | None:
    """The verdict on a parsed frame before its content is looked at; None = passes."""
    if is_v1(raw):
        return ("v1", "mavlink1")
    if isinstance(m, mavlink2.MAVLink_unknown):
        return ("other", "unknown_id")
    if signing and not getattr(m, "_signed", False):
        # Only RADIO_STATUS gets through the parser unverified (the unsigned callback).
        if is_signed_frame(raw):
            return _failed_check(getattr(m, "_signature_failure", None))
        if not is_radio_status(m):
            return ("unsigned", "unsigned")
    if m.get_msgId() == mavlink2.MAVLINK_MSG_ID_SETUP_SIGNING:
        return ("other", "setup_signing")
    if is_radio_status(m):
        return None
    if source_of(m) != peer.address:
        return ("other", "foreign_sender")
    target = getattr(m, "target_system", None)
    if target is not None and (target, getattr(m, "target_component", None)) != me.address:
        return ("other", "not_addressed")
    return None
