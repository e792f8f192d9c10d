"""Periodic samples in time: trigonometric interpolation and how well the samples resolve a signal.

A time-periodic system sampled at N equally spaced instants is known exactly between them when its
matrices and loads have no harmonics at or above N / 2 (Shannon). For smooth (analytic) periodic data
the harmonics decay geometrically, and the top of the resolved spectrum bounds what the samples miss.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["resample", "spectral_tail"]

Array = NDArray[np.float64]


def resample(samples: Array, n: int) -> Array:
    """Trigonometric interpolation of one period of equally spaced samples to ``n`` samples.

    Args:
        samples: (N, ...) values at t_k = k T / N.
        n: The number of samples wanted, at t_j = j T / n.

    Returns:
        (n, ...) interpolated values (exact for signals with harmonics below N / 2).
    """
    m = samples.shape[0]
    if n == m:
        return np.array(samples)
    if m * n <= _MATRIX_SIZE:  # one matrix product (BLAS) beats a short FFT per column
        W = _fft_resample(np.eye(m), n)  # (n, m): the periodic Dirichlet kernel
        return np.asarray(W @ np.reshape(samples, (m, -1))).reshape((n, *np.shape(samples)[1:]))
    return _fft_resample(np.asarray(samples), n)


#: Up to this many entries the interpolation matrix is formed.
_MATRIX_SIZE = 2**18


def _fft_resample(samples: Array, n: int) -> Array:
    m = samples.shape[0]
    spectrum = np.fft.rfft(samples, axis=0)
    if m % 2 == 0:  # split the Nyquist term so that the interpolant is real and symmetric
        spectrum[-1] *= 0.5 if n > m else 1.0
    return np.asarray(np.fft.irfft(spectrum, n=n, axis=0) * (n / m))


def spectral_tail(samples: Array, top: float = 3 / 8) -> float:
    """The largest harmonic amplitude at or above ``top * N`` over the largest one (0 for a constant).

    Args:
        samples: (N, ...) values over one period; every component counts.
        top: Start of the top of the resolved band, as a fraction of N (the band ends at N / 2).

    Returns:
        The relative size of the top harmonics: an estimate (from above, for geometrically decaying
        spectra) of the relative error of :func:`resample` of these samples.
    """
    n = samples.shape[0]
    flat = np.reshape(samples, (n, -1))
    used = flat[:, np.any(flat != 0.0, axis=0)]  # components zero throughout add nothing (sparse K, M)
    c = np.abs(np.fft.rfft(used, axis=0))
    peak = float(c.max()) if c.size else 0.0
    if peak == 0.0:
        return 0.0
    return float(c[int(np.ceil(top * n)) :].max(initial=0.0) / peak)
