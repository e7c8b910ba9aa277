"""Band-limited Gaussian surface noise, the raw material of the natural terrains."""

from __future__ import annotations

import numpy as np


def band_noise(
    shape: tuple[int, int],
    cell: float,
    band: tuple[float, float],
    rms: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """Gaussian noise with wavelengths in band (m), scaled to the given RMS."""
    if rms <= 0.0:
        return np.zeros(shape)
    white = rng.standard_normal(shape)
    ky = np.fft.fftfreq(shape[0], d=cell)
    kx = np.fft.rfftfreq(shape[1], d=cell)
    k = np.hypot(ky[:, None], kx[None, :])
    lo, hi = 1.0 / band[1], 1.0 / band[0]
    mask = (k >= lo) & (k <= hi)
    field = np.fft.irfft2(np.fft.rfft2(white) * mask, s=shape)
    std = field.std()
    return field * (rms / std) if std > 0 else field
