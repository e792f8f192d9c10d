"""Ritz reduction: the projection of stacks and loads."""

from __future__ import annotations

import numpy as np
import pytest

from flexpin.errors import ModelError
from flexpin.fem import project, ritz_basis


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


def test_ritz_basis_from_given_static_solutions_spans_the_same_space():
    rng = np.random.default_rng(5)
    n, nf = 6, 9
    A = rng.standard_normal((n, nf, nf))
    K = A @ A.transpose(0, 2, 1) + nf * np.eye(nf)
    B = rng.standard_normal((n, nf, nf))
    M = B @ B.transpose(0, 2, 1) + nf * np.eye(nf)
    F = rng.standard_normal((n, nf))
    own = ritz_basis(K, M, F, modes=2, configurations=2, static_samples=3)
    u = np.linalg.solve(K, F[..., None])[..., 0]
    given = ritz_basis(K, M, F, modes=2, configurations=2, static_samples=3, static_u=u)
    assert own.shape == given.shape
    # the same span: each basis is reproduced by the other's M-orthogonal projection
    M_mean = M.mean(axis=0)
    np.testing.assert_allclose(given @ (given.T @ M_mean @ own), own, atol=1e-10)
    with pytest.raises(ModelError, match="static_u"):
        ritz_basis(K, M, F, static_u=u[1:])
