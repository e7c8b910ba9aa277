"""Campaign statistics: Wilson intervals, quantiles, paired comparisons on synthetic data."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from spibot.experiments import stats


@pytest.mark.parametrize(
    ("k", "n", "lo", "hi"),
    [
        # Reference values of the Wilson score interval at z = 1.96 (e.g. Newcombe 1998,
        # Table I style; 0/10 upper = z^2 / (n + z^2)).
        (8, 10, 0.4902, 0.9433),
        (5, 10, 0.2366, 0.7634),
        (0, 10, 0.0, 0.2775),
        (10, 10, 0.7225, 1.0),
        (81, 263, 0.2553, 0.3662),
    ],
)
def test_wilson_known_values(k, n, lo, hi):
    got = stats.wilson_ci(k, n)
    assert got[0] == pytest.approx(lo, abs=1e-4)
    assert got[1] == pytest.approx(hi, abs=1e-4)


def test_wilson_empty_and_invalid():
    assert stats.wilson_ci(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        stats.wilson_ci(3, 2)


@given(st.integers(0, 200).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_wilson_contains_estimate(kn):
    k, n = kn
    lo, hi = stats.wilson_ci(k, n)
    assert 0.0 <= lo <= hi <= 1.0
    if n:
        assert lo - 1e-12 <= k / n <= hi + 1e-12


def test_quantiles():
    values = [1.0, 2.0, 3.0, 4.0, 10.0]
    d = stats.describe(values)
    assert d.median == 3.0
    # numpy linear interpolation: position 0.9 * 4 = 3.6 -> 4 + 0.6 * (10 - 4)
    assert d.p90 == pytest.approx(7.6)
    assert stats.quantile([], 0.5) is None
    assert stats.describe([]).median is None


def test_paired_success_table():
    a = [True, True, False, False, True, True]
    b = [True, False, True, False, False, False]
    s = stats.paired_success(a, b)
    assert (s.both, s.only_a, s.only_b, s.neither) == (1, 3, 1, 1)
    assert s.success_rate_diff == pytest.approx(2 / 6)
    # exact McNemar: 3 vs 1 discordant -> two-sided binomial p = 2 * P(X <= 1 | 4, 0.5) = 0.625
    assert s.mcnemar_p == pytest.approx(0.625)


def test_sign_test_ci_order_statistics():
    # n = 10: P(B <= 1) = 11/1024, doubled 0.0215 <= 0.05; P(B <= 2) doubled 0.109 > 0.05.
    ci = stats.sign_test_median_ci([float(v) for v in range(10)])
    assert ci.ci == [1.0, 8.0]
    assert ci.coverage == pytest.approx(1 - 22 / 1024)
    assert stats.sign_test_median_ci([1.0, 2.0, 3.0]).ci is None  # too few for 95 %


def test_paired_difference_detects_shift():
    base = [10.0 + 0.5 * i for i in range(20)]
    faster = [x - 2.0 + (0.1 if i % 2 else -0.1) for i, x in enumerate(base)]
    d = stats.paired_difference(faster, base)
    assert d.median_diff == pytest.approx(-2.0, abs=0.11)
    lo, hi = d.median_diff_ci95
    assert lo <= d.median_diff <= hi < 0
    assert (d.a_lower, d.b_lower, d.ties) == (20, 0, 0)
    assert d.sign_test_p < 1e-4
    same = stats.paired_difference(base, base)
    assert same.ties == 20 and same.sign_test_p == 1.0
    assert math.isclose(same.median_diff, 0.0)


@pytest.mark.parametrize("n", [1, 7, 12, 30, 200])
def test_wilson_ends_are_exact(n):
    # A 0 % or 100 % rate must sit exactly on its interval's end (plots use rate - low).
    assert stats.wilson_ci(0, n)[0] == 0.0
    assert stats.wilson_ci(n, n)[1] == 1.0
