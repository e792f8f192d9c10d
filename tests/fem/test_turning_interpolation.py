"""A march from rest interpolates its step maps cubically between nodes: a turning stiffness leaks little."""

from __future__ import annotations

import numpy as np
import pytest

from flexpin.errors import ModelError
from flexpin.fem import along_time, lagrange_weights, march_from_rest, transient_series
from flexpin.fem.series import _interp


def _turning_spring(theta: np.ndarray, k: float) -> np.ndarray:
    """(N, 2, 2) R(theta) diag(k, 0) R^T: an axial spring along a link at angle theta."""
    c, s = np.cos(theta), np.sin(theta)
    return k * np.stack([np.stack([c * c, c * s], -1), np.stack([c * s, s * s], -1)], -2)


def test_lagrange_weights_are_exact_for_cubics_on_uneven_nodes_and_keep_the_nodes():
    nodes = np.array([0.0, 1.0, 2.5, 3.0, 4.5, 7.0])
    t = np.linspace(0.0, 7.0, 57)
    W = lagrange_weights(nodes, t)
    cubic = lambda x: x**3 - 2 * x**2 + x - 4  # noqa: E731
    assert np.allclose(W @ cubic(nodes), cubic(t), atol=1e-10)
    assert np.allclose(np.asarray(W.sum(axis=1)).ravel(), 1.0, atol=1e-14)
    at = lagrange_weights(nodes, nodes).toarray()
    assert np.array_equal(at, np.eye(len(nodes)))  # a node's own value, exactly
    # a rest from node 3 on: constant there, whatever the stencil before it would say
    values = np.array([0.0, 1.0, 3.0, 5.0, 5.0, 5.0])
    rest = lagrange_weights(nodes, t, still_from=3) @ values
    assert np.all(rest[t >= 3.0] == 5.0)
    assert not np.all(lagrange_weights(nodes, t) @ values == rest)
    # two nodes: linear; one node: constant
    assert np.allclose(lagrange_weights([0.0, 2.0], [0.5, 1.0]) @ np.array([0.0, 4.0]), [1.0, 2.0])
    assert np.allclose(lagrange_weights([0.0], [0.0, 0.0]) @ np.array([3.0]), 3.0)


def test_a_turning_axial_spring_leaks_across_far_less_than_linearly():
    """A link turning 0.06 rad per sample (6 rad/s at 10 ms): mid-interval, linear interpolation gives
    the transverse direction k sin^2(0.03) = 9.0e-4 k of stiffness; the cubic 2.4e-6 k (4.0e-6 k in the
    first and last intervals, one-sided)."""
    n, s, step = 12, 2, 0.06
    theta = step * np.arange(n)
    K = _turning_spring(theta, 1.0)
    mid = step * (np.arange(n - 1) + 0.5)
    normal = np.stack([-np.sin(mid), np.cos(mid)], -1)
    linear = _interp(K, n, s)[0 : (n - 1) * s : 2]
    cubic = along_time(lagrange_weights(np.arange(n), np.arange(n - 1) + 0.5), K)
    for halves, low, high in ((linear, 8e-4, 1e-3), (cubic, 0.0, 5e-6)):
        leak = np.abs(np.einsum("ni,nij,nj->n", normal, halves, normal))
        assert low < leak.max() < high


def _varying_system(n: int):
    """A 2-dof system whose stiffness turns slowly, with smooth loads, at n samples."""
    t = np.arange(n) / (n - 1)
    K = _turning_spring(0.8 * t**2, 400.0) + 100.0 * np.eye(2)
    M = np.broadcast_to(np.eye(2), (n, 2, 2)).copy()
    F = np.stack([np.sin(3 * t), np.cos(2 * t) - 1.0], -1)
    return M, 0.002 * K, K, F


def test_march_of_a_fixed_system_is_the_closed_form_to_fourth_order():
    """Two undamped dofs under a load applied at t = 0: u(t) = sum_i phi_i (phi_i^T f / w_i^2)(1 - cos w_i t).
    One step per 10 ms sample (w h up to 0.25) misses it by 3.3e-5 of its size; halving the step divides
    that by about 16 (order 4)."""
    n, dt = 101, 0.01
    M, K = np.array([[1.0, 0.2], [0.2, 2.0]]), np.array([[400.0, -150.0], [-150.0, 900.0]])
    f = np.array([1.0, -0.5])
    lam, phi = _generalized(K, M)
    t = np.arange(n) * dt
    exact = ((phi * (phi.T @ f) / lam) @ (1.0 - np.cos(np.sqrt(lam)[:, None] * t[None, :]))).T
    exact_v = ((phi * (phi.T @ f) / np.sqrt(lam)) @ np.sin(np.sqrt(lam)[:, None] * t[None, :])).T
    miss, miss_v = [], []
    for s in (1, 2):
        r = march_from_rest(M, None, K, np.tile(f, (n, 1)), dt, substeps=s)
        miss.append(np.abs(r.u - exact).max() / np.abs(exact).max())
        miss_v.append(np.abs(r.v - exact_v).max() / np.abs(exact_v).max())
        assert np.allclose(M @ r.a.T + K @ r.u.T, f[:, None], atol=1e-9)  # a from the equation
    assert miss[0] < 1e-4 and 12.0 < miss[0] / miss[1] < 20.0
    assert miss_v[0] < 1e-4 and 12.0 < miss_v[0] / miss_v[1] < 20.0


def _generalized(K, M):
    """Eigenvalues w^2 and M-orthonormal modes of K phi = w^2 M phi."""
    L = np.linalg.cholesky(M)
    Li = np.linalg.inv(L)
    lam, V = np.linalg.eigh(Li @ K @ Li.T)
    return lam, Li.T @ V


def test_march_keeps_the_energy_of_an_undamped_free_vibration():
    """Released from a static deflection with no load, no damping: Gauss-Legendre collocation is
    symmetric and A-stable, so the energy neither grows nor decays (to 1e-10 over 300 samples, with a
    stiff mode at w h = 30 far beyond the step's resolution)."""
    n = 301
    M, K = np.diag([1.0, 1.0]), np.diag([100.0, 9.0e6])
    r = march_from_rest(M, None, K, np.zeros((n, 2)), 0.01, u0=[1e-2, 1e-6])
    energy = 0.5 * (np.einsum("ni,ij,nj->n", r.v, M, r.v) + np.einsum("ni,ij,nj->n", r.u, K, r.u))
    assert np.ptp(energy) <= 1e-10 * energy[0]
    assert np.ptp(r.u[:, 0]) > 1.9e-2  # it swings


def test_march_between_nodes_follows_the_march_at_every_sample_to_fourth_order():
    """Matrices at every 4th / 2nd sample: the spring turns by up to 0.16 / 0.08 rad between nodes, and the
    response misses every sample's by 1.0e-4 / 7.6e-6 of its size (the error of the cubic: order 4)."""
    n = 41
    M, C, K, F = _varying_system(n)
    every = march_from_rest(M, C, K, F, 0.01, substeps=4)
    size = np.abs(every.u).max()
    assert size > 1e-3
    miss = []
    for m in (4, 2):
        nodes = np.arange(0, n, m)
        some = march_from_rest(M[nodes], C[nodes], K[nodes], F, 0.01, substeps=4, nodes=nodes)
        miss.append(np.abs(some.u - every.u).max() / size)
    assert miss[0] < 2e-4 and miss[1] < 1e-5
    assert miss[0] / miss[1] > 8.0


def test_a_rest_from_the_first_node_is_one_set_of_matrices():
    """Constant matrices given as two equal nodes held from the first (a rest from t = 0) march exactly as
    one set of matrices: the rest's interpolation weights are constant, states and rates alike."""
    n, s = 41, 3
    M = np.array([[1.0, 0.1], [0.1, 2.0]])
    K = np.array([[300.0, -40.0], [-40.0, 900.0]])
    F = np.tile([1.0, -0.5], (n, 1))
    single = march_from_rest(M, 0.002 * K, K, F, 0.01, substeps=s)
    two = [np.stack([A, A]) for A in (M, 0.002 * K, K)]  # the two nodes, 0 and n - 1: the same
    held = march_from_rest(*two, F, 0.01, substeps=s, nodes=[0, n - 1], still_from=0)
    assert np.ptp(single.u[:, 0]) > 1e-3  # it rings
    for x, y in ((single.u, held.u), (single.v, held.v), (single.a, held.a)):
        assert np.abs(x - y).max() <= 1e-12 * np.abs(x).max()


def test_march_errors_are_clear():
    M, C, K, F = _varying_system(5)
    with pytest.raises(ModelError, match="nodes must increase"):
        march_from_rest(M[:2], C[:2], K[:2], F, 0.1, nodes=[0, 3])
    with pytest.raises(ModelError, match="step_s"):
        march_from_rest(M, C, K, F, 0.0)
    with pytest.raises(ModelError, match="interpolation"):
        transient_series(M, None, K, F, 1.0, 1, substeps=3, interpolation="cubic")
