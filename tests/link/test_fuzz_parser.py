"""Fuzz the endpoint's receive path: random bytes, mutated valid frames, valid-CRC garbage.

Never raises; counters only grow; a valid frame after the junk still gets through.
(link.md: fuzz inputs need valid CRCs or coverage stays shallow.)
"""

import struct

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2

from spibot.core.messages import StartMission, TargetPose
from spibot.link import codec
from spibot.link.endpoint import LinkEndpoint

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
MSG_IDS = sorted(mavlink2.mavlink_map)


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


def valid_frames() -> list[bytes]:
    mav = mavlink2.MAVLink(None, codec.DRONE.sysid, codec.DRONE.compid)
    msgs = [
        codec.heartbeat(codec.DRONE),
        codec.to_mavlink(StartMission(1), codec.ROBOT, 3, 0),
        codec.to_mavlink(TargetPose(1.0, 0.5, 0.1, 0.2), codec.ROBOT),
        codec.status_text("hello"),
    ]
    out = []
    for m in msgs:
        out.append(m.pack(mav))
        mav.seq += 1
    return out


VALID = valid_frames()


def crc_frame(msg_id: int, payload: bytes, sysid: int, compid: int, flags: int) -> bytes:
    """A MAVLink 2 frame with arbitrary payload but a correct CRC (incl. CRC_EXTRA)."""
    header = struct.pack(
        "<BBBBBBBHB", 0xFD, len(payload), flags, 0, 0, sysid, compid, msg_id & 0xFFFF, msg_id >> 16
    )
    crc = mavlink2.x25crc(header[1:] + payload)
    crc.accumulate(bytes([mavlink2.mavlink_map[msg_id].crc_extra]))
    return header + payload + struct.pack("<H", crc.crc)


def fresh():
    port = Port()
    return port, LinkEndpoint(port, "robot")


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
    # the parser recovers: after enough padding junk is flushed, a valid frame is delivered
    port.inbox += b"\x00" * 300 + VALID[2]
    t += 0.02
    got = ep.poll(t)
    port.inbox += VALID[2]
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
def test_mutated_valid_frames_never_raise(spec):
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
            st.sampled_from([(1, 191), (2, 25), (51, 68), (0, 0)]),
            st.sampled_from([0, 0, 0, 1, 2]),
        ),
        min_size=1,
        max_size=6,
    )
)
def test_valid_crc_arbitrary_payloads_never_raise(frames):
    feed_and_check([crc_frame(i, p, s, c, f) for i, p, (s, c), f in frames])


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
