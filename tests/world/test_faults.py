"""Sensor fault injection: each kind does what it says, seeded and time-windowed."""

import numpy as np
import pytest
from pydantic import ValidationError

from spibot.world.faults import DROPPED, FaultInjector, FaultSpec, SensorFaults


def run(spec, values=None, seed=0, dt=0.01, n=1000, garbage=None):
    inj = FaultInjector(spec, np.random.default_rng(seed), garbage)
    values = values if values is not None else [float(k) for k in range(n)]
    return [inj.apply(k * dt, v) for k, v in enumerate(values)]


def test_ok_passes_everything():
    assert run(FaultSpec()) == [float(k) for k in range(1000)]
    assert run(None, n=10) == [float(k) for k in range(10)]


def test_dead_drops_from_start_until_end():
    out = run(FaultSpec(kind="dead", start_s=2.0, end_s=5.0))
    assert out[:200] == [float(k) for k in range(200)]
    assert all(v is DROPPED for v in out[200:500])
    assert out[500:] == [float(k) for k in range(500, 1000)]


def test_stuck_repeats_the_last_value_before_onset():
    out = run(FaultSpec(kind="stuck", start_s=1.0))
    assert out[99] == 99.0
    assert set(out[100:]) == {99.0}
    assert set(run(FaultSpec(kind="stuck"), n=50)) == {0.0}  # stuck from power-up


def test_stuck_repeats_none_too():
    values = [1.0, None, 2.0, 3.0]
    out = [FaultInjector(FaultSpec(kind="stuck", start_s=0.015), np.random.default_rng(0))]
    inj = out[0]
    got = [inj.apply(k * 0.01, v) for k, v in enumerate(values)]
    assert got == [1.0, None, None, None]


def test_garbage_replaces_values_with_generated_ones():
    out = run(FaultSpec(kind="garbage", start_s=5.0), garbage=lambda g: float(g.uniform(-1e3, 1e3)))
    assert out[:500] == [float(k) for k in range(500)]
    bad = np.array(out[500:])
    assert bad.std() > 300 and len(set(bad)) == len(bad)
    with pytest.raises(ValueError):
        FaultInjector(FaultSpec(kind="garbage"), np.random.default_rng(0))


@pytest.mark.parametrize(("p", "burst"), [(0.1, 1.0), (0.3, 3.0), (0.5, 8.0)])
def test_intermittent_drop_fraction_and_bursts(p, burst):
    out = run(FaultSpec(kind="intermittent", drop_probability=p, mean_burst_len=burst), n=40000)
    dropped = np.array([v is DROPPED for v in out])
    assert dropped.mean() == pytest.approx(p, abs=0.03)
    # Mean run length of consecutive drops.
    edges = np.flatnonzero(np.diff(np.r_[0, dropped.astype(int), 0]))
    runs = edges[1::2] - edges[::2]
    assert runs.mean() == pytest.approx(burst, rel=0.2)
    kept = [v for v in out if v is not DROPPED]
    assert kept == sorted(kept)  # what survives is untouched


def test_delayed_delivers_old_values():
    out = run(FaultSpec(kind="delayed", start_s=1.0, delay_s=0.5))
    assert out[:100] == [float(k) for k in range(100)]
    assert out[100] == 50.0
    assert out[600] == 550.0


def test_delayed_from_start_has_nothing_to_deliver_at_first():
    out = run(FaultSpec(kind="delayed", delay_s=0.2), n=40)
    assert all(v is DROPPED for v in out[:20])
    assert out[20] == 0.0


def test_same_seed_same_faults():
    spec = FaultSpec(kind="intermittent", drop_probability=0.4)
    assert run(spec, seed=5) == run(spec, seed=5)
    assert run(spec, seed=5) != run(spec, seed=6)


def test_spec_validation():
    with pytest.raises(ValidationError):
        FaultSpec(kind="dead", start_s=3.0, end_s=2.0)
    with pytest.raises(ValidationError):
        FaultSpec(kind="broken")
    with pytest.raises(ValidationError):
        FaultSpec(kind="intermittent", drop_probability=0.8, mean_burst_len=1.0)
    with pytest.raises(ValidationError):
        SensorFaults(lidar=FaultSpec())
    faults = SensorFaults.model_validate({"us_front": {"kind": "dead", "start_s": 4}})
    assert faults.us_front.active(4.0) and not faults.us_front.active(3.9)
    assert not faults.imu.active(100.0)
