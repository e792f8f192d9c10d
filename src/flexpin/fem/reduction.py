"""Ritz reduction of a time-varying structure sampled over a period.

The response of the arm lives in a small subspace: the quasi-static deflections under its loads and
the first inertia corrections to them. The Ritz basis Phi (nf, r) is a block of load-dependent Ritz
vectors (Wilson, Yuan & Dickens 1982) at a subset of samples k:

- x_1 = K_k^-1 f_k, the quasi-static solutions, so the reduced model reproduces the quasi-static
  response exactly;
- x_{j+1} = K_k^-1 M_k x_j, the static deflection under the inertia of the previous block (a Krylov
  sequence of K^-1 M: it converges to the low modes that the loads excite, and never holds a mode the
  loads leave at rest, e.g. out of the plane of a planar arm),

their leading singular vectors, M-orthonormalised with the mean mass matrix. The reduced system is
Phi^T M Phi q'' + Phi^T C Phi q' + Phi^T K Phi q = Phi^T f. The displacements are recovered by the
mode-acceleration method (:func:`mode_acceleration`): u = K^-1 (f - M Phi q'' - d) at each sample with
the damping force d of the reduced solution, the full model's own equilibrium with the reduced inertia
and damping forces. Those forces come from the low modes the basis resolves well, so u is far closer to
the full model than Phi q, above all the stresses (docs/theory.md).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexpin.errors import ModelError
from flexpin.fem.series import CholeskyFactors
from flexpin.fem.solvers import SeriesResult

__all__ = ["ritz_basis", "project", "excited_modes", "mode_acceleration"]

Array = NDArray[np.float64]


def excited_modes(shapes: Array, F: Array, rtol: float = 1e-9) -> NDArray[np.int64]:
    """Indices of the mode shapes (nf, m) that the loads F (N, nf) excite, in order.

    A mode is excited when its modal load max_t |phi^T f(t)| exceeds ``rtol`` times the largest one;
    when no load acts, every mode counts.
    """
    participation = np.abs(np.asarray(F) @ shapes).max(axis=0) if len(F) else np.zeros(shapes.shape[1])
    top = float(participation.max()) if participation.size else 0.0
    if top == 0.0:
        return np.arange(shapes.shape[1])
    return np.flatnonzero(participation > rtol * top)


def ritz_basis(
    K: Array,
    M: Array,
    F: Array,
    static_samples: int = 8,
    blocks: int = 2,
    rtol: float = 1e-10,
    coverage: float = 1e-3,
    static_u: Array | None = None,
    factors: CholeskyFactors | None = None,
) -> Array:
    """An M-orthonormal basis of load-dependent Ritz vectors for the stacks K, M (N, nf, nf), loads F.

    The vectors come from ``static_samples`` samples equally spaced over the period; while the basis
    misses the quasi-static deflection of some sample by more than ``coverage`` of the largest one
    (a motion the samples do not resolve), the count doubles, up to every sample.

    Args:
        K: Stiffness stack (symmetric positive definite per sample).
        M: Mass stack.
        F: Loads at the samples (N, nf).
        static_samples: Samples whose Ritz vectors enter first.
        blocks: Ritz vectors per sample: the quasi-static solution and ``blocks - 1`` inertia
            corrections K^-1 M x.
        rtol: Relative singular-value cut-off of the vectors (each block scaled to unit norm) and of
            the final basis.
        coverage: Largest relative miss of a sample's quasi-static deflection (its M-orthogonal
            projection on the basis against itself) before more samples enter.
        static_u: The quasi-static solutions K u = f at every sample (N, nf) when already solved
            (e.g. for the equilibrium check); solved otherwise.
        factors: K's Cholesky factors (:func:`flexpin.fem.factor_and_solve`) for the solves, if kept.

    Returns:
        (nf, r) basis with Phi^T mean(M) Phi = 1; r = 0 when no load acts.
    """
    n, nf = F.shape
    if K.shape != (n, nf, nf) or M.shape != (n, nf, nf):
        raise ModelError(f"ritz_basis: K and M must be ({n}, {nf}, {nf}), got {K.shape}, {M.shape}")
    if int(blocks) < 1 or int(static_samples) < 1:
        raise ModelError(
            f"ritz_basis: blocks and static_samples must be >= 1, got {blocks!r}, {static_samples!r}"
        )
    if static_u is None:
        u = factors.solve(F) if factors else np.asarray(np.linalg.solve(K, F[..., None])[..., 0], dtype=float)
    elif np.shape(static_u) != (n, nf):
        raise ModelError(f"ritz_basis: static_u must be ({n}, {nf}), got {np.shape(static_u)}")
    else:
        u = np.asarray(static_u, dtype=float)
    M_mean = M.mean(axis=0)
    count = min(int(static_samples), n)
    while True:
        basis = _load_dependent(K, M, M_mean, u, np.arange(count) * n // count, int(blocks), rtol, factors)
        if count == n:
            return basis
        miss = u - (u @ M_mean @ basis) @ basis.T  # u itself when the samples taken carry no load
        if np.abs(miss).max() <= coverage * np.abs(u).max():
            return basis
        count = min(2 * count, n)


def _load_dependent(
    K: Array,
    M: Array,
    M_mean: Array,
    u: Array,
    take: NDArray[np.int64],
    blocks: int,
    rtol: float,
    factors: CholeskyFactors | None,
) -> Array:
    """The M-orthonormal basis of the Ritz vectors of the samples ``take`` (u: quasi-static, all N)."""
    x = u[take]
    cols = []
    for block in range(blocks):
        if block:
            inertia = (M[take] @ x[..., None])[..., 0]
            if factors is None:
                x = np.asarray(np.linalg.solve(K[take], inertia[..., None])[..., 0], dtype=float)
            else:
                x = factors.solve(inertia, take.tolist())
        size = float(np.linalg.norm(x))
        if size == 0.0:  # no load: nothing moves
            break
        cols.append(x / size)
    if not cols:
        return np.zeros((u.shape[1], 0))
    U, s, _ = np.linalg.svd(np.concatenate(cols).T, full_matrices=False)
    Q = U[:, s > rtol * s[0]]
    G = Q.T @ M_mean @ Q
    lam, W = np.linalg.eigh(0.5 * (G + G.T))
    keep = lam > rtol * lam.max()
    return Q @ (W[:, keep] / np.sqrt(lam[keep]))


def project(basis: Array, *stacks: Array) -> tuple[Array, ...]:
    """Phi^T A Phi for (N, nf, nf) stacks, f Phi for (N, nf) loads (batched matrix products)."""
    return tuple(basis.T @ (A @ basis) if A.ndim == 3 else A @ basis for A in stacks)


def mode_acceleration(
    K: Array,
    M: Array,
    C: Array,
    F: Array,
    basis: Array,
    reduced: SeriesResult,
    G: Array | None = None,
    factors: CholeskyFactors | None = None,
    damping_scale: float = 1.0,
) -> Array:
    """The full displacements u_k = K_k^-1 (f_k - M_k Phi a_k - d_k) of a reduced solution.

    The inertia force and the damping force d = C Phi v + G Phi q come from the reduced solution; the
    stiffness is the full one. The damping force goes whole to the right-hand side: the co-rotational
    damping's two parts (beta K u' and G u) are large and cancel for a deflection that merely turns with
    its link, which they only do on the same u.

    Args:
        K: The full (N, nf, nf) stiffness the reduced system was projected from (symmetric).
        M: The full mass stack.
        C: The full damping stack (its force C u' with G u is the damping force).
        F: (N, nf) loads.
        basis: (nf, r) Ritz basis Phi.
        reduced: The reduced solution q, q', q'' at the N samples (``v`` and ``a`` given).
        G: (N, nf, nf) damping force per unit displacement (the co-rotational term), or ``None``.
        factors: K's Cholesky factors (:func:`flexpin.fem.factor_and_solve`), if kept.
        damping_scale: Factor of C in the damping force (stiffness-proportional damping beta K can
            be given as C = K and ``damping_scale = beta``, without forming beta K).

    Returns:
        (N, nf) displacements in equilibrium with the loads and the reduced inertia and damping forces.
    """
    if reduced.v is None or reduced.a is None:
        raise ModelError("mode_acceleration: the reduced solution needs velocities and accelerations")
    a, v = reduced.a @ basis.T, reduced.v @ basis.T
    rhs = F - np.einsum("nij,nj->ni", M, a) - np.einsum("nij,nj->ni", C, damping_scale * v)
    if G is not None:
        rhs -= np.einsum("nij,nj->ni", G, reduced.u @ basis.T)
    return factors.solve(rhs) if factors else np.linalg.solve(K, rhs[..., None])[..., 0]
