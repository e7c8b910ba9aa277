"""A simulated SiK telemetry radio pair: two RadioPort ends joined by a lossy, slow air link.

What it models (figures from ../shared/reference/link.md unless noted):
- one shared half-duplex air channel: air rate x usable fraction bytes/s for BOTH directions
  (64 kbps x 0.9 ~ 7.2 kB/s), radio packets of at most 252 B sent alternately (TDM-like
  round robin) when both sides have data; a packet occupies the air for len / rate seconds;
- a 2048-byte serial input buffer per radio: bytes written while it is full are dropped;
- MAVLink framing (SiK MAVLINK=1): packets hold whole writes (frames) where they fit;
- latency after the air time drawn from a Beta distribution scaled to the measured
  [29, 233] ms with the measured mean 132 ms; bytes are delivered in order per direction
  (a serial stream), so a packet never overtakes the previous one;
- packet loss with a continuous-time Gilbert-Elliott model (good/bad states with exponential
  sojourn times; one RF environment shared by both directions);
- random byte flips per delivered byte, and RADIO_STATUS frames injected by each radio into
  its own host's stream (1 Hz between packets, optionally mid-packet at a configurable rate,
  which corrupts the frame it lands in);
- a third transmitter (an intruder's SiK radio on the same channel): `inject(t, to, data)`
  delivers raw bytes into one side's receive stream at t + their air time. Injected bytes
  are NOT subject to the loss, latency or corruption models and do not take air from the
  genuine traffic: the attacker gets the best case (a worst case for us), no random draw is
  consumed (a mission with an intruder file keeps the same genuine-link randomness), and
  collisions/jamming, which no cryptography prevents, stay out of scope.

No wall clock: the caller advances simulated time with advance(t). Writes are stamped with
the channel's current time (the last advance), so call advance(t) before the endpoints act
at time t. Same seed and same calls give the same deliveries.
"""

from __future__ import annotations

import heapq
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import Field, model_validator
from pymavlink.dialects.v20 import common as mavlink2

from spibot.config import ParamsModel
from spibot.link.addresses import SIK_COMPID, SIK_SYSID

DRONE_TO_ROBOT = 0
ROBOT_TO_DRONE = 1
TOWARDS = {"robot": DRONE_TO_ROBOT, "drone": ROBOT_TO_DRONE}  # receiving side -> direction


class LinkParams(ParamsModel):
    """Simulated SiK radio link (defaults: normal use, link.md figures)."""

    air_rate_bps: float = Field(64000.0, gt=0, description="SiK default air rate 64 kbps (link.md)")
    usable_fraction: float = Field(
        0.9, gt=0, le=1, description="~90 % of the air rate usable without ECC (link.md)"
    )
    serial_buffer_bytes: int = Field(
        2048, ge=1, description="SiK serial buffer 2048 B; overflow drops bytes (link.md)"
    )
    max_packet_bytes: int = Field(252, ge=1, description="SiK max radio packet 252 B (link.md)")
    mavlink_framing: bool = Field(
        True, description="SiK MAVLINK=1 aligns radio packets to MAVLink frames (link.md)"
    )
    latency_min_s: float = Field(0.029, ge=0, description="measured min latency 29 ms (link.md)")
    latency_max_s: float = Field(0.233, description="measured max latency 233 ms (link.md)")
    latency_mean_s: float = Field(0.132, description="measured mean latency 132 ms (link.md)")
    latency_concentration: float = Field(
        4.0,
        gt=0,
        description="Beta a+b (assumption: only min/mean/max were measured; 4 gives sd ~46 ms)",
    )
    loss_good: float = Field(
        0.005, ge=0, le=1, description="packet loss in the good state (normal use 0-2 %, link.md)"
    )
    loss_bad: float = Field(
        0.37,
        ge=0,
        le=1,
        description="packet loss in a burst: mid of the reported 11-63 % (link.md)",
    )
    burst_enabled: bool = Field(True, description="Gilbert-Elliott bursts on (link.md: bursts)")
    mean_good_s: float = Field(
        50.0, gt=0, description="mean time between bursts (assumption: total loss ~1.2 %)"
    )
    mean_bad_s: float = Field(
        1.0, gt=0, description="mean burst length (assumption; 'up to ~0.9 s delay' under load)"
    )
    byte_flip_rate: float = Field(
        1e-4, ge=0, le=1, description="per-byte corruption (assumption: ~0.6 % of 60-B frames)"
    )
    outages: list[tuple[float, float]] = Field(
        default_factory=list,
        description="radio silent (RF outage: every packet lost both ways) over [start_s, "
        "start_s + duration_s); for link-loss tests and fault runs",
    )
    radio_status_rate_hz: float = Field(
        1.0, ge=0, description="RADIO_STATUS injected by each radio (SiK MAVLINK=1, ~1 Hz)"
    )
    radio_status_midframe_rate: float = Field(
        0.0,
        ge=0,
        le=1,
        description="fraction of packets with a RADIO_STATUS injected mid-frame (0 normal; "
        "2.9-6.8 % in one report, link.md)",
    )

    @model_validator(mode="after")
    def _latency_order(self) -> LinkParams:
        if not self.latency_min_s < self.latency_mean_s < self.latency_max_s:
            raise ValueError("need latency_min_s < latency_mean_s < latency_max_s")
        for start, duration in self.outages:
            if start < 0 or duration <= 0:
                raise ValueError(f"outage ({start}, {duration}): need start_s >= 0, duration_s > 0")
        return self

    @property
    def air_bytes_per_s(self) -> float:
        return self.air_rate_bps / 8.0 * self.usable_fraction


@dataclass
class _Chunk:
    t_written: float
    data: bytearray


@dataclass
class _Direction:
    queue: deque[_Chunk] = field(default_factory=deque)
    queued_bytes: int = 0
    in_flight: list[tuple[float, int, bytes]] = field(default_factory=list)  # heap
    last_delivery: float = 0.0
    rx: bytearray = field(default_factory=bytearray)
    stats: dict[str, int] = field(
        default_factory=lambda: {
            "bytes_written": 0,
            "bytes_overflow_dropped": 0,
            "packets_sent": 0,
            "packets_lost": 0,
            "bytes_lost": 0,
            "bytes_flipped": 0,
            "radio_status_injected": 0,
            "radio_status_midframe": 0,
            "bytes_delivered": 0,
            "bytes_injected": 0,
        }
    )


class SimRadioPort:
    """One end of a SikChannel (implements spibot.devices.RadioPort)."""

    def __init__(self, channel: SikChannel, tx: int, rx: int) -> None:
        self._channel = channel
        self._tx = tx
        self._rx = rx

    def write(self, data: bytes) -> None:
        self._channel._enqueue(self._tx, data)

    def read(self) -> bytes:
        return self._channel._take(self._rx)


class SikChannel:
    """Two RadioPort ends (drone_port, robot_port) over a simulated SiK radio pair."""

    def __init__(self, params: LinkParams | None = None, seed: int | np.random.Generator = 0):
        self.params = params or LinkParams()
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        self.now = 0.0
        self._dirs = (_Direction(), _Direction())
        self._air_free_at = 0.0
        self._next_dir = DRONE_TO_ROBOT
        self._counter = 0
        self._bad = False
        self._next_switch = self._sojourn(bad=False)
        self._outages = list(self.params.outages)  # + add_outage (faults armed in flight)
        self._forced_bursts: list[tuple[float, float, float]] = []  # (start, duration, loss)
        self._next_radio_status = (
            1.0 / self.params.radio_status_rate_hz if self.params.radio_status_rate_hz > 0 else None
        )
        # The radio's own MAVLink sender for RADIO_STATUS (a real v2 frame, as SiK sends v2
        # once it has seen v2 traffic).
        self._radio_mav = mavlink2.MAVLink(None, SIK_SYSID, SIK_COMPID)
        m = (self.params.latency_mean_s - self.params.latency_min_s) / (
            self.params.latency_max_s - self.params.latency_min_s
        )
        k = self.params.latency_concentration
        self._beta = (m * k, (1.0 - m) * k)
        self.drone_port = SimRadioPort(self, DRONE_TO_ROBOT, ROBOT_TO_DRONE)
        self.robot_port = SimRadioPort(self, ROBOT_TO_DRONE, DRONE_TO_ROBOT)

    # --- RadioPort plumbing ----------------------------------------------------------------
    def _enqueue(self, direction: int, data: bytes) -> None:
        d = self._dirs[direction]
        d.stats["bytes_written"] += len(data)
        room = self.params.serial_buffer_bytes - d.queued_bytes
        accepted = data[: max(room, 0)]
        d.stats["bytes_overflow_dropped"] += len(data) - len(accepted)
        if accepted:
            d.queue.append(_Chunk(self.now, bytearray(accepted)))
            d.queued_bytes += len(accepted)

    def _take(self, direction: int) -> bytes:
        d = self._dirs[direction]
        out = bytes(d.rx)
        d.rx.clear()
        return out

    def inject(self, t: float, to: Literal["robot", "drone"], data: bytes) -> float:
        """Bytes from a third transmitter, into `to`'s receive stream; returns the arrival time.

        They arrive at t + len(data) / air rate (whole, uncorrupted, never lost; see the
        module docstring), between the genuine packets, once advance() reaches that time.
        """
        if to not in TOWARDS:
            raise ValueError(f"inject: 'to' must be 'robot' or 'drone', not {to!r}")
        if not math.isfinite(t) or t < 0:
            raise ValueError(f"inject: t must be a finite time >= 0, not {t!r}")
        d = self._dirs[TOWARDS[to]]
        arrival = t + len(data) / self.params.air_bytes_per_s
        self._push(d, arrival, bytes(data))
        d.stats["bytes_injected"] += len(data)
        return arrival

    # --- random models -----------------------------------------------------------------------
    def _sojourn(self, bad: bool) -> float:
        mean = self.params.mean_bad_s if bad else self.params.mean_good_s
        return float(self.rng.exponential(mean))

    def _in_burst(self, t: float) -> bool:
        if not self.params.burst_enabled:
            return False
        while t >= self._next_switch:  # queries are monotonic: the air is sequential
            self._bad = not self._bad
            self._next_switch += self._sojourn(self._bad)
        return self._bad

    def _latency(self) -> float:
        p = self.params
        return p.latency_min_s + (p.latency_max_s - p.latency_min_s) * float(
            self.rng.beta(*self._beta)
        )

    def _radio_status_frame(self, direction: int) -> bytes:
        d = self._dirs[direction]
        rssi = 80 if self._bad else 180  # plausible SiK RSSI units; not used by the endpoints
        txbuf = round(100 * (1 - d.queued_bytes / self.params.serial_buffer_bytes))
        msg = mavlink2.MAVLink_radio_status_message(
            rssi, rssi - 5, max(0, min(100, txbuf)), 40, 42, d.stats["packets_lost"] % 65536, 0
        )
        frame = msg.pack(self._radio_mav)
        self._radio_mav.seq = (self._radio_mav.seq + 1) % 256
        return frame

    # --- air ---------------------------------------------------------------------------------
    def _form_packet(self, d: _Direction, start: float) -> bytearray:
        limit = self.params.max_packet_bytes
        packet = bytearray()
        while d.queue and d.queue[0].t_written <= start and len(packet) < limit:
            chunk = d.queue[0]
            room = limit - len(packet)
            if len(chunk.data) <= room:
                packet += chunk.data
                d.queue.popleft()
            elif packet and self.params.mavlink_framing:
                break  # the next frame goes whole into the next packet
            else:
                packet += chunk.data[:room]
                del chunk.data[:room]
        d.queued_bytes -= len(packet)
        return packet

    def _corrupt(self, packet: bytearray, d: _Direction, direction: int) -> bytes:
        flips = int(self.rng.binomial(len(packet), self.params.byte_flip_rate))
        for pos in self.rng.integers(0, len(packet), size=flips):
            packet[pos] ^= int(self.rng.integers(1, 256))
        d.stats["bytes_flipped"] += flips
        if self.rng.random() < self.params.radio_status_midframe_rate:
            pos = int(self.rng.integers(1, len(packet))) if len(packet) > 1 else 0
            packet[pos:pos] = self._radio_status_frame(direction)
            d.stats["radio_status_midframe"] += 1
        return bytes(packet)

    def _push(self, d: _Direction, t: float, data: bytes) -> None:
        self._counter += 1
        heapq.heappush(d.in_flight, (t, self._counter, data))

    def _ready_direction(self, t: float) -> tuple[int, float] | None:
        """The direction that gets the air next and when, if that is before t."""
        candidates = []
        for i in (self._next_dir, 1 - self._next_dir):
            d = self._dirs[i]
            if d.queue:
                candidates.append((max(self._air_free_at, d.queue[0].t_written), i))
        if not candidates:
            return None
        start, i = min(candidates, key=lambda c: c[0])  # ties keep round-robin order
        return (i, start) if start <= t else None

    def _in_outage(self, t: float) -> bool:
        return any(start <= t < start + duration for start, duration in self._outages)

    def add_outage(self, start_s: float, duration_s: float) -> None:
        """An RF outage over [start_s, start_s + duration_s) (a fault armed during a mission)."""
        self._outages.append((float(start_s), float(duration_s)))

    def add_burst(self, start_s: float, duration_s: float, loss: float) -> None:
        """A forced loss burst: packets lost with probability `loss` over the window (the
        same draws as without it, so the rest of the run keeps its random stream)."""
        self._forced_bursts.append((float(start_s), float(duration_s), float(loss)))

    def _forced_loss(self, t: float, loss: float) -> float:
        for start, duration, forced in self._forced_bursts:
            if start <= t < start + duration:
                loss = max(loss, forced)
        return loss

    def advance(self, t: float) -> None:
        """Run the radio up to simulated time t (seconds, non-decreasing)."""
        if t < self.now:
            raise ValueError(f"time went backwards: {t} < {self.now}")
        rate = self.params.air_bytes_per_s
        while (ready := self._ready_direction(t)) is not None:
            i, start = ready
            d = self._dirs[i]
            packet = self._form_packet(d, start)
            end = start + len(packet) / rate
            self._air_free_at = end
            self._next_dir = 1 - i
            d.stats["packets_sent"] += 1
            loss = self.params.loss_bad if self._in_burst(start) else self.params.loss_good
            if self._forced_bursts:
                loss = self._forced_loss(start, loss)
            # The loss draw comes first, outage or not, so a run with an outage keeps the same
            # random stream as the run without it (paired comparisons).
            lost = self.rng.random() < loss
            if self._in_outage(start):
                d.stats["packets_lost_outage"] = d.stats.get("packets_lost_outage", 0) + 1
                lost = True
            if lost:
                d.stats["packets_lost"] += 1
                d.stats["bytes_lost"] += len(packet)
                continue
            data = self._corrupt(packet, d, i)
            delivery = max(end + self._latency(), d.last_delivery)
            d.last_delivery = delivery
            self._push(d, delivery, data)
        while self._next_radio_status is not None and self._next_radio_status <= t:
            for i in (DRONE_TO_ROBOT, ROBOT_TO_DRONE):
                # injected by the receiving radio into its host's stream, between packets
                d = self._dirs[i]
                at = max(self._next_radio_status, d.last_delivery)
                d.last_delivery = at
                self._push(d, at, self._radio_status_frame(i))
                d.stats["radio_status_injected"] += 1
            self._next_radio_status += 1.0 / self.params.radio_status_rate_hz
        for d in self._dirs:
            while d.in_flight and d.in_flight[0][0] <= t:
                _, _, data = heapq.heappop(d.in_flight)
                d.rx += data
                d.stats["bytes_delivered"] += len(data)
        self.now = t

    @property
    def stats(self) -> dict[str, dict[str, int]]:
        return {
            "drone_to_robot": dict(self._dirs[DRONE_TO_ROBOT].stats),
            "robot_to_drone": dict(self._dirs[ROBOT_TO_DRONE].stats),
        }
