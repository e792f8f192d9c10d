"""Between samples a march from rest interpolates K and C cubically: a stiffness that turns leaks little."""

from __future__ import annotations

import numpy as np
import pytest

from flexpin.errors import ModelError
from flexpin.fem import transient_series
from flexpin.fem.series import _interp, _interp_cubic


def _turning_spring(theta: np.ndarray, k: float) -> np.ndarray:
    """(N, 2, 2) R(theta) diag(k, 0) R^T: an axial spring along a link at angle theta."""
    c, s = np.cos(theta), np.sin(theta)
    return k * np.stack([np.stack([c * c, c * s], -1), np.stack([c * s, s * s], -1)], -2)


def test_cubic_interpolation_is_exact_for_cubics_and_keeps_the_samples():
    n, s = 7, 4
    t = np.arange(n, dtype=float)
    A = (t**3 - 2 * t**2 + t)[:, None, None] * np.ones((1, 2, 2))
    out = _interp_cubic(A, n, s)
    tt = np.arange(1, (n - 1) * s + 1) / s
    assert out.shape == (n * s, 2, 2)
    assert np.allclose(out[: (n - 1) * s, 0, 0], tt**3 - 2 * tt**2 + tt, atol=1e-12)
    assert np.allclose(out[s - 1 :: s][: n - 1], A[1:], atol=1e-12)  # at the samples: the samples


def test_a_turning_axial_spring_leaks_across_far_less_than_linearly():
    """A link turning 0.06 rad per sample (6 rad/s at 10 ms): mid-interval, linear interpolation gives
    the transverse direction k sin^2(0.03) = 9.0e-4 k of stiffness; the cubic 2.4e-6 k (4.0e-6 k in the
    first and last intervals, one-sided)."""
    n, s, step = 12, 2, 0.06
    theta = step * np.arange(n)
    K = _turning_spring(theta, 1.0)
    mid = step * (np.arange(n - 1) + 0.5)  # the ends of the first half steps
    normal = np.stack([-np.sin(mid), np.cos(mid)], -1)
    for interp, bound in ((_interp, 1e-3), (_interp_cubic, 5e-6)):
        halves = interp(K, n, s)[0 : (n - 1) * s : 2]
        leak = np.einsum("ni,nij,nj->n", normal, halves, normal)
        assert np.abs(leak).max() < bound
    assert np.abs(np.einsum("ni,nij,nj->n", normal, _interp(K, n, s)[0::2][: n - 1], normal)).max() > 8e-4


def test_cubic_march_of_a_fixed_system_is_the_linear_one():
    """Constant matrices: the cubic and the linear march agree (the loads stay linear in both)."""
    n = 6
    M, K = np.eye(2), np.array([[2.0, -1.0], [-1.0, 2.0]])
    F = np.outer(np.sin(np.arange(n)), [1.0, 0.5])
    a = transient_series(M, 0.01 * K, K, F, 1.0, 1, substeps=3, interpolation="linear")
    b = transient_series(M, 0.01 * K, K, F, 1.0, 1, substeps=3, interpolation="cubic")
    assert np.allclose(a.u, b.u, atol=1e-12)
    with pytest.raises(ModelError, match="cubic"):
        transient_series(M, None, K, F, 1.0, 1, substeps=3, interpolation="quadratic")
