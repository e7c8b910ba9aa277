"""A linear filter stepped once per physics step, evaluated for a whole control tick at once.

A sensor's filter (the MPU6050's DLPF on six channels) must see the signal at every 2 ms
physics step: sampled at the sensor's own rate instead, the foot impacts and the tendon-limit
chatter would alias into the readings. Stepping it with numpy after each `mj_step` cost ~4
numpy calls per step; `BlockFilter` gives the same states from the tick's recorded inputs
with two small matrix products: for s_k = A s_{k-1} + b x_k (k = 0..n-1, one row of x per physics step),

    s_k = A^(k+1) s_{-1} + sum_{j <= k} A^(k-j) b x_j,

with the powers precomputed for the tick's n steps. Same recurrence, other rounding (~1e-16
relative), so quantised readings are the same in practice (tests/sim/test_block_filter.py).
(The FSR mount's two scalar lags stay a plain-float loop: cheaper than any numpy call.)
"""

from __future__ import annotations

import numpy as np


class BlockFilter:
    """s_k = A s_{k-1} + b x_k over blocks of `n` steps; m states, any number of channels."""

    def __init__(self, a: np.ndarray, b: np.ndarray, n: int) -> None:
        a = np.atleast_2d(np.asarray(a, dtype=float))
        b = np.asarray(b, dtype=float).reshape(-1)
        m = a.shape[0]
        if a.shape != (m, m) or b.shape != (m,) or n < 1:
            raise ValueError(f"need A m x m, b of m, n >= 1; got {a.shape}, {b.shape}, {n}")
        powers = [np.eye(m)]
        for _ in range(n):
            powers.append(a @ powers[-1])
        # gain[k, j] = A^(k-j) b for j <= k (state k from input j), else 0: (n, n, m)
        self._gain = np.zeros((n, n, m))
        for k in range(n):
            for j in range(k + 1):
                self._gain[k, j] = powers[k - j] @ b
        carry = np.stack([powers[k + 1] for k in range(n)])  # (n, m, m)
        # As two plain matrix products (einsum's dispatch cost more than the arithmetic).
        self._gain_2d = self._gain.transpose(0, 2, 1).reshape(n * m, n)
        self._carry_2d = carry.reshape(n * m, m)
        self.n, self.m = n, m

    def run(self, state: np.ndarray, inputs: np.ndarray) -> np.ndarray:
        """States after each of the n steps: (n, m, C) from state (m, C) and inputs (n, C)."""
        flat = self._gain_2d @ inputs + self._carry_2d @ state
        return flat.reshape(self.n, self.m, -1)


def first_order(alpha: float, n: int) -> BlockFilter:
    """s_k = s_{k-1} + alpha (x_k - s_{k-1}): one exponential lag."""
    return BlockFilter(np.array([[1.0 - alpha]]), np.array([alpha]), n)
