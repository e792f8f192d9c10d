"""Ritz reduction: the projection of stacks and loads."""

from __future__ import annotations

import numpy as np

from flexpin.fem import project


def test_project_is_the_per_sample_congruence():
    rng = np.random.default_rng(3)
    n, nf, r = 5, 7, 3
    A = rng.standard_normal((n, nf, nf))
    F = rng.standard_normal((n, nf))
    basis = rng.standard_normal((nf, r))
    Ar, Fr = project(basis, A, F)
    for k in range(n):
        np.testing.assert_allclose(Ar[k], basis.T @ A[k] @ basis, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(Fr[k], F[k] @ basis, rtol=1e-13, atol=1e-13)
