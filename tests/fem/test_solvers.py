"""Dynamic solvers: energy, periodic = long damped transient, time-varying = constant, damping ratios."""

from __future__ import annotations

import numpy as np
import pytest

from flexpin.errors import ModelError, SingularStiffness
from flexpin.fem import (
    FrameStructure,
    assemble,
    assemble_series,
    default_axes,
    factor_and_solve,
    modes,
    newmark,
    nodal_loads,
    periodic,
    periodic_series,
    quasistatic_series,
    rayleigh,
    rigid_body_mass,
    static,
    stiffness_proportional,
    transient_series,
)
from tests.fem._helpers import chain, square

PERIOD_S = 0.25


def arm(n_each=4):
    """Planar two-beam arm along x: a clamped root, a tip mass; nf = 3 * 2 n_each."""
    nodes = np.zeros((2 * n_each + 1, 3))
    nodes[:, 0] = np.linspace(0.0, 0.7, 2 * n_each + 1)
    tip = rigid_body_mass(0.4, [0.02, 0.0, 0.0], np.diag([0, 0, 2e-5]))
    return FrameStructure(
        nodes,
        chain(2 * n_each),
        square(0.015),
        planar=True,
        clamped=(0,),
        body_nodes=(2 * n_each,),
        body_masses=tip[None],
    )


def moving_axes(s, n_samples, amplitude_rad=0.6):
    """Elbow at the middle node swings: the outer beam's axes rotate by amplitude sin(2 pi t / T)."""
    t = np.arange(n_samples) / n_samples
    half = s.n_elements // 2
    base = default_axes(s.nodes_m, s.elements, True)
    axes = np.repeat(base[None], n_samples, 0)
    ang = amplitude_rad * np.sin(2 * np.pi * t)
    c, si = np.cos(ang), np.sin(ang)
    rot = np.zeros((n_samples, 3, 3))
    rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1], rot[:, 2, 2] = c, -si, si, c, 1.0
    axes[:, half:] = np.einsum("nij,ejk->neik", rot, base[half:])
    return axes


def tip_loads(s, n_samples):
    t = np.arange(n_samples) / n_samples
    f = np.zeros((n_samples, s.n_nodes, 3))
    f[:, -1, 1] = 30.0 * np.sin(2 * np.pi * t) + 10.0 * np.cos(4 * np.pi * t)
    f[:, -1, 0] = 5.0 * np.cos(2 * np.pi * t)
    f[:, s.n_nodes // 2, 2] = 2.0 * np.sin(6 * np.pi * t)
    return nodal_loads(s, f)


def rel(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(b).max()


def test_undamped_newmark_conserves_energy():
    s = arm()
    K, M = assemble(s)
    Kd, Md = K.toarray(), M.toarray()
    u0 = static(K, tip_loads(s, 4)[1])
    f1 = modes(K, M, 1)[0][0]
    res = newmark(K, M, None, np.zeros((1001, s.n_free)), 1.0 / (f1 * 40), u0=u0)
    energy = 0.5 * np.einsum("ni,ij,nj->n", res.v, Md, res.v) + 0.5 * np.einsum(
        "ni,ij,nj->n", res.u, Kd, res.u
    )
    assert rel(energy, np.full_like(energy, energy[0])) < 1e-6
    assert np.abs(res.u).max() > 0.5 * np.abs(u0).max()


def test_periodic_equals_long_damped_transient_constant_matrices():
    s = arm()
    K, M = assemble(s)
    C = stiffness_proportional(K, M, 0.05)
    n = 64
    F = tip_loads(s, n)
    steady = periodic(K, M, C, F, PERIOD_S, scheme="newmark")
    cycles = 80
    long = newmark(K, M, C, np.tile(F, (cycles, 1)), PERIOD_S / n)
    assert rel(long.u[-n:], steady.u) < 1e-4
    # trapezoidal rule is not L-stable: stiff overdamped modes decay by ~(1 - 4/(h |s|)) per step, so
    # the transient's v (and a) settle much more slowly than u (docs/theory.md)
    assert rel(long.v[-n:], steady.v) < 1e-3
    # the time-varying shooting fed constant stacks is the same orbit
    series = periodic_series(np.repeat(M.toarray()[None], n, 0), C.toarray(), K.toarray(), F, PERIOD_S)
    assert rel(series.u, steady.u) < 1e-9 and rel(series.v, steady.v) < 1e-9
    assert rel(series.a, steady.a) < 1e-5  # a = M^-1 (f - C v - K u) amplifies round-off in v
    # and transient_series with constant matrices is newmark
    tr = transient_series(M, C, K, F, PERIOD_S, 3)
    assert rel(tr.u, long.u[: 3 * n]) < 1e-10


def test_harmonic_and_newmark_periodic_agree_to_second_order():
    s = arm()
    K, M = assemble(s)
    C = stiffness_proportional(K, M, 0.05)
    gaps = []
    for n in (64, 128, 256):
        F = tip_loads(s, n)
        gaps.append(rel(periodic(K, M, C, F, PERIOD_S, "newmark").u, periodic(K, M, C, F, PERIOD_S).u))
    assert gaps[2] < 1e-2
    assert 3.5 < gaps[0] / gaps[1] < 4.5 and 3.5 < gaps[1] / gaps[2] < 4.5


@pytest.mark.parametrize("substeps", [1, 3])
def test_time_varying_periodic_equals_long_damped_transient(substeps):
    s = arm()
    n = 48
    axes = moving_axes(s, n)
    K, M = assemble_series(s, axes)
    C = stiffness_proportional(K, M, 0.05)
    F = tip_loads(s, n)
    steady = periodic_series(M, C, K, F, PERIOD_S, substeps=substeps)
    long = transient_series(M, C, K, F, PERIOD_S, cycles=80, substeps=substeps)
    assert rel(long.last(n).u, steady.u) < 1e-4
    # it differs from the frozen-configuration answer: the motion matters
    frozen = periodic_series(M[0], C[0], K[0], F, PERIOD_S, substeps=substeps)
    assert rel(frozen.u, steady.u) > 1e-2


def test_periodic_orbit_superposed_or_marched_again_is_the_same(monkeypatch):
    """The orbit from the kept monodromy columns equals the one marched once more from the fixed point
    (what long series do, to keep memory down)."""
    from flexpin.fem import series

    s = arm()
    n = 48
    K, M = assemble_series(s, moving_axes(s, n))
    C = stiffness_proportional(K, M, 0.05)
    F = tip_loads(s, n)
    superposed = periodic_series(M, C, K, F, PERIOD_S, substeps=3)
    monkeypatch.setattr(series, "_KEPT_ENTRIES", 0)
    marched = periodic_series(M, C, K, F, PERIOD_S, substeps=3)
    for x, y in ((superposed.u, marched.u), (superposed.v, marched.v), (superposed.a, marched.a)):
        assert rel(x, y) < 1e-11  # measured 6e-15, 2e-14, 3e-13


def test_quasistatic_series_matches_static_per_sample():
    s = arm()
    n = 8
    K, _ = assemble_series(s, moving_axes(s, n))
    F = tip_loads(s, n)
    qs = quasistatic_series(K, F)
    for k in (0, 3, 7):
        assert rel(qs.u[k], static(K[k], F[k])) < 1e-10
    K0, _ = assemble(s)
    assert rel(quasistatic_series(K0, F).u, static(K0, F.T).T) < 1e-12


def test_damping_ratios():
    s = arm()
    K, M = assemble(s)
    f, phi = modes(K, M, 3)
    w = 2 * np.pi * f
    C = stiffness_proportional(K, M, 0.02)
    zeta = np.einsum("ik,ij,jk->k", phi, C.toarray(), phi) / (2 * w)
    assert zeta[0] == pytest.approx(0.02, rel=1e-9)
    assert zeta[2] == pytest.approx(0.02 * w[2] / w[0], rel=1e-9)
    C = rayleigh(K, M, 0.03)
    zeta = np.einsum("ik,ij,jk->k", phi, C.toarray(), phi) / (2 * w)
    assert zeta[:2] == pytest.approx([0.03, 0.03], rel=1e-9)
    assert zeta[2] > 0.03


def _plain_newmark(M, C, K, F, period_s, steps, substeps, u, v):
    """Newmark average acceleration one step at a time, matrices and loads linear between samples."""
    n = len(F)
    h = period_s / (n * substeps)
    c0, c1, c2 = 4.0 / h**2, 4.0 / h, 2.0 / h

    def at(X, j):  # value at the end of step j
        k, theta = divmod(j + 1, substeps)
        theta /= substeps
        return (1.0 - theta) * X[k % n] + theta * X[(k + 1) % n]

    a = np.linalg.solve(M[0], F[0] - C[0] @ v - K[0] @ u)
    us = [u]
    for j in range(steps):
        Mj, Cj, Kj, fj = at(M, j), at(C, j), at(K, j), at(F, j)
        rhs = fj + Mj @ (c0 * u + c1 * v + a) + Cj @ (c2 * u + v)
        un = np.linalg.solve(Kj + c2 * Cj + c0 * Mj, rhs)
        v, a, u = c2 * (un - u) - v, c0 * (un - u) - c1 * v - a, un
        us.append(u)
    return np.array(us)


@pytest.mark.parametrize("substeps", [1, 2])
def test_time_varying_transient_is_plain_newmark_step_by_step(substeps):
    s = arm()
    n = 16
    K, M = assemble_series(s, moving_axes(s, n))
    C = stiffness_proportional(K, M, 0.05)
    F = tip_loads(s, n)
    u0 = static(K[0], F[0])
    v0 = 0.1 * u0
    fast = transient_series(M, C, K, F, PERIOD_S, 2, u0=u0, v0=v0, substeps=substeps)
    plain = _plain_newmark(M, C, K, F, PERIOD_S, (2 * n - 1) * substeps, substeps, u0, v0)
    assert rel(fast.u, plain[::substeps]) < 1e-10


@pytest.mark.parametrize("method", ["periodic", "transient"])
def test_trigonometric_step_maps_from_coarse_samples_equal_the_system_at_every_step(method):
    """A smooth periodic system given at 24 samples, solved with 8 steps per interval from the
    interpolated step maps, equals the same system sampled at all 192 steps (at the 24 samples)."""
    s = arm()
    n, sub = 24, 8
    fine = n * sub

    def system(count):
        K, M = assemble_series(s, moving_axes(s, count, amplitude_rad=0.3))
        return M, stiffness_proportional(K, M, 0.05), K, tip_loads(s, count)

    coarse, every = system(n), system(fine)
    if method == "periodic":
        got = periodic_series(*coarse, PERIOD_S, substeps=sub, interpolation="trigonometric").u
        want = periodic_series(*every, PERIOD_S).u[::sub]
        linear = periodic_series(*coarse, PERIOD_S, substeps=sub).u
    else:
        got = transient_series(*coarse, PERIOD_S, 2, substeps=sub, interpolation="trigonometric").u
        want = transient_series(*every, PERIOD_S, 2).u[::sub]
        linear = transient_series(*coarse, PERIOD_S, 2, substeps=sub).u
    assert rel(got, want) < 1e-6
    assert rel(linear, want) > 10 * rel(got, want)  # linear interpolation misses the curvature
    with pytest.raises(ModelError, match="interpolation"):
        periodic_series(*coarse, PERIOD_S, substeps=sub, interpolation="cubic")


def test_quasistatic_series_solves_with_the_checking_factors():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(5, 6, 6))
    K = A @ np.swapaxes(A, 1, 2) + 6 * np.eye(6)
    F = rng.normal(size=(5, 6))
    np.testing.assert_allclose(
        quasistatic_series(K, F).u, np.linalg.solve(K, F[..., None])[..., 0], rtol=1e-12
    )
    one = quasistatic_series(K[0], F).u  # one matrix for every sample
    np.testing.assert_allclose(one, np.linalg.solve(K[0], F.T).T, rtol=1e-12)
    stacked_one = quasistatic_series(K[:1], F).u  # a (1, nf, nf) stack: one LAPACK call for all samples
    np.testing.assert_allclose(stacked_one, one, rtol=1e-12)
    # indefinite (compressive geometric stiffness past a buckling load): named as such, not a mechanism
    indefinite = K.copy()
    indefinite[2] -= 1.5 * np.linalg.eigvalsh(K[2])[0] * np.eye(6)
    with pytest.raises(SingularStiffness, match=r"sample 2\): .*not positive definite.*buckling"):
        quasistatic_series(indefinite, F)


def test_kept_cholesky_factors_solve_again_with_the_same_stack():
    rng = np.random.default_rng(4)
    A = rng.normal(size=(5, 6, 6))
    K = A @ np.swapaxes(A, 1, 2) + 6 * np.eye(6)
    F, G = rng.normal(size=(2, 5, 6))
    u, factors = factor_and_solve(K, F)
    np.testing.assert_allclose(u, quasistatic_series(K, F).u, rtol=0, atol=0)
    np.testing.assert_allclose(factors.solve(G), np.linalg.solve(K, G[..., None])[..., 0], rtol=1e-12)
    some = factors.solve(G[[1, 3]], [4, 0])  # rows for samples 4 and 0
    np.testing.assert_allclose(some, np.linalg.solve(K[[4, 0]], G[[1, 3], :, None])[..., 0], rtol=1e-12)
    _, one = factor_and_solve(K[:1], F)  # one matrix for every sample
    np.testing.assert_allclose(one.solve(G), np.linalg.solve(K[0], G.T).T, rtol=1e-12)
    assert factor_and_solve(K[0], F)[1] is None  # a plain (nf, nf) K: solved once, nothing kept


def test_band_factors_of_a_chain_match_the_full_solve():
    from flexpin.fem.series import lower_bandwidth

    rng = np.random.default_rng(8)
    n, nf, kd = 4, 30, 3
    A = np.zeros((n, nf, nf))
    for d in range(kd + 1):  # a banded SPD stack: diagonally dominant
        band = rng.normal(size=(n, nf - d))
        A[:, np.arange(d, nf), np.arange(nf - d)] = band
        A[:, np.arange(nf - d), np.arange(d, nf)] = band
    A[:, np.arange(nf), np.arange(nf)] = 2.0 * (kd + 1) + np.abs(A).sum(axis=2)
    A[:, kd, 0] = A[:, 0, kd] = 0.0  # the widest entry vanishes at every sample but one
    A[2, kd, 0] = A[2, 0, kd] = 0.5
    assert lower_bandwidth(A) == kd and lower_bandwidth(A[0]) == kd and lower_bandwidth(A[:2]) == kd
    F, G = rng.normal(size=(2, n, nf))
    u, factors = factor_and_solve(A, F)
    assert factors is not None and factors.banded and factors.factors[0].shape == (kd + 1, nf)
    np.testing.assert_allclose(u, np.linalg.solve(A, F[..., None])[..., 0], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(factors.solve(G), np.linalg.solve(A, G[..., None])[..., 0], rtol=1e-12)
    _, one = factor_and_solve(A[2:3], F)  # one band factor for every sample
    np.testing.assert_allclose(one.solve(G), np.linalg.solve(A[2], G.T).T, rtol=1e-12)
    # a mechanism in a banded stack is named as on the full path
    loose = A.copy()
    loose[1, :, 7] = loose[1, 7, :] = 0.0
    with pytest.raises(SingularStiffness, match=r"sample 1"):
        factor_and_solve(loose, F)
    assert not factor_and_solve(A[:, :8, :8], F[:, :8])[1].banded  # a band as wide as a third: full


def test_cholesky_pivot_bound_per_matrix_of_a_stack():
    from flexpin.fem.solvers import cholesky_pivots_ok

    # regular; a soft spring beside a stiff one (scale-free: regular too); near-singular coupling
    K = np.array([np.diag([4.0, 1.0]), np.diag([4.0, 1e-12]), [[1.0, 1.0], [1.0, 1.0 + 1e-13]]])
    L = np.linalg.cholesky(K)
    ok = cholesky_pivots_ok(np.diagonal(L, axis1=1, axis2=2), K)
    assert ok.tolist() == [True, True, False]
    assert cholesky_pivots_ok(np.diag(L[0]), K[0]) is True
