"""Statistics for campaigns: Wilson intervals, quantiles, and paired planner comparisons.

Pure functions over plain lists returning small typed records (`to_dict()` gives the JSON
that summary.json carries); nothing random (the paired median CI is the distribution-free
sign-test interval from order statistics, so the same data always gives the same numbers).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy import stats as _st


def wilson_ci(successes: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion; n = 0 gives the uninformative (0, 1).

    scipy's `binomtest(...).proportion_ci(method="wilson")`, which returns the exact ends 0 and
    1 at k = 0 and k = n.
    """
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n, got {successes}/{n}")
    if n == 0:
        return (0.0, 1.0)
    ci = _st.binomtest(successes, n).proportion_ci(confidence_level=level, method="wilson")
    return (float(ci.low), float(ci.high))


def quantile(values: Sequence[float], q: float) -> float | None:
    """Quantile q in [0, 1] with linear interpolation (numpy's default); None when empty."""
    if len(values) == 0:
        return None
    return float(np.quantile(np.asarray(values, dtype=float), q))


class _Record:
    def to_dict(self) -> dict[str, Any]:
        return asdict(self)  # type: ignore[call-overload]


@dataclass(frozen=True)
class Sample(_Record):
    """n, median, p90, mean, min, max of a sample (None when it is empty)."""

    n: int
    median: float | None
    p90: float | None
    mean: float | None
    min: float | None
    max: float | None


def describe(values: Sequence[float]) -> Sample:
    """n, median, p90, mean, min, max of a sample (None entries when it is empty)."""
    arr = np.asarray(values, dtype=float)
    if arr.size == 0:
        return Sample(0, None, None, None, None, None)
    return Sample(
        n=int(arr.size),
        median=float(np.median(arr)),
        p90=float(np.quantile(arr, 0.9)),
        mean=float(arr.mean()),
        min=float(arr.min()),
        max=float(arr.max()),
    )


@dataclass(frozen=True)
class PairedSuccess(_Record):
    """2x2 table of paired outcomes (A and B on the same seeds) and McNemar's exact p."""

    n_pairs: int
    both: int
    only_a: int
    only_b: int
    neither: int
    success_rate_diff: float | None
    mcnemar_p: float


def paired_success(a: Sequence[bool], b: Sequence[bool]) -> PairedSuccess:
    """2x2 table of paired outcomes and McNemar's exact two-sided p (only the discordant pairs)."""
    if len(a) != len(b):
        raise ValueError("paired samples must have the same length")
    both = sum(1 for x, y in zip(a, b, strict=True) if x and y)
    only_a = sum(1 for x, y in zip(a, b, strict=True) if x and not y)
    only_b = sum(1 for x, y in zip(a, b, strict=True) if y and not x)
    discordant = only_a + only_b
    n = len(a)
    return PairedSuccess(
        n_pairs=n,
        both=both,
        only_a=only_a,
        only_b=only_b,
        neither=n - both - only_a - only_b,
        success_rate_diff=(only_a - only_b) / n if n else None,
        mcnemar_p=float(_st.binomtest(only_a, discordant, 0.5).pvalue) if discordant else 1.0,
    )


@dataclass(frozen=True)
class MedianCI(_Record):
    """A distribution-free interval of a median and its exact coverage (None: too few values)."""

    ci: list[float] | None
    coverage: float | None


def sign_test_median_ci(diffs: Sequence[float], level: float = 0.95) -> MedianCI:
    """Distribution-free CI of the median of `diffs` from order statistics (sign-test inversion).

    Returns the interval [d_(k), d_(n-k+1)] with the largest k whose coverage is >= level, and
    that exact coverage. With too few values (n < 6 at 95 %) no such interval exists: None.
    """
    d = np.sort(np.asarray(diffs, dtype=float))
    n = int(d.size)
    alpha = 1.0 - level
    best_k = 0
    for k in range(1, n // 2 + 1):
        # P(B <= k - 1) for B ~ Binomial(n, 1/2): probability the median lies below d_(k).
        tail = float(_st.binom.cdf(k - 1, n, 0.5))
        if 2 * tail <= alpha:
            best_k = k
        else:
            break
    if best_k == 0:
        return MedianCI(None, None)
    coverage = 1.0 - 2.0 * float(_st.binom.cdf(best_k - 1, n, 0.5))
    return MedianCI([float(d[best_k - 1]), float(d[n - best_k])], coverage)


@dataclass(frozen=True)
class PairedDifference(_Record):
    """Paired differences a - b: median, its sign-test CI, who was lower, the sign test's p."""

    n_pairs: int
    median_diff: float | None
    mean_diff: float | None
    median_diff_ci95: list[float] | None
    ci_coverage: float | None
    a_lower: int
    b_lower: int
    ties: int
    sign_test_p: float


def paired_difference(a: Sequence[float], b: Sequence[float]) -> PairedDifference:
    """Paired differences a - b (e.g. ground time of planner A minus B on the same seed).

    Median difference, its sign-test 95 % CI, the counts of A lower / B lower / ties, and the
    exact two-sided sign-test p for "median difference = 0".
    """
    if len(a) != len(b):
        raise ValueError("paired samples must have the same length")
    diffs = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    n = int(diffs.size)
    a_lower = int(np.sum(diffs < 0))
    b_lower = int(np.sum(diffs > 0))
    untied = a_lower + b_lower
    ci = sign_test_median_ci(diffs)
    return PairedDifference(
        n_pairs=n,
        median_diff=float(np.median(diffs)) if n else None,
        mean_diff=float(diffs.mean()) if n else None,
        median_diff_ci95=ci.ci,
        ci_coverage=ci.coverage,
        a_lower=a_lower,
        b_lower=b_lower,
        ties=n - untied,
        sign_test_p=float(_st.binomtest(a_lower, untied, 0.5).pvalue) if untied else 1.0,
    )
