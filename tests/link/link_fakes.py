"""Test helpers for the link: an in-memory radio, a settable clock, and an attacker's pymavlink.

The attacker has a second SiK radio on the channel and plain pymavlink: `Forger` packs frames
the way such a person would (any sysid/compid, MAVLink 1 or 2, signed with a key of their
choice and any timestamp, or unsigned).
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

from spibot.link import codec
from spibot.link.endpoint import EndpointParams, LinkEndpoint
from spibot.link.keys import LinkKey
from spibot.link.signing import LINK_IDS, SIM_EPOCH_UNIX_S, signing_timestamp

KEY = bytes(range(1, 33))
EPOCH = SIM_EPOCH_UNIX_S


class PipePort:
    """In-memory RadioPort; `drop(data) -> bool` filters what this end writes."""

    def __init__(self) -> None:
        self.inbox = bytearray()
        self.peer: PipePort | None = None
        self.drop = None
        self.sent: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.sent.append(bytes(data))
        if self.drop is None or not self.drop(data):
            self.peer.inbox += data

    def read(self) -> bytes:
        out = bytes(self.inbox)
        self.inbox.clear()
        return out


def pipe() -> tuple[PipePort, PipePort]:
    a, b = PipePort(), PipePort()
    a.peer, b.peer = b, a
    return a, b


class Clock:
    """Unix seconds, set by the test (`clock.t` is sim time; Unix = EPOCH + t)."""

    def __init__(self, t: float = 0.0, epoch: float = EPOCH) -> None:
        self.t = t
        self.epoch = epoch

    def __call__(self) -> float:
        return self.epoch + self.t


def pair(key: LinkKey | bytes | None = KEY, clock: Clock | None = None, **params):
    """(drone port, robot port, drone endpoint, robot endpoint) joined by a pipe."""
    dp, rp = pipe()
    clock = clock or Clock()
    p = EndpointParams(**params) if params else None
    kw = {"insecure": True} if key is None else {"key": key}
    drone = LinkEndpoint(dp, "drone", p, clock=clock, **kw)
    robot = LinkEndpoint(rp, "robot", p, clock=clock, **kw)
    return dp, rp, drone, robot


class Forger:
    """Plain pymavlink in an attacker's hands: any source, any key, any timestamp."""

    def __init__(self, sender: codec.Identity = codec.DRONE, key: bytes | None = None) -> None:
        self.mav = mavlink2.MAVLink(None, sender.sysid, sender.compid)
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = LINK_IDS.get(sender.role, 0)

    def frame(
        self, msg: mavlink2.MAVLink_message, timestamp: int | None = None, v1: bool = False
    ) -> bytes:
        if timestamp is not None:
            self.mav.signing.timestamp = timestamp
        data = msg.pack(self.mav, force_mavlink1=v1)
        self.mav.seq = (self.mav.seq + 1) % 256
        return data


def now_ts(t: float = 0.0) -> int:
    return signing_timestamp(EPOCH + t)


def command(msg, seq: int = 100, target: codec.Identity = codec.ROBOT):
    return codec.to_mavlink(msg, target, seq, 0)


def rx_records(endpoint: LinkEndpoint):
    return [f for f in endpoint.drain_frames() if f.direction == "rx"]
