"""Ritz reduction of a time-varying structure sampled over a period.

The response of the arm lives in a small subspace: the quasi-static deflections under its loads plus
the low modes of the configurations it passes through. The Ritz basis Phi (nf, r) spans

- the quasi-static solutions K(t_k)^-1 f(t_k) at a subset of samples (their leading singular vectors),
  so the reduced model reproduces the quasi-static response exactly;
- the first modes of (K(t_k), M(t_k)) at a few configurations over the period that the loads excite
  (a mode orthogonal to every load sample, e.g. out of the plane of a planar arm, is skipped),

M-orthonormalised with the mean mass matrix. The reduced system is Phi^T M Phi q'' + Phi^T C Phi q' +
Phi^T K Phi q = Phi^T f, u = Phi q.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexpin.errors import ModelError

__all__ = ["ritz_basis", "project", "excited_modes"]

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
    modes: int = 8,
    configurations: int = 4,
    static_samples: int = 16,
    rtol: float = 1e-10,
    static_u: Array | None = None,
) -> Array:
    """An M-orthonormal Ritz basis for the stacks K, M (N, nf, nf) and loads F (N, nf).

    Args:
        K: Stiffness stack (symmetric positive definite per sample).
        M: Mass stack.
        F: Loads at the samples.
        modes: Modes taken at each configuration.
        configurations: Equally spaced samples whose modes enter.
        static_samples: Equally spaced samples whose quasi-static solutions enter.
        rtol: Relative singular-value cut-off of the static vectors and of the final basis.
        static_u: The quasi-static solutions K u = f at every sample (N, nf) when already solved
            (e.g. for the equilibrium check); solved at the static samples otherwise.

    Returns:
        (nf, r) basis with Phi^T mean(M) Phi = 1.
    """
    n, nf = F.shape
    if K.shape != (n, nf, nf) or M.shape != (n, nf, nf):
        raise ModelError(f"ritz_basis: K and M must be ({n}, {nf}, {nf}), got {K.shape}, {M.shape}")
    take = np.unique(np.linspace(0, n - 1, min(static_samples, n)).astype(int))
    if static_u is None:
        static = np.linalg.solve(K[take], F[take][..., None])[..., 0].T  # (nf, s)
    elif np.shape(static_u) != (n, nf):
        raise ModelError(f"ritz_basis: static_u must be ({n}, {nf}), got {np.shape(static_u)}")
    else:
        static = np.asarray(static_u)[take].T
    cols = []
    if np.any(static):
        U, s, _ = np.linalg.svd(static, full_matrices=False)
        cols.append(U[:, s > rtol * s[0]])
    count = min(modes, nf)
    for k in np.unique(np.linspace(0, n - 1, min(configurations, n), endpoint=False).astype(int)):
        L = np.linalg.cholesky(M[k])
        Li = np.linalg.inv(L)
        w, V = np.linalg.eigh(Li @ K[k] @ Li.T)
        shapes = Li.T @ V
        cols.append(shapes[:, excited_modes(shapes, F)[:count]])
    Q = np.concatenate(cols, axis=1)
    M_mean = M.mean(axis=0)
    G = Q.T @ M_mean @ Q
    lam, W = np.linalg.eigh(0.5 * (G + G.T))
    keep = lam > rtol * lam.max()
    return Q @ (W[:, keep] / np.sqrt(lam[keep]))


def project(basis: Array, *stacks: Array) -> tuple[Array, ...]:
    """Phi^T A Phi for (N, nf, nf) stacks, f Phi for (N, nf) loads (batched matrix products)."""
    return tuple(basis.T @ (A @ basis) if A.ndim == 3 else A @ basis for A in stacks)
