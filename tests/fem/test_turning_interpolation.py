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


def test_march_of_a_fixed_system_is_the_transient_one():
    """Constant matrices: the march from rest is the linear transient's single cycle."""
    n = 6
    M, K = np.eye(2), np.array([[2.0, -1.0], [-1.0, 2.0]])
    F = np.outer(np.sin(np.arange(n)), [1.0, 0.5])
    a = transient_series(M, 0.01 * K, K, F, 1.0, 1, substeps=3)
    b = march_from_rest(M, 0.01 * K, K, F, 1.0 / n, substeps=3)
    assert np.allclose(a.u, b.u, atol=1e-12) and np.allclose(a.a, b.a, atol=1e-10)


def test_march_between_nodes_follows_the_march_at_every_sample_to_fourth_order():
    """Matrices at every 4th / 2nd sample: the spring turns by up to 0.16 / 0.08 rad between nodes, and the
    response misses every sample's by 9e-5 / 6e-6 of its size (the error of the cubic: order 4)."""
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


def test_the_rest_is_marched_a_sample_at_a_time_exactly():
    """A system at rest from the start (constant matrices and load, suddenly applied): the grouped march
    of the rest equals stepping through it (the linear transient), states and rates alike."""
    n, s = 41, 5
    M = np.array([[1.0, 0.1], [0.1, 2.0]])
    K = np.array([[300.0, -40.0], [-40.0, 900.0]])
    F = np.tile([1.0, -0.5], (n, 1))
    stepped = transient_series(M, 0.002 * K, K, F, n * 0.01, 1, substeps=s)
    two = [np.stack([A, A]) for A in (M, 0.002 * K, K)]  # the two nodes, 0 and n - 1: the same
    grouped = march_from_rest(*two, F, 0.01, substeps=s, nodes=[0, n - 1], still_from=0)
    assert np.ptp(stepped.u[:, 0]) > 1e-3  # it rings
    for x, y in ((stepped.u, grouped.u), (stepped.v, grouped.v), (stepped.a, grouped.a)):
        assert np.abs(x - y).max() <= 1e-9 * np.abs(x).max()


def test_march_errors_are_clear():
    M, C, K, F = _varying_system(5)
    with pytest.raises(ModelError, match="nodes must increase"):
        march_from_rest(M[:2], C[:2], K[:2], F, 0.1, nodes=[0, 3])
    with pytest.raises(ModelError, match="step_s"):
        march_from_rest(M, C, K, F, 0.0)
    with pytest.raises(ModelError, match="interpolation"):
        transient_series(M, None, K, F, 1.0, 1, substeps=3, interpolation="cubic")


def test_the_march_in_chunks_of_steps_is_the_march_in_one(monkeypatch):
    """The step maps are formed a piece of steps at a time (the memory does not grow with the steps):
    pieces of 7 steps (two sample intervals of 3, or an interval of 11 split in two) give the march in
    one piece."""
    from flexpin.fem import series

    n = 41
    M, C, K, F = _varying_system(n)
    nodes = np.arange(0, n, 2)
    whole = march_from_rest(M[nodes], C[nodes], K[nodes], F, 0.01, substeps=3, nodes=nodes)
    monkeypatch.setattr(series, "MARCH_CHUNK_STEPS", 7)
    march = series._march

    def bounded(H, *args):
        assert len(H) <= 7  # never more step maps at once than a piece holds
        return march(H, *args)

    monkeypatch.setattr(series, "_march", bounded)
    chunked = march_from_rest(M[nodes], C[nodes], K[nodes], F, 0.01, substeps=3, nodes=nodes)
    for a, b in ((whole.u, chunked.u), (whole.v, chunked.v), (whole.a, chunked.a)):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * np.abs(a).max())
    # more steps a sample interval than a piece holds: each interval split in pieces (11 steps, of 7)
    whole = march_from_rest(M[nodes], C[nodes], K[nodes], F, 0.01, substeps=11, nodes=nodes)
    monkeypatch.setattr(series, "MARCH_CHUNK_STEPS", 4096)
    monkeypatch.setattr(series, "_march", march)
    one = march_from_rest(M[nodes], C[nodes], K[nodes], F, 0.01, substeps=11, nodes=nodes)
    for a, b in ((one.u, whole.u), (one.v, whole.v), (one.a, whole.a)):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * np.abs(a).max())
