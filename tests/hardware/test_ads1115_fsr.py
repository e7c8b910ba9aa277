"""ADS1115 + FSR402 driver: config word bits, byte order, conversions, I2C errors, single-shot."""

from __future__ import annotations

import pytest
from hw_fakes import FakeAds1115Chip, FakeClock, FakeI2CBus

from spibot.config import ConfigError, validate_model
from spibot.hardware.ads1115_fsr import (
    Ads1115Config,
    Ads1115Fsr,
    config_word,
    counts_from_bytes,
    counts_to_volts,
    fsr_resistance_ohm,
    volts_to_counts,
)


def make(volts: float = 0.0, **cfg):
    bus = FakeI2CBus()
    chip = FakeAds1115Chip(volts)
    bus.attach(0x48, chip)
    clock = FakeClock(dt=1e-4)
    adc = Ads1115Fsr(bus, Ads1115Config(**cfg), clock=clock, sleep=clock.advance)
    return adc, chip, bus, clock


def test_config_word_bits():
    # Datasheet reset value 0x8583: OS=1, AIN0-AIN1, +-2.048 V, single-shot, 128 SPS, comp off.
    assert config_word("ain0_ain1", 2.048, 128, single_shot=True, start=True) == 0x8583
    # Project default: AIN0 vs GND (MUX 100), +-6.144 V (PGA 000), continuous, 128 SPS (DR 100).
    assert config_word("ain0", 6.144, 128, single_shot=False) == 0x4083
    assert (
        config_word("ain3", 0.256, 860, single_shot=False)
        == (0b111 << 12) | (0b101 << 9) | (0b111 << 5) | 3
    )
    assert (
        config_word("ain0", 4.096, 8, single_shot=True, start=True)
        == 0x8000 | 0x4000 | 0x0200 | 0x0100 | 3
    )


def test_configure_writes_msb_first_to_the_config_register():
    adc, chip, bus, _ = make()
    assert adc.configure()
    assert bus.writes[-1] == (0x48, 0x01, [0x40, 0x83])
    assert chip.config & 0x7FFF == 0x4083


def test_counts_and_volts():
    assert counts_from_bytes(0xFF, 0xFE) == -2
    assert counts_from_bytes(0x7F, 0xFF) == 32767
    assert counts_to_volts(32768 // 2, 6.144) == pytest.approx(3.072)
    assert volts_to_counts(7.0, 6.144) == 32767
    # HW: 1 N -> 6 kOhm -> 3.1 V at 5 V / 10 kOhm.
    assert fsr_resistance_ohm(5.0 * 10 / 16, 5.0, 10_000.0) == pytest.approx(6000.0)
    assert fsr_resistance_ohm(0.0, 5.0, 10_000.0) is None


def test_read_continuous():
    adc, _, _, clock = make(volts=3.125)
    r = adc.read()
    assert r.adc_counts == round(3.125 / 6.144 * 32768) == 16667
    assert adc.volts(r) == pytest.approx(3.125, abs=2e-4)
    assert adc.read() is None  # not due yet (50 Hz)
    clock.advance(0.02)
    assert adc.read() is not None


def test_i2c_error_gives_none_then_recovers():
    adc, _, bus, clock = make(volts=1.0)
    assert adc.read() is not None
    clock.advance(0.02)
    bus.fail_next = 1
    assert adc.read() is None
    assert adc.stats.io_errors == 1
    clock.advance(0.02)
    assert adc.read() is not None  # reconfigured
    assert sum(1 for w in bus.writes if w[1] == 0x01) == 2


def test_config_mismatch_is_detected():
    adc, chip, _, _ = make(volts=1.0)
    chip.config_override = 0x8583
    assert adc.read() is None
    assert adc.stats.config_mismatch == 1


def test_single_shot_starts_and_polls_os():
    adc, chip, bus, _ = make(volts=-0.5, mode="single_shot", data_rate_sps=860)
    chip.busy_reads = 3
    r = adc.read()
    assert r.adc_counts == round(-0.5 / 6.144 * 32768)
    starts = [w for w in bus.writes if w[1] == 0x01 and w[2][0] & 0x80]
    assert starts[-1][2] == [0xC1, 0xE3]  # OS | AIN0 | 6.144 | single | 860 SPS | comp off


def test_single_shot_timeout():
    adc, chip, _, _ = make(volts=1.0, mode="single_shot")
    adc.configure()
    chip.busy_reads = 10_000
    assert adc.read() is None
    assert adc.stats.timeouts == 1


def test_unknown_pga_is_a_config_error():
    with pytest.raises(ConfigError, match="pga_fsr_v"):
        validate_model(Ads1115Config, {"pga_fsr_v": 5.0})
