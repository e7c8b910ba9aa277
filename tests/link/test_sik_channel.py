"""The simulated SiK radio: loss rate, latency, bursts, bandwidth, buffer, order, determinism."""

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from spibot.link.sik_channel import LinkParams, SikChannel

CLEAN = dict(loss_good=0.0, burst_enabled=False, byte_flip_rate=0.0, radio_status_rate_hz=0.0)


def frame(mav: mavlink2.MAVLink, index: int) -> bytes:
    """A 60-ish byte LANDING_TARGET frame whose time_usec identifies it."""
    msg = mavlink2.MAVLink_landing_target_message(
        index, 0, 12, 0, 0, 1.0, 0, 0, 1.0, 2.0, 0.0, [1, 0, 0, 0], 2, 1
    )
    data = msg.pack(mav)
    mav.seq = (mav.seq + 1) % 256
    return data


def received_indices(data: bytes) -> list[int]:
    rx = mavlink2.MAVLink(None)
    rx.robust_parsing = True
    msgs = rx.parse_buffer(data) or []
    return [m.time_usec for m in msgs if m.get_type() == "LANDING_TARGET"]


def run(params: LinkParams, n: int, period: float, seed: int = 0, step: float = 0.01):
    """Send n frames drone -> robot every `period` s; return (indices, arrival times)."""
    ch = SikChannel(params, seed=seed)
    mav = mavlink2.MAVLink(None, 1, 191)
    got, arrivals = [], []
    t, k = 0.0, 0
    end = n * period + 1.0
    while t <= end:
        ch.advance(t)
        for i in received_indices(ch.robot_port.read()):
            got.append(i)
            arrivals.append(t)
        while k < n and k * period <= t + 1e-12:
            ch.drone_port.write(frame(mav, k))
            k += 1
        t = round(t + step, 9)
    return got, arrivals, ch


def test_loss_rate_matches_configuration():
    n, p = 4000, 0.02
    got, _, ch = run(LinkParams(**{**CLEAN, "loss_good": p}), n, period=0.02)
    loss = 1 - len(got) / n
    sigma = np.sqrt(p * (1 - p) / n)
    assert abs(loss - p) < 4 * sigma
    assert ch.stats["drone_to_robot"]["packets_lost"] == n - len(got)


def test_latency_within_measured_bounds_and_mean():
    params = LinkParams(**CLEAN)
    step, period = 0.002, 0.5
    got, arrivals, _ = run(params, 300, period=period, step=step)
    assert len(got) == 300
    latency = np.array(arrivals) - np.array(got) * period
    airtime = 70 / params.air_bytes_per_s
    assert latency.min() >= params.latency_min_s
    assert latency.max() <= params.latency_max_s + airtime + step
    assert latency.mean() == pytest.approx(params.latency_mean_s + airtime, abs=0.012)
    assert latency.std() > 0.02  # jitter, not a constant delay


def test_bytes_arrive_in_order():
    got, _, _ = run(LinkParams(), 2000, period=0.01, seed=3)
    assert got == sorted(got)
    assert len(got) > 1800  # default channel: ~1-5 % lost depending on bursts


def test_burst_loss_clusters_when_enabled():
    params = LinkParams(
        **{**CLEAN, "burst_enabled": True, "mean_good_s": 4.0, "mean_bad_s": 1.0, "loss_bad": 0.5}
    )
    n = 3000
    got, _, _ = run(params, n, period=0.02, seed=5)
    lost = np.ones(n, dtype=bool)
    lost[got] = False
    p_loss = lost.mean()
    p_loss_after_loss = lost[1:][lost[:-1]].mean()
    assert 0.05 < p_loss < 0.2  # ~ 0.5 * 1/5 of the time in a burst
    assert p_loss_after_loss > 2 * p_loss
    got_clean, _, _ = run(LinkParams(**CLEAN), n, period=0.02, seed=5)
    assert len(got_clean) == n


def test_same_seed_same_deliveries_other_seed_differs():
    a = run(LinkParams(), 1500, period=0.02, seed=11)
    b = run(LinkParams(), 1500, period=0.02, seed=11)
    c = run(LinkParams(), 1500, period=0.02, seed=12)
    assert (a[0], a[1]) == (b[0], b[1])
    assert (a[0], a[1]) != (c[0], c[1])


def test_serial_buffer_overflow_drops_bytes():
    ch = SikChannel(LinkParams(**CLEAN))
    ch.drone_port.write(bytes(5000))
    assert ch.stats["drone_to_robot"]["bytes_overflow_dropped"] == 5000 - 2048
    ch.advance(2.0)
    assert len(ch.robot_port.read()) == 2048


def test_air_rate_limits_throughput_and_is_shared_half_duplex():
    params = LinkParams(**CLEAN)
    ch = SikChannel(params)
    ch.drone_port.write(bytes(2000))
    ch.advance(0.2)
    # 2000 B need 0.28 s of air at 7.2 kB/s: by 0.2 s at most 0.2 s worth has arrived
    early = len(ch.robot_port.read())
    assert early <= 0.2 * params.air_bytes_per_s
    ch.advance(2000 / params.air_bytes_per_s + params.latency_max_s + 0.01)
    assert early + len(ch.robot_port.read()) == 2000
    # both directions loaded: each gets about half the air
    ch = SikChannel(params)
    ch.drone_port.write(bytes(2000))
    ch.robot_port.write(bytes(2000))
    ch.advance(2000 / params.air_bytes_per_s + params.latency_min_s)
    total = len(ch.robot_port.read()) + len(ch.drone_port.read())
    assert total <= 2000 + 2 * params.max_packet_bytes
    ch.advance(5.0)
    assert len(ch.robot_port.read()) + len(ch.drone_port.read()) + total == 4000


def test_radio_injects_real_radio_status_frames():
    ch = SikChannel(LinkParams(**{**CLEAN, "radio_status_rate_hz": 1.0}))
    ch.advance(3.5)
    rx = mavlink2.MAVLink(None)
    msgs = rx.parse_buffer(ch.robot_port.read()) or []
    assert [m.get_type() for m in msgs] == ["RADIO_STATUS"] * 3
    assert msgs[0].get_msgbuf()[0] == 0xFD
    assert (msgs[0].get_srcSystem(), msgs[0].get_srcComponent()) == (51, 68)


def test_corruption_and_midframe_injection_damage_frames():
    params = LinkParams(**{**CLEAN, "byte_flip_rate": 2e-3, "radio_status_midframe_rate": 0.05})
    got, _, ch = run(params, 2000, period=0.02, seed=2)
    s = ch.stats["drone_to_robot"]
    assert s["bytes_flipped"] > 0 and s["radio_status_midframe"] > 0
    assert 0.7 * 2000 < len(got) < 2000


def test_time_must_not_go_backwards():
    ch = SikChannel()
    ch.advance(1.0)
    with pytest.raises(ValueError):
        ch.advance(0.5)


def test_params_reject_bad_latency_order():
    with pytest.raises(ValueError):
        LinkParams(latency_min_s=0.2, latency_mean_s=0.1)
    with pytest.raises(ValueError):
        LinkParams(unknown_field=1)
