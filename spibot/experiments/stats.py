"""Statistics for campaigns: Wilson intervals, quantiles, and paired planner comparisons.

Pure functions over plain lists; nothing random (the paired median CI is the distribution-free
sign-test interval from order statistics, so the same data always gives the same numbers).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats as _st

Z95 = 1.959963984540054  # two-sided 95 % normal quantile


def wilson_ci(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion; n = 0 gives the uninformative (0, 1)."""
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n, got {successes}/{n}")
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    # k = 0 or k = n give exactly 0 or 1 (centre - half is 3e-17, not 0, in floating point).
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return (low, high)


def quantile(values: Sequence[float], q: float) -> float | None:
    """Quantile q in [0, 1] with linear interpolation (numpy's default); None when empty."""
    if len(values) == 0:
        return None
    return float(np.quantile(np.asarray(values, dtype=float), q))


def describe(values: Sequence[float]) -> dict:
    """n, median, p90, mean, min, max of a sample (None entries when it is empty)."""
    arr = np.asarray(values, dtype=float)
    if arr.size == 0:
        return {"n": 0, "median": None, "p90": None, "mean": None, "min": None, "max": None}
    return {
        "n": int(arr.size),
        "median": float(np.median(arr)),
        "p90": float(np.quantile(arr, 0.9)),
        "mean": float(arr.mean()),
        "min": float(arr.min()),
        "max": float(arr.max()),
    }


def paired_success(a: Sequence[bool], b: Sequence[bool]) -> dict:
    """2x2 table of paired outcomes and McNemar's exact two-sided p (only the discordant pairs)."""
    if len(a) != len(b):
        raise ValueError("paired samples must have the same length")
    both = sum(1 for x, y in zip(a, b, strict=True) if x and y)
    only_a = sum(1 for x, y in zip(a, b, strict=True) if x and not y)
    only_b = sum(1 for x, y in zip(a, b, strict=True) if y and not x)
    neither = len(a) - both - only_a - only_b
    discordant = only_a + only_b
    p = float(_st.binomtest(only_a, discordant, 0.5).pvalue) if discordant else 1.0
    n = len(a)
    return {
        "n_pairs": n,
        "both": both,
        "only_a": only_a,
        "only_b": only_b,
        "neither": neither,
        "success_rate_diff": (only_a - only_b) / n if n else None,
        "mcnemar_p": p,
    }


def sign_test_median_ci(diffs: Sequence[float], level: float = 0.95) -> dict:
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
        return {"ci": None, "coverage": None}
    coverage = 1.0 - 2.0 * float(_st.binom.cdf(best_k - 1, n, 0.5))
    return {"ci": [float(d[best_k - 1]), float(d[n - best_k])], "coverage": coverage}


def paired_difference(a: Sequence[float], b: Sequence[float]) -> dict:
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
    p = float(_st.binomtest(a_lower, untied, 0.5).pvalue) if untied else 1.0
    ci = sign_test_median_ci(diffs)
    return {
        "n_pairs": n,
        "median_diff": float(np.median(diffs)) if n else None,
        "mean_diff": float(diffs.mean()) if n else None,
        "median_diff_ci95": ci["ci"],
        "ci_coverage": ci["coverage"],
        "a_lower": a_lower,
        "b_lower": b_lower,
        "ties": n - untied,
        "sign_test_p": p,
    }
