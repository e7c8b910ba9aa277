"""A MAVLink 2 endpoint over a RadioPort: signed app messages out and in, heartbeat, commands.

Per loop iteration call poll(t) (read, parse, check, ack, dedupe) and tick(t) (heartbeat,
command retransmission, state persistence); t is the caller's loop time (s). Signing
timestamps come from a separate clock source (Unix seconds: `signing.wall_clock` on hardware,
`signing.sim_clock(...)` in simulation).

- Signing is on: a key (`spibot.link.keys`) is required unless `insecure=True` (tests of the
  unsigned behaviour only). Outgoing frames are signed on this role's link id (robot -> drone
  1, drone -> robot 2) with ts = max(ts + 1, now), starting above the persisted last one.
- Every received frame is either accepted or dropped with one reason, counted as
  `rejected_<reason>` (unsigned, bad_signature, replay, v1, other; see
  `spibot.link.screening`), and recorded with its verdict for the caller to drain.
- Commands (StartMission, AbortMission, RetryRequest, GraspConfirmed) go as COMMAND_LONG and
  are retransmitted until acked (`spibot.link.reliable`); ACCEPTED means "received and handed
  to the application", not "done". They carry mission id and attempt for the application to
  check; the endpoint does not judge them.
- Streams (TargetPose, RobotStatus) are fire-and-forget; the newest one wins at the app.
- Bounded memory whatever arrives: frame records and texts in bounded buffers, the rest
  counters.
"""

from __future__ import annotations

import logging
from typing import Literal

from pydantic import Field
from pymavlink.dialects.v20 import common as mavlink2

from spibot.config import ParamsModel
from spibot.core.messages import AbortMission, AppMessage
from spibot.devices import RadioPort
from spibot.link import codec, screening
from spibot.link.addresses import IDENTITIES, RADIO_STATUS_MSG_ID, peer_of
from spibot.link.frames import REJECTION_REASONS, FrameLog, FrameRecord, Reason, TextLog
from spibot.link.keys import LinkKey
from spibot.link.reliable import AckOutcome, CommandDeduper, CommandSender
from spibot.link.replay import ReplayGuard
from spibot.link.signing import (
    LINK_IDS,
    Clock,
    HardenedMAVLink,
    signing_timestamp,
    wall_clock,
)

__all__ = ["COUNTERS", "EndpointParams", "FrameRecord", "LinkEndpoint"]

log = logging.getLogger(__name__)


class EndpointParams(ParamsModel):
    """Timing and limits of a LinkEndpoint."""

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
    text_log_max: int = Field(
        256, ge=0, description="received STATUSTEXT events kept for drain_texts (ring buffer)"
    )
    signing_persist_period_s: float = Field(
        10.0,
        gt=0,
        le=60.0,
        description="signing state saved at least this often (MAVLink spec: once a minute)",
    )


COUNTERS = (
    "frames_ok",
    "frames_sent",
    "frames_accepted",
    "bytes_received",
    "bytes_dropped",
    *(f"rejected_{reason}" for reason in REJECTION_REASONS),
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
    "texts_received",
    "heartbeats_received",
    "link_losses",
    "commands_sent",
    "commands_retransmitted",
    "commands_acked",
    "commands_rejected",
    "commands_failed",
    "commands_received",
    "commands_duplicate",
    "parser_resets",
    "frame_log_overflow",
    "text_log_overflow",
    "state_saves",
    "state_save_errors",
)


class _PortWriter:
    """File-like adapter: pymavlink writes one whole frame per call."""

    def __init__(self, port: RadioPort) -> None:
        self.port = port
        self.last: bytes = b""

    def write(self, data: bytes) -> None:
        self.last = bytes(data)
        self.port.write(self.last)


def _as_key(key: LinkKey | bytes | None, insecure: bool) -> LinkKey | None:
    if insecure:
        if key is not None:
            raise ValueError("pass either a signing key or insecure=True, not both")
        return None
    if key is None:
        raise ValueError(
            "a signing key is required (spibot.link.keys.load_key(FILE) on hardware, "
            "ephemeral_key() for a run without a key file); insecure=True only in tests"
        )
    return key if isinstance(key, LinkKey) else LinkKey(key)


class LinkEndpoint:
    """One end of the drone <-> robot link (role "drone" or "robot")."""

    def __init__(
        self,
        port: RadioPort,
        role: Literal["drone", "robot"],
        params: EndpointParams | None = None,
        *,
        key: LinkKey | bytes | None = None,
        insecure: bool = False,
        clock: Clock = wall_clock,
    ) -> None:
        if role not in IDENTITIES:
            raise ValueError(f"role must be 'drone' or 'robot', not {role!r}")
        self.params = params or EndpointParams()
        self.me = IDENTITIES[role]
        self.peer = peer_of(role)
        self.key = _as_key(key, insecure)
        self.link_id = LINK_IDS[role]
        self._clock = clock
        self._port = port
        self._writer = _PortWriter(port)
        self._mav = self._new_parser()
        if self.key is not None:
            state = self.key.state
            start = max(self._now_ts(), state.tx.get(self.link_id, -1) + 1, state.local_timestamp)
            self._mav.enable_signing(self.key.secret, self.link_id, start, _radio_status_only)
        self.counters: dict[str, int] = dict.fromkeys(COUNTERS, 0)
        self._commands = CommandSender(
            self.params.command_retry_interval_s, self.params.command_max_retransmits
        )
        self._dedupe = CommandDeduper(self.params.dedupe_window)
        self._frames = FrameLog(self.params.frame_log_max)
        self._texts = TextLog(self.params.text_log_max)
        self._next_heartbeat_t: float | None = None
        self.last_peer_heartbeat_t: float | None = None
        self._t_first: float | None = None
        self._was_alive = False
        self._last_persist_t: float | None = None
        self._persist_now = False

    @property
    def signing(self) -> bool:
        return self.key is not None

    def _new_parser(self) -> HardenedMAVLink:
        guard = ReplayGuard(self.key.state) if self.key is not None else None
        expected = (LINK_IDS[self.peer.role], self.peer.sysid, self.peer.compid)
        return HardenedMAVLink(self._writer, self.me.sysid, self.me.compid, guard, expected)

    # --- signing clock and state --------------------------------------------------------------
    def _now_ts(self) -> int:
        return signing_timestamp(self._clock())

    def _sync_signing_clock(self) -> None:
        if self.signing:
            # ts = max(ts + 1, now): pymavlink adds +1 per packet (link.md pitfall 4)
            self._mav.signing.timestamp = max(self._mav.signing.timestamp, self._now_ts())

    @property
    def signing_timestamp(self) -> int:
        """The timestamp the next signed frame will carry (10 us units since 2015)."""
        return self._mav.signing.timestamp

    def _persist(self, t: float | None, force: bool = False) -> None:
        """Save the signing state when due (at least every persist period) or when forced."""
        if self.key is None or self.key.state.path is None or not self.key.state.dirty:
            return
        last = self._last_persist_t
        period = self.params.signing_persist_period_s
        if not force and last is not None and t is not None and t - last < period:
            return
        try:
            self.key.state.save()
            self.counters["state_saves"] += 1
        except OSError as error:
            # a full or read-only disk must not stop the robot; the counter shows it
            self.counters["state_save_errors"] += 1
            log.warning("cannot save signing state %s: %s", self.key.state.path, error)
        if t is not None:
            self._last_persist_t = t

    def close(self) -> None:
        """Save the signing state now (call on shutdown). The port is the caller's."""
        self._persist(None, force=True)

    # --- sending ------------------------------------------------------------------------------
    def _record(self, record: FrameRecord) -> None:
        self._frames.append(record)
        self.counters["frame_log_overflow"] = self._frames.overflow

    def _send_mav(self, m: mavlink2.MAVLink_message, t: float) -> None:
        self._sync_signing_clock()
        self._mav.send(m)
        if self.key is not None:
            self.key.state.note_sent(self.link_id, self._mav.signing.timestamp - 1)
        self.counters["frames_sent"] += 1
        me = self.me
        data = self._writer.last
        self._record(FrameRecord(t, "tx", m.get_type(), me.sysid, me.compid, data, me.role))

    def send(self, msg: AppMessage, t: float) -> int | None:
        """Send an app message now; commands return their sequence number."""
        if codec.SENDER_ROLE.get(type(msg)) != self.me.role:
            raise ValueError(f"{type(msg).__name__} is not sent by the {self.me.role}")
        if not codec.is_command(msg):
            self._send_mav(codec.to_mavlink(msg, self.peer), t)
            return None
        seq = self._commands.allocate_seq()
        m = codec.to_mavlink(msg, self.peer, seq, 0)
        self._send_mav(m, t)
        self._commands.track(msg, int(m.command), seq, t)
        self.counters["commands_sent"] += 1
        if isinstance(msg, AbortMission) and codec.abort_category(msg.reason) != msg.reason:
            # the command carries only the category: send the detail as a readable event
            self.send_text(f"abort: {msg.reason}", t, mavlink2.MAV_SEVERITY_WARNING)
        return seq

    def send_text(self, text: str, t: float, severity: int = mavlink2.MAV_SEVERITY_INFO) -> None:
        """A human-readable event as STATUSTEXT (truncated to 50 characters)."""
        self._send_mav(codec.status_text(text, severity), t)

    def tick(self, t: float) -> None:
        """Heartbeat when due; retransmit unacknowledged commands; persist signing state."""
        self._note_time(t)
        if self._next_heartbeat_t is None or t >= self._next_heartbeat_t:
            self._send_mav(codec.heartbeat(self.me), t)
            self._next_heartbeat_t = t + self.params.heartbeat_period_s
        resend, gave_up = self._commands.due(t)
        self.counters["commands_failed"] += gave_up
        for p in resend:
            self._send_mav(codec.to_mavlink(p.msg, self.peer, p.seq, p.confirmation), t)
            self.counters["commands_retransmitted"] += 1
        self._update_link_state(t)
        self._persist(t)

    # --- receiving ----------------------------------------------------------------------------
    def poll(self, t: float) -> list[AppMessage]:
        """Read the port, parse, check, ack commands; return new app messages in arrival order."""
        self._note_time(t)
        data = self._port.read()
        out: list[AppMessage] = []
        if data:
            self.counters["bytes_received"] += len(data)
            self._sync_signing_clock()
            for m in self._parse(data):
                app = self._handle(m, t)
                if app is not None:
                    out.append(app)
            self.counters["messages_delivered"] += len(out)
        self._update_link_state(t)
        self._persist(t, force=self._persist_now)
        self._persist_now = False
        return out

    def _parse(self, data: bytes) -> list[mavlink2.MAVLink_message]:
        try:
            return self._mav.parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - a parser bug must not take the robot down
            self.counters["parser_resets"] += 1
            self.counters["bytes_dropped"] += self._mav.buf_len()
            signing, seq = self._mav.signing, self._mav.seq
            self._mav = self._new_parser()
            self._mav.signing, self._mav.seq = signing, seq
            return []

    def _verdict(
        self,
        t: float,
        m: mavlink2.MAVLink_message,
        raw: bytes,
        reason: Reason | None = None,
        detail: str | None = None,
    ) -> None:
        """Count and record one received frame: accepted if reason is None."""
        if reason is None:
            self.counters["frames_accepted"] += 1
        else:
            self.counters[f"rejected_{reason}"] += 1
            legacy = screening.LEGACY_COUNTER.get(detail or "")
            if legacy is not None:
                self.counters[legacy] += 1
        if isinstance(m, mavlink2.MAVLink_bad_data):
            sysid = compid = 0
        else:
            sysid, compid = screening.source_of(m)
        self._record(
            FrameRecord(
                t,
                "rx",
                m.get_type(),
                sysid,
                compid,
                raw,
                side=self.me.role,
                accepted=reason is None,
                reason=reason,
                detail=detail,
            )
        )

    def _handle(self, m: mavlink2.MAVLink_message, t: float) -> AppMessage | None:
        raw = bytes(m.get_msgbuf())
        if isinstance(m, mavlink2.MAVLink_bad_data):
            self.counters["bytes_dropped"] += len(raw)
            self._verdict(t, m, raw, *screening.classify_bad_data(m))
            return None
        verdict = screening.screen(m, raw, self.me, self.peer, self.signing)
        if verdict is not None:
            if verdict[0] == "v1":
                self.counters["bytes_dropped"] += len(raw)
            self._verdict(t, m, raw, *verdict)
            return None
        return self._dispatch(m, raw, t)

    def _dispatch(self, m: mavlink2.MAVLink_message, raw: bytes, t: float) -> AppMessage | None:
        """Act on a frame that passed the checks of `screening.screen`."""
        msg_id = m.get_msgId()
        if msg_id == RADIO_STATUS_MSG_ID:
            self.counters["radio_status_received"] += 1
            self._verdict(t, m, raw)
            return None
        self.counters["frames_ok"] += 1
        if msg_id == mavlink2.MAVLINK_MSG_ID_HEARTBEAT:
            self.counters["heartbeats_received"] += 1
            self.last_peer_heartbeat_t = t
            self._verdict(t, m, raw)
            return None
        if msg_id == mavlink2.MAVLINK_MSG_ID_COMMAND_ACK:
            self._handle_ack(m, t)
            self._verdict(t, m, raw)
            return None
        if msg_id == mavlink2.MAVLINK_MSG_ID_COMMAND_LONG:
            return self._handle_command(m, raw, t)
        try:
            app = codec.from_mavlink(m)
        except codec.CodecError:
            self._verdict(t, m, raw, "other", "bad_content")
            return None
        if app is None:
            if msg_id != mavlink2.MAVLINK_MSG_ID_STATUSTEXT:
                self._verdict(t, m, raw, "other", "unknown_message")
                return None
            self._texts.append(t, int(m.severity), codec.statustext_of(m))
            self.counters["texts_received"] += 1
            self.counters["text_log_overflow"] = self._texts.overflow
            self._verdict(t, m, raw)
            return None
        if codec.SENDER_ROLE[type(app)] != self.peer.role:
            self._verdict(t, m, raw, "other", "wrong_direction")
            return None
        self._verdict(t, m, raw)
        return app

    def _handle_ack(self, m: mavlink2.MAVLink_command_ack_message, t: float) -> None:
        outcome = self._commands.on_ack(m.command, m.result_param2, m.result, t)
        if outcome is AckOutcome.ACKED:
            self.counters["commands_acked"] += 1
        elif outcome is AckOutcome.REJECTED:
            self.counters["commands_rejected"] += 1

    def _handle_command(
        self, m: mavlink2.MAVLink_command_long_message, raw: bytes, t: float
    ) -> AppMessage | None:
        self.counters["commands_received"] += 1
        try:
            seq = codec.command_seq_of(m)
            app = codec.from_mavlink(m)
        except codec.CodecError:
            self._verdict(t, m, raw, "other", "bad_content")
            return None  # no valid sequence to name in an ack: let the sender time out
        if app is None:
            self._verdict(t, m, raw, "other", "unknown_command")
            self._send_mav(codec.command_ack(m, seq, mavlink2.MAV_RESULT_UNSUPPORTED), t)
            return None
        if codec.SENDER_ROLE[type(app)] != self.peer.role:
            self._verdict(t, m, raw, "other", "wrong_direction")
            self._send_mav(codec.command_ack(m, seq, mavlink2.MAV_RESULT_DENIED), t)
            return None
        # Ack every copy (the previous ack may have been lost), deliver the first only.
        self._verdict(t, m, raw)
        self._send_mav(codec.command_ack(m, seq, mavlink2.MAV_RESULT_ACCEPTED), t)
        if not self._dedupe.first_time((int(m.command), seq)):
            self.counters["commands_duplicate"] += 1
            return None
        # a command is what a replay after a crash would aim at: save its timestamp now
        self._persist_now = True
        return app

    # --- link state ---------------------------------------------------------------------------
    def _note_time(self, t: float) -> None:
        if self._t_first is None:
            self._t_first = t

    def _update_link_state(self, t: float) -> None:
        alive = self.link_alive(t)
        if self._was_alive and not alive:
            self.counters["link_losses"] += 1
        self._was_alive = alive

    def link_alive(self, t: float) -> bool:
        """A peer heartbeat arrived within link_timeout_s (5 s, ArduPilot's GCS failsafe)."""
        last = self.last_peer_heartbeat_t
        return last is not None and t - last <= self.params.link_timeout_s

    def link_lost_for(self, t: float) -> float:
        """Seconds the link has been lost at t; 0.0 while alive.

        Counted from when the last peer heartbeat timed out, or, if none ever arrived, from
        link_timeout_s after this endpoint's first poll/tick.
        """
        if self.link_alive(t):
            return 0.0
        ref = (
            self.last_peer_heartbeat_t if self.last_peer_heartbeat_t is not None else self._t_first
        )
        if ref is None:
            return 0.0
        return max(0.0, t - ref - self.params.link_timeout_s)

    # --- draining and stats -------------------------------------------------------------------
    @property
    def pending_commands(self) -> list[AppMessage]:
        return [p.msg for p in self._commands.pending.values()]

    @property
    def ack_latencies_s(self) -> list[float]:
        """Time from first send to ACCEPTED ack of the last (up to 1000) acked commands."""
        return list(self._commands.ack_latencies_s)

    def drain_failed(self) -> list[AppMessage]:
        """Commands that were rejected or never acked within the retry limit."""
        return self._commands.drain_failed()

    def drain_frames(self) -> list[FrameRecord]:
        """Raw frames sent and received since the last call, with verdicts (for the log)."""
        return self._frames.drain()

    def drain_texts(self) -> list[tuple[float, int, str]]:
        """Human-readable STATUSTEXT events received: (t, severity, text)."""
        return self._texts.drain()

    @property
    def stats(self) -> dict[str, int | float]:
        s: dict[str, int | float] = dict(self.counters)
        s["commands_pending"] = len(self._commands.pending)
        s["signing_enabled"] = int(self.signing)
        if self.signing:
            sg = self._mav.signing
            s.update(signing_goodsig=sg.goodsig_count, signing_badsig=sg.badsig_count)
        return s


def _radio_status_only(_mav: mavlink2.MAVLink, msg_id: int) -> bool:
    # pymavlink's unsigned callback sees only the id; screening re-checks source and signature
    return msg_id == RADIO_STATUS_MSG_ID
