"""Fuzz the signed endpoint's receive path: random bytes, mutated signed frames, and frames with
valid CRCs and valid signatures around arbitrary payloads (so the fuzz reaches the handlers).

Never raises; counters only grow; a valid frame after the junk still gets through.
(link.md: fuzz inputs need valid CRCs or coverage stays shallow.) The 100k-frame figure is in
benchmarks/bench_link.py; here a few hundred examples per strategy keep it to seconds.
"""

import hashlib
import struct

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from link_fakes import KEY, Clock, now_ts
from pymavlink.dialects.v20 import common as mavlink2

from spibot.core.messages import StartMission, TargetPose
from spibot.link import codec
from spibot.link.endpoint import LinkEndpoint
from spibot.link.signing import LINK_IDS

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
MSG_IDS = sorted(mavlink2.mavlink_map)
SOURCES = [(1, 191), (2, 25), (51, 68), (0, 0)]


class Port:
    def __init__(self):
        self.inbox = bytearray()
        self.sent = bytearray()

    def write(self, data):
        self.sent += data

    def read(self):
        out = bytes(self.inbox)
        self.inbox.clear()
        return out


class Signer:
    """The genuine drone's signing: valid frames with increasing timestamps."""

    def __init__(self) -> None:
        self.mav = mavlink2.MAVLink(None, codec.DRONE.sysid, codec.DRONE.compid)
        self.mav.signing.secret_key = KEY
        self.mav.signing.sign_outgoing = True
        self.mav.signing.link_id = LINK_IDS["drone"]
        self.mav.signing.timestamp = now_ts()

    def frame(self, m: mavlink2.MAVLink_message) -> bytes:
        data = m.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return data


def valid_messages() -> list[mavlink2.MAVLink_message]:
    return [
        codec.heartbeat(codec.DRONE),
        codec.to_mavlink(StartMission(1, mission_id=3), codec.ROBOT, 3, 0),
        codec.to_mavlink(TargetPose(1.0, 0.5, 0.1, 0.2), codec.ROBOT),
        codec.status_text("hello"),
    ]


VALID = [Signer().frame(m) for m in valid_messages()]
POSE = 2


def crc_frame(
    msg_id: int, payload: bytes, sysid: int, compid: int, signed: bool, ts: int, link_id: int
) -> bytes:
    """A MAVLink 2 frame with arbitrary payload, a correct CRC and, if signed, a valid signature."""
    flags = 0x01 if signed else 0
    header = struct.pack(
        "<BBBBBBBHB", 0xFD, len(payload), flags, 0, 0, sysid, compid, msg_id & 0xFFFF, msg_id >> 16
    )
    crc = mavlink2.x25crc(header[1:] + payload)
    crc.accumulate(bytes([mavlink2.mavlink_map[msg_id].crc_extra]))
    frame = header + payload + struct.pack("<H", crc.crc)
    if signed:
        frame += bytes([link_id]) + ts.to_bytes(6, "little")
        frame += hashlib.sha256(KEY + frame).digest()[:6]
    return frame


def fresh():
    port = Port()
    return port, LinkEndpoint(port, "robot", key=KEY, clock=Clock())


def feed_and_check(chunks: list[bytes]) -> None:
    port, ep = fresh()
    before = dict(ep.counters)
    t = 0.0
    for chunk in chunks:
        port.inbox += chunk
        ep.poll(t)
        ep.tick(t)
        t += 0.02
    after = ep.counters
    assert all(after[k] >= before[k] for k in before)
    assert ep.counters["parser_resets"] == 0
    # the parser recovers: after enough padding junk is flushed, a valid frame is delivered
    signer = Signer()
    signer.mav.signing.timestamp = ep.signing_timestamp + 10**9  # newer than any fuzz frame
    port.inbox += b"\x00" * 300 + signer.frame(valid_messages()[POSE])
    t += 0.02
    got = ep.poll(t)
    port.inbox += signer.frame(valid_messages()[POSE])
    got += ep.poll(t + 0.02)
    assert any(isinstance(m, TargetPose) for m in got)


@SETTINGS
@given(st.lists(st.binary(min_size=0, max_size=300), max_size=8))
def test_random_bytes_never_raise(chunks):
    feed_and_check(chunks)


@SETTINGS
@given(
    st.lists(
        st.tuples(
            st.sampled_from(range(len(VALID))),
            st.lists(st.tuples(st.integers(0, 200), st.integers(0, 255)), max_size=4),
            st.integers(0, 120),
        ),
        min_size=1,
        max_size=6,
    )
)
def test_mutated_signed_frames_never_raise(spec):
    chunks = []
    for index, flips, cut in spec:
        frame = bytearray(VALID[index])
        for pos, value in flips:
            frame[pos % len(frame)] = value
        chunks.append(bytes(frame[: max(1, len(frame) - cut % len(frame))]))
    feed_and_check(chunks)


@SETTINGS
@given(
    st.lists(
        st.tuples(
            st.sampled_from(MSG_IDS),
            st.binary(min_size=0, max_size=255),
            st.sampled_from(SOURCES),
            st.booleans(),
            st.integers(-(10**8), 10**8),
            st.sampled_from([1, 2, 2, 2, 7]),
        ),
        min_size=1,
        max_size=6,
    )
)
def test_valid_crc_and_signature_arbitrary_payloads_never_raise(frames):
    chunks = [
        crc_frame(i, p, s, c, signed, max(0, now_ts() + dt), link)
        for i, p, (s, c), signed, dt, link in frames
    ]
    feed_and_check(chunks)


def test_counters_grow_on_junk():
    port, ep = fresh()
    bad = bytearray(VALID[1])
    bad[12] ^= 0xFF
    port.inbox += b"\x01\x02\x03" + bytes(bad) + VALID[0]
    ep.poll(0.0)
    s = ep.stats
    assert s["bytes_dropped"] >= 3 + len(bad)
    assert s["frames_bad_crc"] == 1
    assert s["heartbeats_received"] == 1


def test_signed_arbitrary_payloads_reach_the_handlers():
    """The fuzz is deep: a validly signed frame with junk is judged on its content."""
    port, ep = fresh()
    addressed_tunnel = struct.pack("<HBBB", 32769, 2, 25, 21) + bytes([0x41] * 21)
    payloads = [(385, bytes([0x41] * 40)), (76, bytes([0x41] * 40)), (385, addressed_tunnel)]
    for k, (msg_id, payload) in enumerate(payloads):
        port.inbox += crc_frame(msg_id, payload, 1, 191, True, now_ts() + k, 2)
    ep.poll(0.0)
    details = [f.detail for f in ep.drain_frames() if f.direction == "rx"]
    assert details == ["not_addressed", "not_addressed", "bad_content"]
