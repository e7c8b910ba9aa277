"""A MAVLink 2 endpoint over a RadioPort: app messages out and in, heartbeat, reliable commands.

Clock-free: every call takes the caller's time t (s). Per loop iteration call poll(t) (read,
parse, ack, dedupe) and tick(t) (heartbeat, command retransmission).

- Commands (StartMission, AbortMission, RetryRequest, GraspConfirmed) go as COMMAND_LONG and
  are retransmitted with `confirmation` + 1 until a COMMAND_ACK naming them (command and
  sequence number in result_param2) arrives or the retry limit is reached; the receiver acks
  every copy and delivers each (command, sequence) once. ACCEPTED means "received and handed
  to the application", not "done".
- Streams (TargetPose, RobotStatus) are fire-and-forget; the newest one wins at the app.
- Malformed input is counted and dropped, never raised: bad CRC, bad data, bad signature,
  MAVLink 1 frames (rejected: no authentication, downgrade risk), unknown ids, foreign
  senders, messages in the wrong direction, invalid content.
- Optional MAVLink 2 signing (secret key passed to the constructor, never stored in params or
  logs). The receiver verifies the hash BEFORE recording a stream timestamp (pymavlink records
  it first, so one forged future-stamped frame would block the genuine stream); only
  RADIO_STATUS (injected by the SiK radio itself) may pass unsigned; outgoing timestamps are
  max(ts + 1, now).
"""

from __future__ import annotations

import hashlib
from collections import deque
from dataclasses import dataclass
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field
from pymavlink.dialects.v20 import common as mavlink2

from spibot.core.messages import AbortMission, AppMessage
from spibot.devices import RadioPort
from spibot.link import codec

SIGNING_EPOCH_UNIX_S = 1420070400  # MAVLink signing timestamps count from 2015-01-01 UTC
SIK_SOURCE = (ord("3"), mavlink2.MAV_COMP_ID_TELEMETRY_RADIO)  # SiK's RADIO_STATUS sender


class EndpointParams(BaseModel):
    """Timing and limits of a LinkEndpoint."""

    model_config = ConfigDict(extra="forbid")

    heartbeat_period_s: float = Field(1.0, gt=0, description="HEARTBEAT at 1 Hz (link.md)")
    link_timeout_s: float = Field(
        5.0, gt=0, description="link lost after 5 missed heartbeats (link.md: 4-5; ArduPilot 5 s)"
    )
    command_retry_interval_s: float = Field(
        0.6,
        gt=0,
        description="> one round trip: 2 x 233 ms max latency + air time (link.md)",
    )
    command_max_retransmits: int = Field(
        8, ge=0, description="8 x 0.6 s ~ 5 s, the ArduPilot GCS failsafe time (link.md)"
    )
    dedupe_window: int = Field(
        256, ge=1, description="received (command, seq) keys remembered (assumption)"
    )
    frame_log_max: int = Field(
        20000, ge=0, description="raw frames kept for the caller to drain (bounded memory)"
    )
    signing_clock_offset_s: float = Field(
        1735689600.0,
        description="Unix time at t = 0 for signing timestamps (2025-01-01; on hardware pass "
        "Unix time as t and set 0)",
    )
    signing_link_id: int = Field(0, ge=0, le=255, description="MAVLink signing link id")


@dataclass(frozen=True)
class FrameRecord:
    """One raw frame sent or received (for the mission log)."""

    t: float
    direction: Literal["tx", "rx"]
    msg_type: str
    sysid: int
    compid: int
    data: bytes


@dataclass
class _Pending:
    msg: AppMessage
    command: int
    seq: int
    first_sent_t: float
    next_due_t: float
    confirmation: int = 0


class _HardenedMAVLink(mavlink2.MAVLink):
    """pymavlink parser whose signature check verifies the hash before the timestamp."""

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:
        key = self.signing.secret_key
        assert key is not None
        if hashlib.sha256(key + bytes(msgbuf[:-6])).digest()[:6] != bytes(msgbuf[-6:]):
            return False
        link_id = msgbuf[-13]
        timestamp = int.from_bytes(bytes(msgbuf[-12:-6]), "little")
        stream = (link_id, srcSystem, srcComponent)
        last = self.signing.stream_timestamps.get(stream)
        if last is not None:
            if timestamp <= last:
                return False  # replay
        elif timestamp + 60 * 100_000 < self.signing.timestamp:
            return False  # new stream more than one minute stale
        self.signing.stream_timestamps[stream] = timestamp
        self.signing.timestamp = max(self.signing.timestamp, timestamp)
        return True


class _PortWriter:
    """File-like adapter: pymavlink writes one whole frame per call."""

    def __init__(self, port: RadioPort) -> None:
        self.port = port
        self.last: bytes = b""

    def write(self, data: bytes) -> None:
        self.last = bytes(data)
        self.port.write(self.last)


COUNTERS = (
    "frames_ok",
    "frames_sent",
    "bytes_received",
    "bytes_dropped",
    "frames_bad_crc",
    "frames_bad_data",
    "frames_bad_signature",
    "frames_rejected_v1",
    "frames_foreign",
    "radio_status_received",
    "messages_dropped_unknown",
    "messages_wrong_direction",
    "messages_bad_content",
    "messages_delivered",
    "heartbeats_received",
    "commands_sent",
    "commands_retransmitted",
    "commands_acked",
    "commands_rejected",
    "commands_failed",
    "commands_received",
    "commands_duplicate",
    "parser_resets",
    "frame_log_overflow",
)


class LinkEndpoint:
    """One end of the drone <-> robot link (role "drone" or "robot")."""

    def __init__(
        self,
        port: RadioPort,
        role: Literal["drone", "robot"],
        params: EndpointParams | None = None,
        signing_key: bytes | None = None,
        initial_signing_timestamp: int = 0,
    ) -> None:
        if role not in codec.IDENTITIES:
            raise ValueError(f"role must be 'drone' or 'robot', not {role!r}")
        self.params = params or EndpointParams()
        self.me = codec.IDENTITIES[role]
        self.peer = codec.IDENTITIES["robot" if role == "drone" else "drone"]
        self._writer = _PortWriter(port)
        self._port = port
        self._mav = self._new_parser()
        self._signing = signing_key is not None
        if signing_key is not None:
            if not isinstance(signing_key, bytes) or len(signing_key) != 32:
                raise ValueError("signing_key must be 32 bytes")
            s = self._mav.signing
            s.secret_key = signing_key
            s.sign_outgoing = True
            s.link_id = self.params.signing_link_id
            s.timestamp = int(initial_signing_timestamp)
            # Only the radio's own RADIO_STATUS may pass unsigned (link.md pitfall 3).
            s.allow_unsigned_callback = lambda _mav, msg_id: msg_id == codec.RADIO_STATUS_MSG_ID
        self.counters: dict[str, int] = dict.fromkeys(COUNTERS, 0)
        self._next_seq = 0
        self._pending: dict[int, _Pending] = {}
        self._failed: list[AppMessage] = []
        self._seen: deque[tuple[int, int]] = deque()
        self._seen_set: set[tuple[int, int]] = set()
        self._next_heartbeat_t: float | None = None
        self.last_peer_heartbeat_t: float | None = None
        self.ack_latencies_s: deque[float] = deque(maxlen=1000)
        self._frames: deque[FrameRecord] = deque()
        self._texts: list[tuple[float, int, str]] = []

    def _new_parser(self) -> _HardenedMAVLink:
        mav = _HardenedMAVLink(self._writer, self.me.sysid, self.me.compid)
        mav.robust_parsing = True
        return mav

    # --- signing clock ------------------------------------------------------------------------
    def _signing_now(self, t: float) -> int:
        return max(0, int((self.params.signing_clock_offset_s + t - SIGNING_EPOCH_UNIX_S) * 1e5))

    def _sync_signing_clock(self, t: float) -> None:
        if self._signing:
            # ts = max(ts + 1, now): pymavlink adds +1 per packet (link.md pitfall 4)
            self._mav.signing.timestamp = max(self._mav.signing.timestamp, self._signing_now(t))

    @property
    def signing_timestamp(self) -> int:
        """Persist this at least once a minute; restart with max(clock, stored)."""
        return self._mav.signing.timestamp

    # --- sending ------------------------------------------------------------------------------
    def _record(
        self, t: float, direction: str, msg_type: str, sysid: int, compid: int, data: bytes
    ):
        if self.params.frame_log_max == 0:
            return
        if len(self._frames) >= self.params.frame_log_max:
            self._frames.popleft()
            self.counters["frame_log_overflow"] += 1
        self._frames.append(FrameRecord(t, direction, msg_type, sysid, compid, data))  # type: ignore[arg-type]

    def _send_mav(self, m: mavlink2.MAVLink_message, t: float) -> None:
        self._sync_signing_clock(t)
        self._mav.send(m)
        self.counters["frames_sent"] += 1
        self._record(t, "tx", m.get_type(), self.me.sysid, self.me.compid, self._writer.last)

    def send(self, msg: AppMessage, t: float) -> int | None:
        """Send an app message now; commands return their sequence number."""
        if codec.SENDER_ROLE.get(type(msg)) != self.me.role:
            raise ValueError(f"{type(msg).__name__} is not sent by the {self.me.role}")
        if not codec.is_command(msg):
            self._send_mav(codec.to_mavlink(msg, self.peer), t)
            return None
        seq = self._next_seq
        self._next_seq = (self._next_seq + 1) % codec.MAX_EXACT_FLOAT_INT
        m = codec.to_mavlink(msg, self.peer, seq, 0)
        self._send_mav(m, t)
        self._pending[seq] = _Pending(
            msg, int(m.command), seq, t, t + self.params.command_retry_interval_s
        )
        self.counters["commands_sent"] += 1
        if isinstance(msg, AbortMission) and codec.abort_category(msg.reason) != msg.reason:
            # the command carries only the category: send the detail as a readable event
            self.send_text(f"abort: {msg.reason}", t, mavlink2.MAV_SEVERITY_WARNING)
        return seq

    def send_text(self, text: str, t: float, severity: int = mavlink2.MAV_SEVERITY_INFO) -> None:
        """A human-readable event as STATUSTEXT (truncated to 50 characters)."""
        self._send_mav(codec.status_text(text, severity), t)

    def tick(self, t: float) -> None:
        """Heartbeat when due; retransmit unacknowledged commands; give up after the limit."""
        if self._next_heartbeat_t is None or t >= self._next_heartbeat_t:
            self._send_mav(codec.heartbeat(self.me), t)
            self._next_heartbeat_t = t + self.params.heartbeat_period_s
        for seq, p in list(self._pending.items()):
            if t < p.next_due_t:
                continue
            if p.confirmation >= self.params.command_max_retransmits:
                del self._pending[seq]
                self._failed.append(p.msg)
                self.counters["commands_failed"] += 1
                continue
            p.confirmation += 1
            p.next_due_t = t + self.params.command_retry_interval_s
            self._send_mav(codec.to_mavlink(p.msg, self.peer, seq, p.confirmation), t)
            self.counters["commands_retransmitted"] += 1

    # --- receiving ----------------------------------------------------------------------------
    def poll(self, t: float) -> list[AppMessage]:
        """Read the port, parse, ack commands; return new app messages in arrival order."""
        data = self._port.read()
        if not data:
            return []
        self.counters["bytes_received"] += len(data)
        self._sync_signing_clock(t)
        try:
            msgs = self._mav.parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - a parser bug must not take the robot down
            self.counters["parser_resets"] += 1
            self.counters["bytes_dropped"] += self._mav.buf_len()
            self._mav = self._new_parser_keep_signing()
            return []
        out: list[AppMessage] = []
        for m in msgs:
            app = self._handle(m, t)
            if app is not None:
                out.append(app)
        self.counters["messages_delivered"] += len(out)
        return out

    def _new_parser_keep_signing(self) -> _HardenedMAVLink:
        signing = self._mav.signing
        seq = self._mav.seq
        mav = self._new_parser()
        mav.signing = signing
        mav.seq = seq
        return mav

    def _count_bad(self, m: mavlink2.MAVLink_bad_data, t: float) -> None:
        reason = str(m.reason)
        self.counters["bytes_dropped"] += len(m.data)
        if "CRC" in reason:
            self.counters["frames_bad_crc"] += 1
        elif "signature" in reason:
            self.counters["frames_bad_signature"] += 1
        elif reason != "Bad prefix":
            self.counters["frames_bad_data"] += 1
        self._record(t, "rx", "BAD_DATA", 0, 0, bytes(m.data))

    def _handle(self, m: mavlink2.MAVLink_message, t: float) -> AppMessage | None:
        if isinstance(m, mavlink2.MAVLink_bad_data):
            self._count_bad(m, t)
            return None
        raw = bytes(m.get_msgbuf())
        if raw[:1] == bytes([mavlink2.PROTOCOL_MARKER_V1]):
            self.counters["frames_rejected_v1"] += 1
            self.counters["bytes_dropped"] += len(raw)
            return None
        if isinstance(m, mavlink2.MAVLink_unknown):
            self.counters["messages_dropped_unknown"] += 1
            return None
        header = m.get_header()
        source = (header.srcSystem, header.srcComponent)
        self._record(t, "rx", m.get_type(), source[0], source[1], raw)
        if source == SIK_SOURCE and m.get_msgId() == codec.RADIO_STATUS_MSG_ID:
            self.counters["radio_status_received"] += 1
            return None
        if source != (self.peer.sysid, self.peer.compid):
            self.counters["frames_foreign"] += 1
            return None
        self.counters["frames_ok"] += 1
        msg_id = m.get_msgId()
        if msg_id == mavlink2.MAVLINK_MSG_ID_HEARTBEAT:
            self.counters["heartbeats_received"] += 1
            self.last_peer_heartbeat_t = t
            return None
        if msg_id == mavlink2.MAVLINK_MSG_ID_COMMAND_ACK:
            self._handle_ack(m, t)
            return None
        if msg_id == mavlink2.MAVLINK_MSG_ID_COMMAND_LONG:
            return self._handle_command(m, t)
        try:
            app = codec.from_mavlink(m)
        except codec.CodecError:
            self.counters["messages_bad_content"] += 1
            return None
        if app is None:
            if msg_id == mavlink2.MAVLINK_MSG_ID_STATUSTEXT:
                text = m.text if isinstance(m.text, str) else m.text.decode("ascii", "replace")
                self._texts.append((t, int(m.severity), text))
            return None
        if codec.SENDER_ROLE[type(app)] != self.peer.role:
            self.counters["messages_wrong_direction"] += 1
            return None
        return app

    def _handle_ack(self, m: mavlink2.MAVLink_command_ack_message, t: float) -> None:
        if (m.target_system, m.target_component) not in ((self.me.sysid, self.me.compid), (0, 0)):
            self.counters["frames_foreign"] += 1
            return
        p = self._pending.get(m.result_param2)
        if p is None or p.command != m.command:
            return  # ack for a command already settled (a duplicate ack): nothing to do
        if m.result == mavlink2.MAV_RESULT_IN_PROGRESS:
            p.next_due_t = t + self.params.command_retry_interval_s
            return
        del self._pending[p.seq]
        if m.result == mavlink2.MAV_RESULT_ACCEPTED:
            self.counters["commands_acked"] += 1
            self.ack_latencies_s.append(t - p.first_sent_t)
        else:
            self.counters["commands_rejected"] += 1
            self._failed.append(p.msg)

    def _handle_command(
        self, m: mavlink2.MAVLink_command_long_message, t: float
    ) -> AppMessage | None:
        if m.target_system not in (0, self.me.sysid) or m.target_component not in (
            0,
            self.me.compid,
        ):
            self.counters["frames_foreign"] += 1
            return None
        self.counters["commands_received"] += 1
        try:
            seq = codec.command_seq_of(m)
            app = codec.from_mavlink(m)
        except codec.CodecError:
            self.counters["messages_bad_content"] += 1
            return None  # no valid sequence to name in an ack: let the sender time out
        if app is None:
            self.counters["messages_dropped_unknown"] += 1
            self._send_mav(codec.command_ack(m, seq, mavlink2.MAV_RESULT_UNSUPPORTED), t)
            return None
        if codec.SENDER_ROLE[type(app)] != self.peer.role:
            self.counters["messages_wrong_direction"] += 1
            self._send_mav(codec.command_ack(m, seq, mavlink2.MAV_RESULT_DENIED), t)
            return None
        # Ack every copy (the previous ack may have been lost), deliver the first only.
        self._send_mav(codec.command_ack(m, seq, mavlink2.MAV_RESULT_ACCEPTED), t)
        key = (int(m.command), seq)
        if key in self._seen_set:
            self.counters["commands_duplicate"] += 1
            return None
        self._seen.append(key)
        self._seen_set.add(key)
        if len(self._seen) > self.params.dedupe_window:
            self._seen_set.discard(self._seen.popleft())
        return app

    # --- state --------------------------------------------------------------------------------
    def link_alive(self, t: float) -> bool:
        """A peer heartbeat arrived within link_timeout_s."""
        last = self.last_peer_heartbeat_t
        return last is not None and t - last <= self.params.link_timeout_s

    @property
    def pending_commands(self) -> list[AppMessage]:
        return [p.msg for p in self._pending.values()]

    def drain_failed(self) -> list[AppMessage]:
        """Commands that were rejected or never acked within the retry limit."""
        out, self._failed = self._failed, []
        return out

    def drain_frames(self) -> list[FrameRecord]:
        """Raw frames sent and received since the last call (for the mission log)."""
        out = list(self._frames)
        self._frames.clear()
        return out

    def drain_texts(self) -> list[tuple[float, int, str]]:
        """Human-readable STATUSTEXT events received: (t, severity, text)."""
        out, self._texts = self._texts, []
        return out

    @property
    def stats(self) -> dict[str, int | float]:
        s: dict[str, int | float] = dict(self.counters)
        s["commands_pending"] = len(self._pending)
        if self._signing:
            sg = self._mav.signing
            s.update(signing_goodsig=sg.goodsig_count, signing_badsig=sg.badsig_count)
        return s
