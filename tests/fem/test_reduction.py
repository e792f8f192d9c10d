"""Ritz reduction: the projection of stacks and loads, the load-dependent basis, mode acceleration."""

from __future__ import annotations

import numpy as np
import pytest

from flexpin.errors import ModelError
from flexpin.fem import SeriesResult, mode_acceleration, periodic_series, project, ritz_basis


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
    own = ritz_basis(K, M, F, static_samples=3)
    u = np.linalg.solve(K, F[..., None])[..., 0]
    given = ritz_basis(K, M, F, static_samples=3, static_u=u)
    assert own.shape == given.shape
    # the same span: each basis is reproduced by the other's M-orthogonal projection
    M_mean = M.mean(axis=0)
    np.testing.assert_allclose(given @ (given.T @ M_mean @ own), own, atol=1e-10)
    with pytest.raises(ModelError, match="static_u"):
        ritz_basis(K, M, F, static_u=u[1:])


def _system(n=16, nf=12, seed=7):
    """A time-periodic SPD system with well-separated modes (K's eigenvalues 1 .. 1e4, M = 1).

    K(t) = R (1 + 0.1 cos t S) R^T varies over the period; the loads are one harmonic.
    """
    rng = np.random.default_rng(seed)
    t = 2 * np.pi * np.arange(n) / n
    Q, _ = np.linalg.qr(rng.standard_normal((nf, nf)))
    root = Q * np.sqrt(np.logspace(0, 4, nf))
    S = rng.standard_normal((nf, nf))
    S = (S + S.T) / (2 * np.linalg.norm(S + S.T, 2))
    K = root @ (np.eye(nf) + 0.1 * np.cos(t)[:, None, None] * S) @ root.T
    M = np.repeat(np.eye(nf)[None], n, 0)
    F = np.cos(t)[:, None] * rng.standard_normal(nf) + np.sin(t)[:, None] * rng.standard_normal(nf)
    return K, M, F


def test_load_dependent_ritz_vectors_span_the_static_solutions_and_their_inertia_corrections():
    K, M, F = _system()
    n = len(F)
    basis = ritz_basis(K, M, F, static_samples=4, blocks=2, coverage=1.0)  # 4 samples, no refinement
    M_mean = M.mean(axis=0)
    np.testing.assert_allclose(basis.T @ M_mean @ basis, np.eye(basis.shape[1]), atol=1e-12)
    take = np.arange(4) * n // 4  # equally spaced over the period
    x1 = np.linalg.solve(K[take], F[take][..., None])[..., 0]
    x2 = np.linalg.solve(K[take], (M[take] @ x1[..., None]))[..., 0]
    for x in (*x1, *x2):  # each is reproduced by its M-orthogonal projection on the basis
        np.testing.assert_allclose(basis @ (basis.T @ M_mean @ x), x, atol=1e-10 * np.abs(x).max())
    assert ritz_basis(K, M, F, static_samples=4, blocks=1, coverage=1.0).shape[1] < basis.shape[1]
    assert ritz_basis(K, M, np.zeros_like(F)).shape == (F.shape[1], 0)  # no load: nothing to span
    with pytest.raises(ModelError, match="blocks"):
        ritz_basis(K, M, F, blocks=0)


def test_ritz_basis_takes_more_samples_until_it_covers_every_quasi_static_deflection():
    K, M, F = _system()
    u = np.linalg.solve(K, F[..., None])[..., 0]
    M_mean = M.mean(axis=0)

    def miss(basis):
        return np.abs(u - (u @ M_mean @ basis) @ basis.T).max() / np.abs(u).max()

    few = ritz_basis(K, M, F, static_samples=2, blocks=1, coverage=1.0)
    assert miss(few) > 1e-3  # two samples do not resolve K(t)
    covered = ritz_basis(K, M, F, static_samples=2, blocks=1, coverage=1e-6)
    assert miss(covered) <= 1e-6 and covered.shape[1] > few.shape[1]


def test_ritz_basis_of_loads_its_first_samples_miss_still_covers_them():
    """Loads only between the equally spaced samples taken first (a short move in a long hold): the
    basis grows until it covers them, rather than coming back empty ("nothing moves")."""
    K, M, F = _system()
    F = F.copy()
    F[np.arange(4) * len(F) // 4] = 0.0  # the 4 samples taken first carry no load
    u = np.linalg.solve(K, F[..., None])[..., 0]
    basis = ritz_basis(K, M, F, static_samples=4, blocks=1, coverage=1e-3)
    assert basis.shape[1] > 0
    miss = np.abs(u - (u @ M.mean(axis=0) @ basis) @ basis.T).max() / np.abs(u).max()
    assert miss <= 1e-3


def test_mode_acceleration_is_exact_on_a_complete_basis_and_recovers_the_elastic_forces():
    """u = K^-1 (f - M Phi a - C Phi v): exact when Phi spans everything; on a truncated basis the
    elastic forces K u (what the stresses come from) are far closer to the full model's than K Phi q."""
    K, M, F = _system()
    C = 1e-2 * K
    period_s = 2 * np.pi / 0.3  # the loads at 0.3 of the first mode (omega_1 = 1)
    full = periodic_series(M, C, K, F, period_s, substeps=4).u

    def elastic_force(u):
        return np.einsum("nij,nj->ni", K, u)

    scale = np.abs(elastic_force(full)).max()
    for blocks in (12, 1):
        basis = ritz_basis(K, M, F, static_samples=4, blocks=blocks, coverage=1.0)
        Kr, Mr, Cr, Fr = project(basis, K, M, C, F)
        reduced = periodic_series(Mr, Cr, Kr, Fr, period_s, substeps=4)
        u = mode_acceleration(K, M, C, F, basis, reduced)
        error = np.abs(elastic_force(u) - elastic_force(full)).max() / scale
        if blocks == 12:  # the basis spans the whole space: the reduced solve is the full one
            assert basis.shape[1] == F.shape[1]
            assert error < 1e-10
        else:  # the static vectors of 4 of the 16 samples only
            plain = np.abs(elastic_force(reduced.u @ basis.T) - elastic_force(full)).max() / scale
            assert plain > 0.1 and error < 0.2 * plain
    # C = 1e-2 K given as K and its factor: the same displacements
    scaled = mode_acceleration(K, M, K, F, basis, reduced, damping_scale=1e-2)
    np.testing.assert_allclose(scaled, u, rtol=0, atol=1e-13 * np.abs(u).max())
    with pytest.raises(ModelError, match="velocities"):
        mode_acceleration(K, M, C, F, basis, SeriesResult(reduced.time_s, reduced.u))
