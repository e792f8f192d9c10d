"""Solvers for a time-varying system given at samples: quasi-static, transient, periodic, a march from rest.

M(t) u'' + C(t) u' + K(t) u = f(t), with (N, nf, nf) stacks at t_k = k T / N. Between samples (with
``substeps`` Newmark steps per interval) the matrices and loads are interpolated linearly in time, or
the step maps trigonometrically (smooth motions resolved by the samples). A march from rest
(:func:`march_from_rest`, a move) takes its matrices at a subset of the samples and interpolates the
step maps between them cubically (they turn with the links), the loads linearly.
The periodic steady state is the fixed point of the one-period Newmark map (shooting): the march
carries the Newmark predictors y = (p, q) = (c0 u + c1 v + a, c2 u + v), which hold the whole state;
y_N = Phi y_0 + b (Phi the monodromy matrix, propagated as a block of 2 nf unit columns through the N
steps, b as one more column), y_0 solves (Phi - I) y_0 = -b, and the orbit at the samples is the
superposition of the kept columns. It is therefore exactly the orbit a long damped
:func:`transient_series` settles on (see docs/theory.md).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack

from flexpin.base.fourier import resample
from flexpin.errors import ModelError, SingularStiffness
from flexpin.fem.solvers import _PIVOT_TOL, SeriesResult, _singular, check_regular, cholesky_pivots_ok, static

__all__ = [
    "CholeskyFactors",
    "lower_bandwidth",
    "SeriesResult",
    "factor_and_solve",
    "quasistatic_series",
    "transient_series",
    "periodic_series",
    "march_from_rest",
    "lagrange_weights",
    "along_time",
]

Array = NDArray[np.float64]


def _stack(A: ArrayLike | None, n: int, nf: int, name: str) -> Array:
    if A is None:
        return np.zeros((1, nf, nf))
    a = cast(sp.spmatrix, A).toarray() if sp.issparse(A) else np.asarray(A, dtype=float)
    if a.ndim == 2:
        a = a[None]
    if a.ndim != 3 or a.shape[1:] != (nf, nf) or len(a) not in (1, n):
        raise ModelError(f"{name} must be (N={n}, {nf}, {nf}) or ({nf}, {nf}), got {np.shape(A)}")
    return a


def _inputs(M: ArrayLike, C: ArrayLike | None, K: ArrayLike, F: ArrayLike, period_s: float, substeps: int):
    f = np.asarray(F, dtype=float)
    if f.ndim != 2:
        raise ModelError(f"loads F must be (N, nf), got {f.shape}")
    n, nf = f.shape
    Ks, Ms, Cs = _stack(K, n, nf, "K"), _stack(M, n, nf, "M"), _stack(C, n, nf, "C")
    if not period_s > 0.0:
        raise ModelError(f"period_s must be positive, got {period_s!r}")
    if int(substeps) < 1:
        raise ModelError(f"substeps must be >= 1, got {substeps!r}")
    return f, Ks, Ms, Cs, n, nf


def lagrange_weights(nodes: ArrayLike, targets: ArrayLike, still_from: int | None = None) -> sp.csr_matrix:
    """The (len(targets), len(nodes)) weights of 4-point Lagrange interpolation in time.

    A target in [nodes[i], nodes[i + 1]] takes the nodes i - 1 .. i + 2, the stencil moved inwards at the
    ends (one-sided in the first and last intervals); with 2 or 3 nodes the interpolation is linear,
    with 1 constant. Error O(dt^4): a matrix that turns with its link (R K R^T) is interpolated without
    the transverse leak of its axial stiffness that linear interpolation makes (about EA (omega dt)^2 / 4
    of spurious tension on a link turning at omega).

    Args:
        nodes: (n,) increasing node times (any unit; targets in the same one).
        targets: (m,) times within [nodes[0], nodes[-1]].
        still_from: A node index from which the values are all equal (the arm at rest): targets at or
            after that node take its value (a stencil reaching back into the motion would make the
            rest wiggle).
    """
    x, t = np.asarray(nodes, dtype=float), np.asarray(targets, dtype=float)
    n, m = len(x), len(t)
    if n == 1:
        return sp.csr_matrix((np.ones(m), np.zeros(m, dtype=np.int64), np.arange(m + 1)), shape=(m, 1))
    i = np.clip(np.searchsorted(x, t, side="right") - 1, 0, n - 2)  # interval of each target
    width = 4 if n >= 4 else 2
    start = np.clip(i - 1, 0, n - 4) if width == 4 else i
    stencil = start[:, None] + np.arange(width)[None, :]
    xs = x[stencil]
    w = np.ones((m, width))
    for j in range(width):
        for k in range(width):
            if k != j:
                w[:, j] *= (t - xs[:, k]) / (xs[:, j] - xs[:, k])
    keep = np.ones((m, width), dtype=bool)
    if still_from is not None:  # the rest: the one node's value
        rest = i >= still_from
        stencil[rest, 0], w[rest, 0] = still_from, 1.0
        keep[rest, 1:] = False
    indptr = np.concatenate([[0], np.cumsum(keep.sum(axis=1))])
    return sp.csr_matrix((w[keep], stencil[keep], indptr), shape=(m, n))


def _interp(A: Array, n: int, s: int) -> Array:
    """Values at the ends of the n s > n steps of one period, linear in time (periodic)."""
    if len(A) == 1:
        return A
    theta = np.arange(1, s + 1) / s
    cols = np.stack([np.repeat(np.arange(n), s), np.repeat((np.arange(n) + 1) % n, s)], -1)
    vals = np.stack([np.tile(1.0 - theta, n), np.tile(theta, n)], -1)
    W = sp.csr_matrix((vals.ravel(), (np.repeat(np.arange(n * s), 2), cols.ravel())), shape=(n * s, n))
    return along_time(W, A)


def along_time(W: sp.spmatrix, A: Array) -> Array:
    """The time weights W (m, n) (:func:`lagrange_weights`) along the first axis of a stack A (n, ...)."""
    return np.asarray(W @ A.reshape(len(A), -1)).reshape((W.shape[0],) + A.shape[1:])


def _step_operators(
    Ms: Array, Cs: Array, Ks: Array, f: Array, h: float, n: int, s: int, interpolation: str = "linear"
) -> tuple[Array, int]:
    """Per step the affine map [H_M | H_C | g] = G [M | C | f] with G = (K + c2 C + c0 M)^-1 at its end.

    Returns the (n', nf, 2 nf + 1) maps and the shift: step j uses map (j + shift) % n'. With s = 1 the
    maps are those at the samples (step j ends at sample j + 1, shift 1); with s > 1 and linear
    interpolation those from the matrices interpolated to the ends of the n s steps (shift 0); with
    trigonometric interpolation the maps at the samples, interpolated to the n s step instants
    (:func:`flexpin.base.fourier.resample`, shift 1).
    """
    if interpolation not in ("linear", "trigonometric"):
        raise ModelError(f"interpolation must be 'linear' or 'trigonometric', got {interpolation!r}")
    c0, c2 = 4.0 / h**2, 2.0 / h
    if s > 1 and interpolation == "linear":
        Ms, Cs, Ks, f = (_interp(A, n, s) for A in (Ms, Cs, Ks, f))
    G = np.linalg.inv(Ks + c2 * Cs + c0 * Ms)
    count, nf = f.shape
    H = np.empty((count, nf, 2 * nf + 1))
    np.matmul(G, Ms, out=H[..., :nf])
    np.matmul(G, Cs, out=H[..., nf : 2 * nf])
    H[..., -1] = np.einsum("nij,nj->ni", np.broadcast_to(G, (count, nf, nf)), f)
    if s > 1 and interpolation == "trigonometric":
        return resample(H, n * s), 1
    return H, 1 if s == 1 else 0


def _initial_acc(Ms: Array, Cs: Array, Ks: Array, f0: Array, u0: Array, v0: Array) -> Array:
    return np.linalg.solve(Ms[0], f0 - Cs[0] @ v0 - Ks[0] @ u0)


def _states(u: Array, p: Array, q: Array, h: float) -> tuple[Array, Array, Array]:
    """u, v, a from u and the Newmark predictors p = c0 u + c1 v + a, q = c2 u + v (step h)."""
    v = q - (2.0 / h) * u
    return u, v, p - (4.0 / h**2) * u - (4.0 / h) * v


#: Up to this many kept entries (samples x 3 x nf x (2 nf + 1)) the orbit is superposed from the kept
#: monodromy columns (the seed: 1e5); beyond, it is marched once more (one column).
_KEPT_ENTRIES = 2**22


def _march(
    H: Array, shift: int, h: float, steps: int, every: int, p: Array, q: Array, w: Array
) -> tuple[Array, Array, Array]:
    """March ``steps`` Newmark steps of the maps H on the predictors (p, q) of m columns (nf, m).

    With p = c0 u + c1 v + a and q = c2 u + v, Newmark's step u' = H_j [p; q; w],
    v' = c2 (u' - u) - v, a' = c0 (u' - u) - c1 v - a becomes p' = 4 c0 u' - p - c1 q, q' = 2 c2 u' - q
    (c1 c2 = 2 c0): two matrix products a step, the second on the blocks [p; q; W; u'] of a work
    array (W: the row w, padded to nf rows with zeros). (p, q) carry the whole state: u' follows
    from them, and v = q - c2 u, a = p - c0 u - c1 v.

    Returns:
        u, p, q (k, nf, m) after every ``every``-th step (k = steps // every).
    """
    c0, c1, c2 = 4.0 / h**2, 4.0 / h, 2.0 / h
    nf, m = p.shape
    update = np.array([[-1.0, -c1, 0.0, 4.0 * c0], [0.0, -1.0, 0.0, 2.0 * c2]])  # [p'; q'] from [p; q; W; u']
    work = np.zeros((2, 4, nf, m))  # the current step and the next, alternately: p, q, W, u'
    work[0, 0], work[0, 1] = p, q
    work[:, 2, 0] = w
    pqw = [X.reshape(4 * nf, m)[: 2 * nf + 1] for X in work]
    blocks = [X.reshape(4, nf * m) for X in work]
    pq = [X.reshape(4, nf * m)[:2] for X in work]
    u_next = [X[3] for X in work]
    maps = [H[(j + shift) % len(H)] for j in range(min(steps, len(H)))]
    count = len(maps)
    kept = np.empty((steps // every, 3, nf, m))
    dot = np.dot  # (np.dot: less call overhead than np.matmul on these small products)
    for j in range(steps):
        b = j & 1
        dot(maps[j % count], pqw[b], out=u_next[b])
        dot(update, blocks[b], out=pq[1 - b])
        if (j + 1) % every == 0:
            k = kept[(j + 1) // every - 1]
            k[0], k[1], k[2] = u_next[b], work[1 - b, 0], work[1 - b, 1]
    return kept[:, 0], kept[:, 1], kept[:, 2]


def _march_still(H: Array, h: float, s: int, samples: int, p: Array, q: Array) -> tuple[Array, Array, Array]:
    """The Newmark march of one constant step map H (nf, 2 nf + 1) over ``samples`` sample intervals.

    The state y = (p, q) obeys y' = A y + b each step; s steps are one affine map (A^s, the sum of
    A^i b), so the rest of a move costs a product a sample rather than s. Exactly the steps of
    :func:`_march` (to rounding).

    Returns:
        u, p, q (samples, nf) at the ends of the sample intervals.
    """
    nf = p.size
    c0, c1, c2 = 4.0 / h**2, 4.0 / h, 2.0 / h
    Hy, hb = H[:, : 2 * nf], H[:, -1]
    eye = np.eye(nf)
    A = np.block(
        [
            [4.0 * c0 * Hy[:, :nf] - eye, 4.0 * c0 * Hy[:, nf:] - c1 * eye],
            [2.0 * c2 * Hy[:, :nf], 2.0 * c2 * Hy[:, nf:] - eye],
        ]
    )
    b = np.concatenate([4.0 * c0 * hb, 2.0 * c2 * hb])
    A_pre, b_pre = np.eye(2 * nf), np.zeros(2 * nf)  # s - 1 steps: to the step before a sample
    for _ in range(s - 1):
        A_pre, b_pre = A @ A_pre, A @ b_pre + b
    A_all, b_all = A @ A_pre, A @ b_pre + b  # s steps
    z = A_pre @ np.concatenate([p, q]) + b_pre  # the state one step before the first sample
    out = np.empty((samples, 2 * nf))
    for k in range(samples):
        out[k] = z
        z = A_all @ z + b_all
    u = out @ Hy.T + hb
    y = out @ A.T + b
    return u, y[:, :nf], y[:, nf:]


@dataclass(frozen=True)
class CholeskyFactors:
    """Lower Cholesky factors of an (N, nf, nf) stiffness stack, kept for more solves with it.

    Attributes:
        factors: One LAPACK factor per sample, or one for a single K shared by every sample: a full
            (nf, nf) array whose lower triangle is L (K_k = L L^T), or with ``banded`` L in LAPACK's
            lower band storage (kd + 1, nf).
        banded: Whether the factors are band factors (``dpbtrf``) rather than full ones (``dpotrf``).
    """

    factors: tuple[Array, ...]
    banded: bool = False

    def solve(self, f: Array, samples: Sequence[int] | None = None) -> Array:
        """K_k^-1 f_k for the rows of f (N', nf): one per sample, or per entry of ``samples``."""
        which = range(len(f)) if samples is None else samples
        out = np.empty_like(f, dtype=float)
        single = len(self.factors) == 1
        trs = lapack.dpbtrs if self.banded else lapack.dpotrs
        for row, k in enumerate(which):
            out[row] = trs(self.factors[0 if single else k], f[row], lower=1)[0]
        return out

    def solve_many(self, f: Array, sample: int) -> Array:
        """K_sample^-1 f for every row of f (m, nf): one LAPACK call with m right-hand sides."""
        trs = lapack.dpbtrs if self.banded else lapack.dpotrs
        factor = self.factors[0 if len(self.factors) == 1 else sample]
        return np.asarray(trs(factor, np.ascontiguousarray(f.T), lower=1)[0]).T


#: Samples per chunk when the band of a stack is found (bounds the temporary boolean array).
_BAND_CHUNK = 512


def lower_bandwidth(K: ArrayLike) -> int:
    """The lower bandwidth of a matrix or stack (..., nf, nf): the largest i - j with K[..., i, j] != 0.

    Every matrix of a stack counts (an entry may vanish at one sample only, e.g. a coupling term that
    goes with the sine of a link angle at zero angle).
    """
    A = np.asarray(K)
    nf = A.shape[-1]
    stack = A.reshape(-1, nf, nf)
    pattern = np.zeros((nf, nf), dtype=bool)
    for start in range(0, len(stack), _BAND_CHUNK):
        pattern |= np.any(stack[start : start + _BAND_CHUNK] != 0.0, axis=0)
    return int(_offsets(nf)[pattern].max(initial=0))


def _offsets(nf: int) -> NDArray[np.int64]:
    """(nf, nf) i - j of every entry."""
    i = np.arange(nf)
    return i[:, None] - i[None, :]


def _band_index(nf: int, kd: int) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
    """Rows, columns and validity of LAPACK's lower band storage: ab[d, j] = K[j + d, j] for j + d < nf."""
    d, j = np.arange(kd + 1)[:, None], np.arange(nf)[None, :]
    inside = j + d < nf
    rows = np.where(inside, j + d, j)
    return rows, np.broadcast_to(j, rows.shape).copy(), inside


def _band_storage(K: Array, kd: int) -> Array:
    """(..., kd + 1, nf) lower band storage of the symmetric (..., nf, nf) K of lower bandwidth ``kd``."""
    rows, cols, inside = _band_index(K.shape[-1], kd)
    return np.where(inside, K[..., rows, cols], 0.0)


def factor_and_solve(
    K: Array | sp.spmatrix, F: ArrayLike, dof_names: Sequence[str] | None = None
) -> tuple[Array, CholeskyFactors | None]:
    """Solve K(t_k) u_k = f_k at every sample and keep the Cholesky factors for more solves.

    Args:
        K: (N, nf, nf) stack, or one (nf, nf) matrix for every sample.
        F: (N, nf) loads.
        dof_names: Names of the free dofs for the error message of a singular K.

    Returns:
        u (N, nf), and the factors of the (N, nf, nf) stack (``None`` for a single (nf, nf) K, or when
        a K is indefinite but regular and was solved by LU).

    Raises:
        SingularStiffness: a K leaves a mechanism (the dofs it moves are named).
    """
    f = np.asarray(F, dtype=float)
    if f.ndim != 2:
        raise ModelError(f"quasistatic_series: loads F must be (N, nf), got {f.shape}")
    if sp.issparse(K) or np.ndim(K) == 2:
        if K.shape[0] != f.shape[1]:
            raise ModelError(f"quasistatic_series: K is {K.shape}, loads are {f.shape}")
        return static(K, f.T, dof_names).T, None
    Ks = _stack(K, len(f), f.shape[1], "quasistatic_series: K")
    solved = _cholesky_solves(Ks, f)
    if solved is not None:
        return solved
    # a (near-)singular or indefinite K: name a mechanism, else solve the indefinite K
    for k in range(len(Ks)):
        check_regular(Ks[k], dof_names, where=f"quasistatic_series (sample {k})")
    return np.linalg.solve(Ks, f[..., None])[..., 0], None


def quasistatic_series(
    K: Array | sp.spmatrix, F: ArrayLike, dof_names: Sequence[str] | None = None
) -> SeriesResult:
    """Solve K(t_k) u_k = f_k at every sample (inertia already in the loads, no dynamics).

    Args:
        K: (N, nf, nf) stack, or one (nf, nf) matrix for every sample.
        F: (N, nf) loads.
        dof_names: Names of the free dofs for the error message of a singular K.

    Returns:
        u at the samples (time_s = sample index; v, a are ``None``).
    """
    u, _ = factor_and_solve(K, F, dof_names)
    return SeriesResult(np.arange(len(u), dtype=float), u)


def _check_restrained(K0: Array) -> None:
    """Raise :class:`SingularStiffness` when the stiffness at t_0 leaves a mechanism.

    A symmetric K must be positive definite. A non-symmetric one (K + G with a co-rotational damping
    term G) need not be: G's symmetric part scales with the axial stiffness and may exceed the
    bending stiffness without any instability, so only singularity (an LU pivot below 1e-11) counts
    there. Both tests run on the Jacobi-scaled ``D K D`` (``D = diag(K)^-1/2``, unit diagonal): a
    reduced system on an M-orthonormal basis has a diagonal of omega^2 spanning twelve decades or more
    on a fine mesh (1e5 to 6e16 at 150 elements a link), and a pivot bound relative to the largest
    diagonal would call its lowest, well-determined mode a mechanism.
    """
    scale = float(np.abs(K0).max(initial=0.0))
    diagonal = np.abs(np.diagonal(K0))
    if not np.all(diagonal > 0.0) or not np.all(np.isfinite(K0)):
        raise _singular(0.5 * (K0 + K0.T), None, "periodic_series")  # names the dofs it moves
    d = 1.0 / np.sqrt(diagonal)
    scaled = K0 * d[:, None] * d[None, :]
    if float(np.abs(K0 - K0.T).max(initial=0.0)) <= 1e-12 * scale:
        try:
            check_regular(0.5 * (scaled + scaled.T), where="periodic_series")
        except SingularStiffness:
            raise _singular(0.5 * (K0 + K0.T), None, "periodic_series") from None
        return
    lu, _ = sla.lu_factor(scaled, check_finite=True)
    if np.abs(np.diagonal(lu)).min() <= _PIVOT_TOL:
        raise _singular(0.5 * (K0 + K0.T), None, "periodic_series")  # names the dofs it moves


def _cholesky_solves(Ks: Array, f: Array) -> tuple[Array, CholeskyFactors] | None:
    """u_k = K_k^-1 f_k by LAPACK posv or, for a narrow band, pbsv (factor and solve in one call).

    Returns u and the factors, or ``None`` when a K is not positive definite or a pivot is below
    1e-11 of its largest diagonal. The loop only calls LAPACK (numpy's batched ``cholesky`` +
    ``solve`` copies every matrix and solves by LU; ``docs/performance.md`` compares them). A beam
    chain numbered along the arm has a lower bandwidth of one element's dofs less one (5 planar, 11
    spatial): its band factor costs nf kd^2 instead of nf^3 / 3 flops.
    """
    single, nf = len(Ks) == 1, Ks.shape[-1]
    kd = lower_bandwidth(Ks)
    banded = 3 * (kd + 1) <= nf
    mats = _band_storage(Ks, kd) if banded else Ks
    sv = lapack.dpbsv if banded else lapack.dposv
    u = np.empty_like(f)
    factors = []
    for k in range(len(Ks)):
        c, x, info = sv(mats[k], f.T if single else f[k], lower=1)
        if info != 0:
            return None
        factors.append(c)
        u[slice(None) if single else k] = x.T
    diagonal = np.array([c[0] if banded else np.diagonal(c) for c in factors])
    if not np.all(cholesky_pivots_ok(diagonal, Ks)):
        return None
    return u, CholeskyFactors(tuple(factors), banded)


def transient_series(
    M: ArrayLike,
    C: ArrayLike | None,
    K: ArrayLike,
    F: ArrayLike,
    period_s: float,
    cycles: int,
    u0: ArrayLike | None = None,
    v0: ArrayLike | None = None,
    substeps: int = 1,
    interpolation: str = "linear",
) -> SeriesResult:
    """Newmark average acceleration through ``cycles`` periods of the sampled periodic system.

    Args:
        M: (N, nf, nf) mass stack at t_k = k T / N, or one (nf, nf) matrix.
        C: Damping, same shapes, or ``None``.
        K: Stiffness, same shapes.
        F: (N, nf) loads at the samples.
        period_s: T [s].
        cycles: Number of periods to march.
        u0: (nf,) displacement at t = 0 (default 0); a_0 from equilibrium.
        v0: (nf,) velocity at t = 0 (default 0).
        substeps: Newmark steps per sample interval.
        interpolation: Between samples, ``"linear"``: matrices and loads linear in time;
            ``"trigonometric"``: the step maps interpolated trigonometrically (exact for smooth
            periodic data resolved by the samples, see :func:`flexpin.base.fourier.spectral_tail`).

    Returns:
        u, v, a at the sample instants of every cycle: (cycles N, nf), t = 0 .. (cycles N - 1) T / N.
    """
    f, Ks, Ms, Cs, n, nf = _inputs(M, C, K, F, period_s, substeps)
    if int(cycles) < 1:
        raise ModelError(f"transient_series: cycles must be >= 1, got {cycles!r}")
    s = int(substeps)
    h = period_s / (n * s)
    u = np.zeros(nf) if u0 is None else np.asarray(u0, dtype=float).reshape(nf)
    v = np.zeros(nf) if v0 is None else np.asarray(v0, dtype=float).reshape(nf)
    a = _initial_acc(Ms, Cs, Ks, f[0], u, v)
    c0, c1, c2 = 4.0 / h**2, 4.0 / h, 2.0 / h
    p, q = c0 * u + c1 * v + a, c2 * u + v
    H, shift = _step_operators(Ms, Cs, Ks, f, h, n, s, interpolation)
    total = int(cycles) * n
    U, P, Q = _march(H, shift, h, (total - 1) * s, s, p[:, None], q[:, None], np.ones(1))
    U, P, Q = (np.concatenate([x[None], X[..., 0]]) for x, X in ((u, U), (p, P), (q, Q)))
    return SeriesResult(np.arange(total) * period_s / n, *_states(U, P, Q, h))


def periodic_series(
    M: ArrayLike,
    C: ArrayLike | None,
    K: ArrayLike,
    F: ArrayLike,
    period_s: float,
    substeps: int = 1,
    interpolation: str = "linear",
) -> SeriesResult:
    """Steady periodic response of the sampled time-periodic system by shooting on the Newmark map.

    Args:
        M: (N, nf, nf) mass stack at t_k = k T / N, or one (nf, nf) matrix.
        C: Damping, same shapes, or ``None`` (then no unique orbit at a resonance).
        K: Stiffness, same shapes.
        F: (N, nf) loads at the samples.
        period_s: T [s].
        substeps: Newmark steps per sample interval.
        interpolation: Between samples, ``"linear"`` or ``"trigonometric"`` as for
            :func:`transient_series`.

    Returns:
        u, v, a at the N samples of the periodic orbit.

    Raises:
        ModelError: the monodromy has an eigenvalue 1 (an undamped resonance): no unique orbit.
    """
    f, Ks, Ms, Cs, n, nf = _inputs(M, C, K, F, period_s, substeps)
    _check_restrained(Ks[0])
    s = int(substeps)
    h = period_s / (n * s)
    H, shift = _step_operators(Ms, Cs, Ks, f, h, n, s, interpolation)
    # one march of 2 nf + 1 columns: the unit predictor states y = (p, q) and last the loads from y = 0,
    # kept at the samples when that is small (else only at the end, and the orbit marched once more)
    columns = np.eye(2 * nf, 2 * nf + 1)
    load = np.zeros(2 * nf + 1)
    load[-1] = 1.0
    superpose = n * 3 * nf * (2 * nf + 1) <= _KEPT_ENTRIES
    U, P, Q = _march(H, shift, h, n * s, s if superpose else n * s, columns[:nf], columns[nf:], load)
    end = np.concatenate([P[-1], Q[-1]], axis=0)  # y_N = Phi y_0 + b
    Phi, b = end[:, :-1], end[:, -1]
    try:
        y = sla.lu_solve(sla.lu_factor(Phi - np.eye(2 * nf), check_finite=True), -b)
    except (np.linalg.LinAlgError, ValueError):
        y = np.full(2 * nf, np.nan)
    if not np.all(np.isfinite(y)):
        raise ModelError("periodic_series: the one-period map has an eigenvalue 1 (undamped resonance)")
    # the orbit at the samples (sample 0 is sample N): the kept columns superposed, (p, q) columns
    # keeping every state of the size of the orbit's (unit (u, v) columns would start with the stiff
    # directions' accelerations K/M and lose their digits in the sum); or the orbit marched from y_0
    y1 = np.append(y, 1.0)
    if not superpose:
        U, P, Q = _march(H, shift, h, n * s, s, y[:nf, None], y[nf:, None], np.ones(1))
        y1 = np.ones(1)
    u, p, q = (np.roll(X @ y1, 1, axis=0) for X in (U, P, Q))
    return SeriesResult(np.arange(n) * period_s / n, *_states(u, p, q, h))


#: A move's march forms the step maps of this many steps at a time (about 2 MB for a reduced model of
#: 12 coordinates), whatever the number of steps.
MARCH_CHUNK_STEPS = 4096


def _march_pieces(intervals: int, s: int) -> Iterator[tuple[int, int, int]]:
    """The march's pieces of at most :data:`MARCH_CHUNK_STEPS` steps: (first, end, kept every) each.

    ``intervals`` sample intervals of ``s`` steps each: whole intervals are grouped into a piece when
    they fit; a longer interval is split into nearly equal pieces, of which only the last ends at a
    sample.
    """
    if s <= MARCH_CHUNK_STEPS:
        group = MARCH_CHUNK_STEPS // s
        for first in range(0, intervals, group):
            yield first * s, min(intervals, first + group) * s, s
        return
    cuts = np.linspace(0, s, -(-s // MARCH_CHUNK_STEPS) + 1).round().astype(int)
    for j in range(intervals):
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            yield j * s + int(a), j * s + int(b), int(b - a)


def march_from_rest(
    M: ArrayLike,
    C: ArrayLike | None,
    K: ArrayLike,
    F: ArrayLike,
    step_s: float,
    u0: ArrayLike | None = None,
    substeps: int = 1,
    nodes: ArrayLike | None = None,
    still_from: int | None = None,
) -> SeriesResult:
    """Newmark average acceleration once over the samples of a motion that is not periodic (a move).

    The matrices are given at node samples, the loads at every sample t_k = k ``step_s``. Each step's
    map [G M | G C] (G = (K + c2 C + c0 M)^-1) is formed at the nodes, one inversion a node, and
    interpolated to the step ends by 4-point Lagrange interpolation (:func:`lagrange_weights`): the
    matrices turn with the links, and linear interpolation would leak a fast-turning slender link's
    axial stiffness into its bending. The load term G f is formed at the samples (G interpolated there)
    and is linear in time between them, so a kink of the loads at a sample stays a kink.

    Args:
        M: (n_nodes, nf, nf) mass at the nodes, or one (nf, nf) matrix.
        C: Damping, same shapes, or ``None``.
        K: Stiffness, same shapes.
        F: (N, nf) loads at the samples.
        step_s: The sample interval [s].
        u0: (nf,) displacement at t = 0 (default 0), at rest; a_0 from equilibrium.
        substeps: Newmark steps per sample interval.
        nodes: (n_nodes,) increasing sample indices of the matrices, 0 first and N - 1 last (default
            every sample).
        still_from: The index (into ``nodes``) of a node from which the matrices stay those of a rest;
            between the nodes after it they are constant.

    Returns:
        u, v, a at the N samples, t = 0 .. (N - 1) ``step_s``.
    """
    f = np.asarray(F, dtype=float)
    if f.ndim != 2 or len(f) < 2:
        raise ModelError(f"march_from_rest: loads F must be (N >= 2, nf), got {f.shape}")
    n, nf = f.shape
    at = np.arange(n) if nodes is None else np.asarray(nodes)
    count = len(at)
    if at.ndim != 1 or at[0] != 0 or at[-1] != n - 1 or np.any(np.diff(at) <= 0):
        raise ModelError(f"march_from_rest: nodes must increase from sample 0 to sample {n - 1}")
    Ks, Ms, Cs = (_stack(A, count, nf, f"march_from_rest: {k}") for A, k in ((K, "K"), (M, "M"), (C, "C")))
    if not step_s > 0.0 or int(substeps) < 1:
        raise ModelError(
            f"march_from_rest: step_s > 0 and substeps >= 1 needed, got {step_s!r}, {substeps!r}"
        )
    s = int(substeps)
    h = step_s / s
    c0, c1, c2 = 4.0 / h**2, 4.0 / h, 2.0 / h
    u = np.zeros(nf) if u0 is None else np.asarray(u0, dtype=float).reshape(nf)
    v = np.zeros(nf)
    a = _initial_acc(Ms, Cs, Ks, f[0], u, v)
    G = cast(Array, np.linalg.inv(Ks + c2 * Cs + c0 * Ms))
    maps = np.concatenate(np.broadcast_arrays(G @ Ms, G @ Cs), axis=2)
    node_at = at if len(maps) > 1 else at[:1]
    G_samples = along_time(lagrange_weights(node_at, np.arange(n), still_from), G)
    g = np.einsum("nij,nj->ni", G_samples, f)
    # the final rest (matrices and loads constant from sample `rest` on) is marched a sample at a time
    rest = n - 1
    if still_from is not None and len(maps) > 1 and np.all(f[at[still_from] :] == f[-1]):
        rest = int(at[still_from])
    p, q = c0 * u + c1 * v + a, c2 * u + v
    U, P, Q = [u[None]], [p[None]], [q[None]]
    state = p[:, None], q[:, None]  # (p, q) at the end of the last piece
    for lo, hi, every in _march_pieces(rest, s):  # a piece of steps at a time: bounded memory
        index = np.arange(lo + 1, hi + 1)  # the steps' ends, in steps from t = 0
        k = (index - 1) // s  # the sample interval [k, k + 1] each lies in, and where in it
        theta = ((index - k * s) / s)[:, None]
        H = np.empty((len(index), nf, 2 * nf + 1))
        H[..., : 2 * nf] = along_time(lagrange_weights(node_at, index / s, still_from), maps)
        H[..., -1] = (1.0 - theta) * g[k] + theta * g[k + 1]
        kept = _march(H, 0, h, len(index), every, *state, np.ones(1))
        state = kept[1][-1], kept[2][-1]
        if hi % s == 0:  # the piece ends at a sample: its samples' states are output
            for out, X in zip((U, P, Q), kept, strict=True):
                out.append(X[..., 0])
    U, P, Q = (np.concatenate(X) for X in (U, P, Q))
    if rest < n - 1:
        held = np.concatenate([maps[still_from], g[-1, :, None]], axis=1)  # rest < n - 1: still_from set
        tail = _march_still(held, h, s, n - 1 - rest, P[-1], Q[-1])
        U, P, Q = (np.concatenate([X, T]) for X, T in zip((U, P, Q), tail, strict=True))
    u, v, a = _states(cast(Array, U), cast(Array, P), cast(Array, Q), h)
    return SeriesResult(step_s * np.arange(n, dtype=np.float64), u, v, a)
