"""Link and log figures: delivery rate, latency, command ack time over the default SiK channel
(signed, as in a mission), a fuzz of the signed receive path, and the cost of McapLog.write.
Prints figures and writes JSON (default bench_link.json).

    python benchmarks/bench_link.py [OUT.json] [FUZZ_FRAMES_PER_STRATEGY (default 100000)]

Fuzz strategies (each FUZZ_FRAMES inputs into one signed robot endpoint, 8 per poll):
- random_bytes: chunks of 0-300 random bytes;
- mutated_signed: genuine signed frames with 0-4 bytes overwritten and random truncation;
- valid_crc: any message id, any payload, correct CRC; 40 % correctly signed on the genuine
  drone stream with increasing timestamps (so the fuzz reaches the message handlers behind
  the signature check; link.md: fuzz inputs need valid CRCs), 20 % signed on any stream with
  any timestamp within +-100 s, 40 % unsigned.
Figure of merit: escaped exceptions (must be 0) and parser resets, plus the verdicts.
"""

from __future__ import annotations

import hashlib
import json
import struct
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from spibot.core.messages import (
    GraspConfirmed,
    RetryReason,
    RetryRequest,
    RobotStatus,
    StartMission,
    TargetPose,
)
from spibot.link import codec
from spibot.link.endpoint import LinkEndpoint
from spibot.link.keys import ephemeral_key
from spibot.link.signing import LINK_IDS, SIM_EPOCH_UNIX_S, signing_timestamp, sim_clock
from spibot.link.sik_channel import LinkParams, SikChannel
from spibot.logs.mcap_log import McapLog

MSG_IDS = sorted(mavlink2.mavlink_map)
SOURCES = [(1, 191), (2, 25), (51, 68), (0, 0), (1, 1)]


def run_link(params: LinkParams, seed: int, seconds: float = 120.0, dt: float = 0.01) -> dict:
    ch = SikChannel(params, seed=seed)
    key, clock = ephemeral_key(np.random.default_rng(seed)), sim_clock(lambda: ch.now)
    drone = LinkEndpoint(ch.drone_port, "drone", key=key, clock=clock)
    robot = LinkEndpoint(ch.robot_port, "robot", key=key, clock=clock)
    sent = received = 0
    latencies = []
    wall = time.perf_counter()
    steps = int(seconds / dt)
    for k in range(steps):
        t = k * dt
        ch.advance(t)
        for m in robot.poll(t):
            if isinstance(m, TargetPose):
                received += 1
                latencies.append(t - m.t_capture)
        drone.poll(t)
        if k % 5 == 0:  # 20 Hz target poses (link.md budget case)
            drone.send(TargetPose(t, 1.0, 0.1, 0.0), t)
            sent += 1
        if k % 50 == 0:
            robot.send(RobotStatus("approaching", "slack", 0.02), t)
        if k % 1000 == 0:
            drone.send(StartMission(k), t)
        drone.tick(t)
        robot.tick(t)
        robot.drain_frames(), drone.drain_frames()
    lat = np.array(latencies)
    rs = robot.stats
    return {
        "delivery_rate": received / sent,
        "latency_ms": {
            "min": 1e3 * lat.min(),
            "mean": 1e3 * lat.mean(),
            "p95": 1e3 * np.percentile(lat, 95),
            "max": 1e3 * lat.max(),
        },
        "command_ack_s_mean": float(np.mean(drone.ack_latencies_s)),
        "commands_retransmitted": drone.stats["commands_retransmitted"],
        "commands_failed": drone.stats["commands_failed"],
        "robot_bad_crc": rs["frames_bad_crc"],
        "robot_rejected": {r: rs[f"rejected_{r}"] for r in ("unsigned", "bad_signature", "replay")},
        "link_losses": rs["link_losses"] + drone.stats["link_losses"],
        "sim_speed_x_realtime": seconds / (time.perf_counter() - wall),
    }


def crc_frame(msg_id: int, payload: bytes, source: tuple[int, int], signed: bool) -> bytes:
    """Any payload with a correct CRC; `signed` sets the flag (the CRC covers it)."""
    flags = 0x01 if signed else 0
    header = struct.pack(
        "<BBBBBBBHB", 0xFD, len(payload), flags, 0, 0, *source, msg_id & 0xFFFF, msg_id >> 16
    )
    crc = mavlink2.x25crc(header[1:] + payload)
    crc.accumulate(bytes([mavlink2.mavlink_map[msg_id].crc_extra]))
    return header + payload + struct.pack("<H", crc.crc)


def sign(frame: bytes, key: bytes, link_id: int, timestamp: int) -> bytes:
    """Append a valid signature block to a frame built with the signed flag."""
    signed = frame + bytes([link_id]) + timestamp.to_bytes(6, "little")
    return signed + hashlib.sha256(key + signed).digest()[:6]


def genuine_frames(key: bytes, receiver: str = "robot") -> list[bytes]:
    """Validly signed frames of the receiver's peer (the drone for the robot and vice versa)."""
    peer, me = (codec.DRONE, codec.ROBOT) if receiver == "robot" else (codec.ROBOT, codec.DRONE)
    mav = mavlink2.MAVLink(None, peer.sysid, peer.compid)
    mav.signing.secret_key, mav.signing.sign_outgoing = key, True
    mav.signing.link_id = LINK_IDS[peer.role]
    mav.signing.timestamp = signing_timestamp(SIM_EPOCH_UNIX_S)
    if receiver == "robot":
        msgs = [
            codec.heartbeat(peer),
            codec.to_mavlink(StartMission(1, mission_id=3), me, 3, 0),
            codec.to_mavlink(TargetPose(1.0, 0.5, 0.1, 0.2), me),
            codec.status_text("hello"),
        ]
    else:
        msgs = [
            codec.heartbeat(peer),
            codec.to_mavlink(GraspConfirmed(mission_id=3, attempt=1), me, 3, 0),
            codec.to_mavlink(RetryRequest(RetryReason.UNSTABLE, 3, 1), me, 4, 0),
            codec.to_mavlink(RobotStatus("approaching", "slack", 0.05), me),
        ]
    return [m.pack(mav) for m in msgs]


class FuzzInputs:
    """One fuzz strategy's inputs, drawn from a seeded generator."""

    def __init__(
        self, strategy: str, rng: np.random.Generator, key: bytes, receiver: str = "robot"
    ) -> None:
        self.strategy, self.rng, self.key = strategy, rng, key
        peer = codec.DRONE if receiver == "robot" else codec.ROBOT
        self.peer_source, self.peer_link_id = (peer.sysid, peer.compid), LINK_IDS[peer.role]
        self.valid = genuine_frames(key, receiver)
        self.next_ts = signing_timestamp(SIM_EPOCH_UNIX_S)

    def __call__(self) -> bytes:
        rng = self.rng
        if self.strategy == "random_bytes":
            return rng.bytes(int(rng.integers(0, 301)))
        if self.strategy == "mutated_signed":
            frame = bytearray(self.valid[int(rng.integers(len(self.valid)))])
            for _ in range(int(rng.integers(0, 5))):
                frame[int(rng.integers(len(frame)))] = int(rng.integers(256))
            return bytes(frame[: max(1, len(frame) - int(rng.integers(0, 121)) % len(frame))])
        return self._valid_crc()

    def _valid_crc(self) -> bytes:
        rng = self.rng
        msg_id = MSG_IDS[int(rng.integers(len(MSG_IDS)))]
        payload = rng.bytes(int(rng.integers(0, 256)))
        draw = rng.random()
        if draw < 0.4:  # signed on the genuine peer stream: reaches the message handlers
            self.next_ts += 1
            frame = crc_frame(msg_id, payload, self.peer_source, True)
            return sign(frame, self.key, self.peer_link_id, self.next_ts)
        source = SOURCES[rng.integers(len(SOURCES))]
        if draw < 0.6:  # signed, any stream, any timestamp within +-100 s
            link_id = int(rng.choice([1, 2, 7]))
            timestamp = self.next_ts + int(rng.integers(-(10**7), 10**7))
            self.next_ts = max(self.next_ts, timestamp)  # keep the genuine stream ahead
            return sign(crc_frame(msg_id, payload, source, True), self.key, link_id, timestamp)
        return crc_frame(msg_id, payload, source, False)


def fuzz(strategy: str, n_frames: int, seed: int = 0, receiver: str = "robot") -> dict:
    """Feed n_frames fuzz inputs to one signed endpoint (robot or drone); count what escapes."""
    rng = np.random.default_rng(seed)
    key = ephemeral_key(np.random.default_rng(seed + 100))
    inputs = FuzzInputs(strategy, rng, key.secret, receiver)

    class Port:
        inbox = bytearray()

        def write(self, data: bytes) -> None: ...

        def read(self) -> bytes:
            out = bytes(self.inbox)
            self.inbox.clear()
            return out

    port = Port()
    ep = LinkEndpoint(port, receiver, key=key, clock=lambda: SIM_EPOCH_UNIX_S)
    escaped, verdicts = 0, Counter()
    wall = time.perf_counter()
    for k in range(n_frames):
        port.inbox += inputs()
        if k % 8 == 7:
            try:
                ep.poll(k * 1e-3)
            except Exception:  # noqa: BLE001 - the figure of merit: must stay 0
                escaped += 1
            verdicts.update(f.detail or "accepted" for f in ep.drain_frames() if f.dir == "rx")
    seconds = time.perf_counter() - wall
    s = ep.stats
    return {
        "frames": n_frames,
        "escaped_exceptions": escaped,
        "parser_resets": s["parser_resets"],
        "rejected": {r: s[f"rejected_{r}"] for r in ("unsigned", "bad_signature", "replay", "v1")}
        | {"other": s["rejected_other"]},
        "accepted": s["frames_accepted"],
        "verdicts": dict(verdicts.most_common()),
        "frames_per_s": n_frames / seconds,
    }


def bench_log(n: int = 20000) -> dict:
    with tempfile.TemporaryDirectory() as d:
        log = McapLog(Path(d) / "b.mcap")
        payload = {"t": 0.0, "action": "approaching", "q": [0.1] * 12, "tilt": 0.02}
        start = time.perf_counter()
        for i in range(n):
            log.write("/robot/state", i * 0.02, payload)
        per_write = (time.perf_counter() - start) / n
        log.close()
        size = (Path(d) / "b.mcap").stat().st_size
    return {"write_us": 1e6 * per_write, "bytes_per_msg": size / n}


def main(out: str = "bench_link.json", fuzz_frames: str = "100000") -> None:
    n = int(fuzz_frames)
    results = {
        "default": [run_link(LinkParams(), seed) for seed in range(3)],
        "loaded_bursts": run_link(LinkParams(mean_good_s=5.0, radio_status_midframe_rate=0.05), 0),
        "fuzz_signed": {
            f"{receiver}/{s}": fuzz(s, n, receiver=receiver)
            for receiver in ("robot", "drone")
            for s in ("random_bytes", "mutated_signed", "valid_crc")
        },
        "mcap_write": bench_log(),
    }
    print(json.dumps(results, indent=2))
    Path(out).write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main(*sys.argv[1:])
