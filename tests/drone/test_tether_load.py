"""The drone's tether-load filter and the load levels derived from the hanging load."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spibot.core.load_state import LoadState
from spibot.drone.tether_load import LoadLevels, TetherLoadFilter


def test_filter_rejects_a_single_spike_and_converges():
    f = TetherLoadFilter(tau_s=0.3, median_window=5)
    for k in range(100):
        value = f.update(k * 0.02, 20.0 + (300.0 if k == 50 else 0.0))
        assert value == pytest.approx(20.0)
    for k in range(100, 200):
        f.update(k * 0.02, 0.0)
    assert f.value == pytest.approx(0.0, abs=0.1)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.0, 100.0), min_size=1, max_size=60))
def test_filter_stays_within_the_inputs(loads):
    f = TetherLoadFilter(tau_s=0.3, median_window=5)
    for k, load in enumerate(loads):
        value = f.update(k * 0.02, load)
        assert min(loads) - 1e-9 <= value <= max(loads) + 1e-9


def test_levels_classify():
    levels = LoadLevels.from_hanging(20.0, 0.25, 9.81, 0.5)
    assert levels.classify(4.0) is LoadState.SLACK
    assert levels.classify(20.0) is LoadState.HANGING
    assert levels.classify(25.0) is LoadState.HANGING_WITH_TARGET
