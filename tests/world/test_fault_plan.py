"""The fault plan: every catalogued type validates, bad plans fail naming the field."""

import numpy as np
import pytest

from spibot.config import ConfigError, load_model
from spibot.experiments.mission import MissionConfig
from spibot.world.battery import BatteryModel
from spibot.world.fault_catalog import FAULT_TYPES
from spibot.world.fault_plan import DEVICE_KINDS, ArmedFault, FaultEvent
from spibot.world.faults import DROPPED, FaultInjector, FaultSpec


def test_catalogue_has_at_least_15_distinct_types_on_every_device():
    assert len(FAULT_TYPES) >= 15
    devices = {e.device for t in FAULT_TYPES.values() for e in t.events}
    assert devices == set(DEVICE_KINDS)


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("faults: [{device: imu, kind: snap}]", "faults.0.kind"),
        ("faults: [{device: servo, kind: dead}]", "faults.0.leg"),
        ("faults: [{device: imu, kind: dead, leg: lf}]", "faults.0.leg"),
        ("faults: [{device: wire, kind: snap, after: lift, end_s: 4}]", "faults.0.end_s"),
        ("faults: [{device: servo, leg: lf, kind: weak, severity: 2}]", "faults.0.severity"),
        ("faults: [{device: wire, kind: snap, severity: 2}]", "faults.0.severity"),
        ("faults: [{device: imu, kind: bias, params: {offset: x}}]", "faults.0.params"),
        ("faults: [{device: radio, kind: outage, params: {delay_s: 1}}]", "faults.0.params"),
        ("faults: [{device: gps, kind: dead}]", "faults.0.device"),
        ("faults: [{device: imu, kind: dead}, {device: imu, kind: stuck}]", "faults.1.device"),
    ],
)
def test_bad_plans_name_the_field(tmp_path, text, field):
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_model(MissionConfig, path)


def test_a_user_plan_loads(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(
        "faults:\n"
        "  - {device: imu, kind: drift, start_s: 5, params: {drift_rate: [0, 0, 0, 0.01, 0, 0]}}\n"
        "  - {device: servo, leg: rm, joint: lift, kind: slow, after: ground, severity: 0.5}\n"
        "  - {device: radio, kind: burst, after: grasp, start_s: 1, duration_s: 5}\n"
    )
    cfg = load_model(MissionConfig, path)
    assert [e.name for e in cfg.faults] == ["imu drift", "servo:rm slow", "radio burst"]
    assert cfg.faults[2].level == 0.8  # the default severity


def test_armed_fault_window():
    fault = ArmedFault(
        FaultEvent(device="wire", kind="snap", after="lift", start_s=2, duration_s=3)
    )
    assert not fault.armed and not fault.active(100.0)
    fault.arm(10.0)
    assert not fault.active(11.9) and fault.active(12.0) and not fault.active(15.0)


def test_bias_drift_and_slow_kinds():
    rng = np.random.default_rng(0)
    imu = ((0.0, 0.0, 9.8), (0.0, 0.0, 0.0))
    bias = FaultInjector(FaultSpec(kind="bias", offset=[1, 0, 0, 0.1, 0, 0]), rng)
    assert bias.apply(0.0, imu) == ((1.0, 0.0, 9.8), (0.1, 0.0, 0.0))
    drift = FaultInjector(FaultSpec(kind="drift", start_s=1.0, drift_rate=[0.5]), rng)
    assert drift.apply(3.0, 10) == 11  # ADC counts stay ints
    assert drift.apply(0.5, 10) == 10
    slow = FaultInjector(FaultSpec(kind="slow", rate_hz=2.0), rng)
    out = [slow.apply(k * 0.1, k) for k in range(10)]
    assert [v for v in out if v is not DROPPED] == [0, 5]
    assert bias.apply(0.0, None) is None  # no echo stays no echo


def test_battery_sags_under_load_and_browns_out():
    battery = BatteryModel()
    assert battery.update(2.0, 0.05) == pytest.approx(1.0, abs=0.03)
    assert 0.5 < battery.update(6.0, 0.6) < 0.9
    assert battery.update(20.0, 0.6) == 0.0 and battery.browned_out


def test_a_browned_out_servo_stays_down_for_its_reboot_then_comes_back():
    battery = BatteryModel()
    assert battery.update(20.0, 0.6, t=1.0) == 0.0  # the squeeze's stall current
    # limp, it draws nothing: the pack recovers at once, the controllers do not
    assert battery.update(0.0, 0.6, t=1.002) == 0.0
    assert battery.update(0.0, 0.6, t=1.0 + battery.p.reboot_s - 0.01) == 0.0
    assert battery.update(0.0, 0.6, t=1.0 + battery.p.reboot_s) > 0.9
    assert battery.brownouts == 1
