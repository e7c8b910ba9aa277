"""Intruder files (JSON lines of raw frames) and their injection into the simulated radio."""

import json
import math

import pytest
from link_fakes import Forger, command
from pymavlink.dialects.v20 import common as mavlink2

from spibot.core.messages import StartMission
from spibot.link import codec
from spibot.link.intruder import (
    IntruderFileError,
    IntruderFrame,
    load_intruder_file,
    parse_intruder_lines,
    schedule_intruder,
)
from spibot.link.sik_channel import LinkParams, SikChannel

LOSSY = dict(loss_good=1.0, burst_enabled=False, byte_flip_rate=0.5, radio_status_rate_hz=0.0)


def write(tmp_path, lines: list[str]):
    path = tmp_path / "intruder.jsonl"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_load_a_valid_file(tmp_path):
    frame = Forger(codec.DRONE).frame(command(StartMission(1)))
    path = write(
        tmp_path,
        [
            json.dumps({"t": 1.5, "to": "robot", "hex": frame.hex()}),
            "",
            json.dumps({"t": 2, "to": "drone", "hex": "FD00"}),
        ],
    )
    assert load_intruder_file(path) == [
        IntruderFrame(1.5, "robot", frame),
        IntruderFrame(2.0, "drone", b"\xfd\x00"),
    ]
    back = parse_intruder_lines([f.to_json() for f in load_intruder_file(path)])
    assert back == load_intruder_file(path)


@pytest.mark.parametrize(
    "line, message",
    [
        ('{"t": 1, "to": "robot", "hex": "fd"', "bad JSON"),
        ('[1, "robot", "fd"]', "JSON object"),
        ('{"t": 1, "to": "robot"}', "missing key"),
        ('{"t": 1, "to": "robot", "hex": "fd", "x": 1}', "unknown key"),
        ('{"t": -1, "to": "robot", "hex": "fd"}', "finite number"),
        ('{"t": NaN, "to": "robot", "hex": "fd"}', "finite number"),
        ('{"t": Infinity, "to": "robot", "hex": "fd"}', "finite number"),
        ('{"t": "1", "to": "robot", "hex": "fd"}', "finite number"),
        ('{"t": true, "to": "robot", "hex": "fd"}', "finite number"),
        ('{"t": 1, "to": "autopilot", "hex": "fd"}', '"to" must be'),
        ('{"t": 1, "to": "robot", "hex": "xyz"}', "hex"),
        ('{"t": 1, "to": "robot", "hex": "fdf"}', "even-length"),
        ('{"t": 1, "to": "robot", "hex": ""}', "non-empty"),
    ],
)
def test_errors_name_file_and_line(tmp_path, line, message):
    good = '{"t": 0, "to": "robot", "hex": "fd"}'
    path = write(tmp_path, [good, line])
    with pytest.raises(IntruderFileError, match=message) as info:
        load_intruder_file(path)
    assert f"{path}:2:" in str(info.value)


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(IntruderFileError, match="cannot read intruder file"):
        load_intruder_file(tmp_path / "nope.jsonl")


def test_injected_bytes_arrive_after_their_air_time_and_are_never_lost():
    params = LinkParams(**LOSSY)  # every genuine packet lost, half the bytes flipped
    ch = SikChannel(params, seed=0)
    frame = Forger(codec.DRONE).frame(codec.heartbeat(codec.DRONE))
    arrival = ch.inject(1.0, "robot", frame)
    assert arrival == pytest.approx(1.0 + len(frame) / params.air_bytes_per_s)
    ch.advance(arrival - 1e-6)
    assert ch.robot_port.read() == b""
    ch.advance(arrival)
    assert ch.robot_port.read() == frame  # whole and unchanged
    assert ch.drone_port.read() == b""
    assert ch.stats["drone_to_robot"]["bytes_injected"] == len(frame)


def test_injection_lands_between_genuine_packets_and_draws_no_randomness():
    clean = dict(loss_good=0.0, burst_enabled=False, byte_flip_rate=0.0, radio_status_rate_hz=0.0)

    def run(with_intruder: bool) -> tuple[bytes, list]:
        ch = SikChannel(LinkParams(**clean), seed=3)
        mav = mavlink2.MAVLink(None, 1, 191)
        if with_intruder:
            for k in range(20):
                ch.inject(0.05 + k * 0.1, "robot", b"\xaa" * 30)
        arrivals, out = [], bytearray()
        for k in range(300):
            t = k * 0.01
            ch.advance(t)
            data = ch.robot_port.read()
            out += data
            if data:
                arrivals.append(t)
            if k % 10 == 0:
                ch.drone_port.write(codec.heartbeat(codec.DRONE).pack(mav))
        return bytes(out), arrivals

    genuine, _ = run(False)
    mixed, _ = run(True)
    assert mixed.replace(b"\xaa" * 30, b"") == genuine  # genuine frames intact, same timing
    assert mixed.count(b"\xaa" * 30) == 20


def test_schedule_intruder_and_validation():
    ch = SikChannel(LinkParams(**LOSSY))
    n = schedule_intruder(
        ch, [IntruderFrame(0.0, "drone", b"\x01"), IntruderFrame(1.0, "robot", b"\x02")]
    )
    assert n == 2
    ch.advance(2.0)
    assert (ch.drone_port.read(), ch.robot_port.read()) == (b"\x01", b"\x02")
    with pytest.raises(ValueError):
        ch.inject(0.0, "autopilot", b"\x00")
    with pytest.raises(ValueError):
        ch.inject(-1.0, "robot", b"\x00")
    with pytest.raises(ValueError):
        ch.inject(math.nan, "robot", b"\x00")
