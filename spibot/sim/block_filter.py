"""A first-order low-pass stepped once per physics step, evaluated for a whole control tick.

The MPU6050's DLPF must see the signal at every 2 ms physics step: sampled at the IMU's own
rate instead, the foot impacts and the tendon-limit chatter would alias into the readings.
Stepping it with numpy after each `mj_step` cost ~4 numpy calls per step; `LowPassBlock`
gives the same states from the tick's recorded inputs with one matrix product: for
s_k = s_{k-1} + a (x_k - s_{k-1}) (k = 0..n-1, one row of x per physics step),

    s_k = (1-a)^(k+1) s_{-1} + sum_{j <= k} a (1-a)^(k-j) x_j,

with the weights precomputed for the tick's n steps. Same recurrence, other rounding (~1e-16
relative), so quantised readings are the same in practice (tests/sim/test_block_filter.py).
(The FSR mount's two scalar lags stay a plain-float loop: cheaper than any numpy call.)
"""

from __future__ import annotations

import numpy as np


class LowPassBlock:
    """s_k = s_{k-1} + alpha (x_k - s_{k-1}) over blocks of `n` steps, any number of channels."""

    def __init__(self, alpha: float, n: int) -> None:
        if not 0.0 < alpha <= 1.0 or n < 1:
            raise ValueError(f"need 0 < alpha <= 1 and n >= 1; got {alpha}, {n}")
        k = np.arange(n)
        lag = k[:, None] - k[None, :]  # k - j
        keep = 1.0 - alpha
        self._gain = np.where(lag >= 0, alpha * keep ** np.maximum(lag, 0), 0.0)  # (n, n)
        self._carry = keep ** (k + 1.0)  # (n,)
        self.n = n

    def run(self, state: np.ndarray, inputs: np.ndarray) -> np.ndarray:
        """States after each of the n steps, (n, C), from the state before (C,) and inputs (n, C)."""
        return self._gain @ inputs + self._carry[:, None] * state
