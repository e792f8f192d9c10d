"""Trigonometric interpolation of periodic samples, and the spectral tail that says when it is exact."""

import numpy as np
import pytest

from flexpin.base.fourier import resample, spectral_tail


def _analytic(t):
    """A smooth periodic signal with geometrically decaying harmonics (|c_k| ~ 0.5^k)."""
    return 1.0 / (1.25 - np.cos(2 * np.pi * t))


def test_band_limited_signal_is_resampled_exactly_and_has_no_tail():
    t32, t256 = np.arange(32) / 32, np.arange(256) / 256
    f = lambda t: np.stack([np.sin(2 * np.pi * 3 * t), np.cos(2 * np.pi * 11 * t) + 2.0], axis=1)  # noqa: E731
    np.testing.assert_allclose(resample(f(t32), 256), f(t256), atol=1e-13)
    assert spectral_tail(f(t32)) < 1e-15  # harmonics 3 and 11 lie below 3/8 N = 12


@pytest.mark.parametrize("n", [16, 32, 64])
def test_tail_bounds_the_interpolation_error_of_a_smooth_signal(n):
    t, fine = np.arange(n) / n, np.arange(1024) / 1024
    error = np.abs(resample(_analytic(t), 1024) - _analytic(fine)).max() / np.abs(_analytic(fine)).max()
    tail = spectral_tail(_analytic(t))
    assert error <= tail
    assert tail < 10 * 0.5 ** (3 * n / 8)  # it follows the decay of the harmonics


def test_abrupt_signal_has_a_large_tail():
    t = np.arange(32) / 32
    assert spectral_tail(np.sign(np.sin(2 * np.pi * t) + 1e-9)) > 1e-2
    assert spectral_tail(np.full((32, 3), 4.0)) < 1e-15  # a constant has no varying part to miss
    assert spectral_tail(np.zeros(32)) == 0.0


def test_matrix_and_fft_paths_agree():
    from flexpin.base.fourier import _fft_resample as _resample_fft

    x = _analytic(np.arange(40) / 40)[:, None] * np.arange(1, 4)
    for n in (40, 96, 20, 10000):  # up, down, and beyond the matrix size (FFT)
        np.testing.assert_allclose(resample(x, n), _resample_fft(x, n), atol=1e-13)
