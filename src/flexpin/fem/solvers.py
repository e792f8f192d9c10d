"""Solvers for constant matrices: static, modes, buckling, damping, periodic (FFT), Newmark transient.

Governing equation M u'' + C u' + K u = f(t) on the free dofs. ``K``, ``M``, ``C`` may be scipy sparse
or dense numpy arrays. A singular K (a mechanism) raises :class:`~flexpin.errors.SingularStiffness`
naming the dofs that move freely.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack

from flexpin.base.arrays import readonly
from flexpin.errors import ModelError, SingularStiffness

__all__ = [
    "SeriesResult",
    "static",
    "modes",
    "frequencies",
    "buckling",
    "stiffness_proportional",
    "rayleigh",
    "periodic",
    "newmark",
    "check_regular",
    "cholesky_pivots_ok",
]

Array = NDArray[np.float64]
_PIVOT_TOL = 1e-11
_DENSE_LIMIT = 2000


def _ro(a: ArrayLike | None) -> Array | None:
    return None if a is None else readonly(a)


@dataclass(frozen=True)
class SeriesResult:
    """Displacements, velocities and accelerations at sampled instants (time-major, free dofs).

    Attributes:
        time_s: (N,) instants [s].
        u: (N, nf) displacements [m, rad].
        v: (N, nf) velocities [m/s, rad/s], or ``None`` (quasi-static).
        a: (N, nf) accelerations [m/s^2, rad/s^2], or ``None`` (quasi-static).
    """

    time_s: Array
    u: Array
    v: Array | None = None
    a: Array | None = None

    def __post_init__(self) -> None:
        u = _ro(self.u)
        t = _ro(self.time_s)
        if u is None or u.ndim != 2 or t is None or t.shape != (u.shape[0],):
            raise ModelError(f"SeriesResult: u must be (N, nf) with time_s (N,), got {np.shape(self.u)}")
        object.__setattr__(self, "u", u)
        object.__setattr__(self, "time_s", t)
        for name in ("v", "a"):
            value = _ro(getattr(self, name))
            if value is not None and value.shape != u.shape:
                raise ModelError(f"SeriesResult: {name} must be {u.shape}, got {value.shape}")
            object.__setattr__(self, name, value)

    def last(self, count: int) -> SeriesResult:
        """The last ``count`` samples (e.g. the last period of a transient)."""
        sl = slice(len(self.time_s) - count, None)
        pick = None if self.v is None else self.v[sl]
        acc = None if self.a is None else self.a[sl]
        return SeriesResult(self.time_s[sl], self.u[sl], pick, acc)

    def __repr__(self) -> str:
        return f"SeriesResult(N={self.u.shape[0]}, nf={self.u.shape[1]})"


def _dense(A: ArrayLike | sp.spmatrix) -> Array:
    return cast(sp.spmatrix, A).toarray() if sp.issparse(A) else np.asarray(A, dtype=float)


def _mechanism_dofs(K: Array, names: Sequence[str] | None, count: int = 12) -> tuple[list[str], bool]:
    """The dofs of K's lowest (near-null or negative) directions, and whether K has a negative one."""
    d = np.sqrt(np.maximum(np.abs(np.diag(K)), 1e-300))
    w, v = np.linalg.eigh(K / d[:, None] / d[None, :])
    negative = bool(len(w)) and w.min() < -1e-9 * abs(w).max()
    if not len(w):
        null = v
    elif negative:
        null = v[:, w < 0.0]
    else:
        null = v[:, w < max(1e-9 * abs(w).max(), w.min() * 1.0001 + 1e-300)]
    if null.shape[1] == 0:
        null = v[:, :1]
    weight = np.abs(null).max(axis=1)
    picked = np.flatnonzero(weight > 0.3 * weight.max())[:count]
    return [names[i] if names is not None else f"dof {i}" for i in picked], negative


def _singular(K: Array, names: Sequence[str] | None, where: str) -> SingularStiffness:
    dofs, negative = _mechanism_dofs(K, names) if K.shape[0] <= _DENSE_LIMIT else ([], False)
    listed = ", ".join(dofs) or "unknown dofs"
    if negative:
        err = SingularStiffness(
            f"{where}: the stiffness matrix is not positive definite (negative stiffness in {listed}): "
            "compressive axial forces beyond a buckling load (analysis.geometric_stiffness: slow the "
            "motion or stiffen the links) or a negative spring stiffness"
        )
    else:
        err = SingularStiffness(
            f"{where}: the stiffness matrix is singular (the structure is a mechanism); free motion in "
            f"{listed}; clamp a node, add supports or stiffen the joints"
        )
    err.dofs = tuple(dofs)  # type: ignore[attr-defined]
    return err


def cholesky_pivots_ok(factor_diagonal: ArrayLike, K: ArrayLike) -> NDArray[np.bool_] | bool:
    """Whether the Cholesky factor's diagonal (..., nf) shows K (..., nf, nf) regular.

    The bound every regularity check here uses: min_i L_ii^2 / K_ii > 1e-11 (per matrix of a stack), the
    pivot bound of the Jacobi-scaled ``D K D`` (``D = diag(K)^-1/2``): it does not depend on the units
    of the dofs, so a very stiff joint next to a slender beam, or a very thin section, is no false
    mechanism; a dof that nothing restrains still has a pivot of round-off size.
    """
    d, k = np.asarray(factor_diagonal), np.asarray(K)
    diagonal = np.abs(np.diagonal(k, axis1=-2, axis2=-1))
    with np.errstate(divide="ignore", invalid="ignore"):
        relative = np.where(diagonal > 0.0, d**2 / np.where(diagonal > 0.0, diagonal, 1.0), 0.0)
    ok = relative.min(axis=-1) > _PIVOT_TOL
    return bool(ok) if ok.ndim == 0 else ok


def check_regular(K: ArrayLike, names: Sequence[str] | None = None, where: str = "static") -> None:
    """Raise :class:`SingularStiffness` unless the dense symmetric K is positive definite.

    The test is Cholesky with a pivot bound (:func:`cholesky_pivots_ok`).
    """
    Kd = _dense(K)
    try:
        L = np.linalg.cholesky(Kd)
    except np.linalg.LinAlgError:
        raise _singular(Kd, names, where) from None
    if not cholesky_pivots_ok(np.diag(L), Kd):
        raise _singular(Kd, names, where)


def _check_f(F: ArrayLike, nf: int, where: str, rows: int | None = None) -> Array:
    f = np.asarray(F, dtype=float)
    ok = f.ndim == 2 and f.shape[1] == nf and (rows is None or f.shape[0] == rows)
    if not ok:
        expect = f"({rows if rows is not None else 'N'}, {nf})"
        raise ModelError(f"{where}: loads must have shape {expect}, got {f.shape}")
    return f


def static(K: Array | sp.spmatrix, F: ArrayLike, dof_names: Sequence[str] | None = None) -> Array:
    """Solve K u = F for one or many load cases with one factorization.

    Args:
        K: (nf, nf) stiffness, sparse or dense, symmetric.
        F: (nf,) or (nf, nloads) loads [N, N m].
        dof_names: Names of the free dofs, used in the error message of a singular K.

    Returns:
        u with the shape of F [m, rad].

    Raises:
        SingularStiffness: K is singular; the message names the dofs of the mechanism.
        ModelError: F has the wrong shape.
    """
    nf = K.shape[0]
    f = np.asarray(F, dtype=float)
    if f.ndim not in (1, 2) or f.shape[0] != nf:
        raise ModelError(f"static: loads must have shape ({nf},) or ({nf}, nloads), got {f.shape}")
    if sp.issparse(K):
        try:
            lu = spla.splu(sp.csc_matrix(K))
        except RuntimeError:
            raise _singular(_dense(K), dof_names, "static") from None
        pivots = np.abs(lu.U.diagonal())
        if pivots.min() <= _PIVOT_TOL * np.abs(K.diagonal()).max():
            raise _singular(_dense(K), dof_names, "static")
        return lu.solve(f)
    Kd = np.asarray(K, dtype=float)
    check_regular(Kd, dof_names)
    return sla.cho_solve(sla.cho_factor(Kd), f)


def modes(K: Array | sp.spmatrix, M: ArrayLike | sp.spmatrix, count: int) -> tuple[Array, Array]:
    """Natural frequencies and mass-normalised shapes of K phi = omega^2 M phi.

    Args:
        K: (nf, nf) stiffness.
        M: (nf, nf) mass, positive definite.
        count: Number of lowest modes.

    Returns:
        (frequencies_hz (count,), shapes (nf, count)) with shapes^T M shapes = I.
    """
    w2, phi = _lowest(K, M, count, vectors=True)
    return _hz(w2), cast(Array, phi)


def frequencies(K: Array | sp.spmatrix, M: ArrayLike | sp.spmatrix, count: int) -> Array:
    """The ``count`` lowest natural frequencies [Hz] of K phi = omega^2 M phi, without the shapes."""
    return _hz(_lowest(K, M, count, vectors=False)[0])


def _hz(w2: Array) -> Array:
    return np.sqrt(np.maximum(w2, 0.0)) / (2.0 * np.pi)


def _lowest(
    K: Array | sp.spmatrix, M: ArrayLike | sp.spmatrix, count: int, vectors: bool
) -> tuple[Array, Array | None]:
    """The ``count`` lowest eigenvalues omega^2 (and shapes) of K phi = omega^2 M phi."""
    nf = K.shape[0]
    if not 1 <= int(count) <= nf:
        raise ModelError(f"modes: count must lie in [1, {nf}], got {count!r}")
    if nf > _DENSE_LIMIT:
        w2, phi = spla.eigsh(sp.csc_matrix(K), k=int(count), M=sp.csc_matrix(M), sigma=-1.0)
        order = np.argsort(w2)
        return w2[order], phi[:, order]
    Kd, Md = _dense(K), _dense(M)
    if not (np.isfinite(Kd).all() and np.isfinite(Md).all()):
        raise ModelError("modes: the stiffness or mass matrix has non-finite entries")
    # LAPACK sygvx called directly: scipy's eigh adds a third of its time for these sizes (24-96 dofs)
    w2, phi, found, _, info = lapack.dsygvx(
        Kd, Md, itype=1, jobz="V" if vectors else "N", range="I", il=1, iu=int(count), lwork=_gvx_lwork(nf)
    )
    if info > nf:
        raise ModelError(f"modes: the mass matrix is not positive definite (its leading minor {info - nf})")
    if info != 0:
        raise ModelError(f"modes: LAPACK sygvx did not converge ({info} eigenvectors)")
    return w2[:found], phi[:, :found] if vectors else None


def _gvx_lwork(nf: int) -> int:
    return int(lapack.dsygvx_lwork(nf)[0])


def buckling(K: ArrayLike | sp.spmatrix, K_G: ArrayLike | sp.spmatrix, count: int = 1) -> tuple[Array, Array]:
    """Buckling load factors lambda with (K + lambda K_G) phi = 0 (K_G from the reference loads).

    Solved as -K_G phi = mu K phi (K positive definite), lambda = 1 / mu for the largest mu > 0.

    Args:
        K: (nf, nf) elastic stiffness.
        K_G: (nf, nf) geometric stiffness of the reference axial forces.
        count: Number of lowest positive factors.

    Returns:
        (factors (count,), shapes (nf, count)).
    """
    Kd, Gd = _dense(K), _dense(K_G)
    check_regular(Kd, where="buckling")
    mu, phi = sla.eigh(-Gd, Kd)
    order = np.argsort(-mu)
    mu, phi = mu[order], phi[:, order]
    positive = mu > 1e-14 * max(abs(mu).max(), 1e-300)
    if positive.sum() < count:
        raise ModelError(f"buckling: only {int(positive.sum())} positive load factors, asked {count}")
    return 1.0 / mu[:count], phi[:, :count]


def _first_sample(A: Array | sp.spmatrix) -> Array | sp.spmatrix:
    """A matrix itself, or the first matrix of an (N, nf, nf) stack."""
    return A if sp.issparse(A) or np.ndim(A) == 2 else np.asarray(A)[0]


def stiffness_proportional(
    K: Array | sp.spmatrix, M: ArrayLike, ratio: float, frequency_hz: float | None = None
) -> Array | sp.spmatrix:
    """Stiffness-proportional damping C = beta K with beta = 2 zeta / omega_1.

    Args:
        K: (nf, nf) or a stack (N, nf, nf) (omega_1 from the first sample).
        M: Mass of the same shape.
        ratio: zeta of the first mode (>= 0).
        frequency_hz: omega_1 / 2 pi; computed from (K, M) if omitted.

    Returns:
        C with the type and shape of K.
    """
    if not np.isfinite(ratio) or ratio < 0.0:
        raise ModelError(f"stiffness_proportional: ratio must be >= 0, got {ratio!r}")
    if frequency_hz is None:
        k0, m0 = _first_sample(K), _first_sample(M)
        frequency_hz = float(modes(k0, m0, 1)[0][0])
    beta = 2.0 * ratio / (2.0 * np.pi * frequency_hz)
    return beta * K


def rayleigh(
    K: Array | sp.spmatrix,
    M: Array | sp.spmatrix,
    ratio: float,
    frequencies_hz: tuple[float, float] | None = None,
) -> Array | sp.spmatrix:
    """Rayleigh damping C = a M + b K with ratio zeta at two frequencies (default: the first two modes).

    a = 2 zeta w1 w2 / (w1 + w2), b = 2 zeta / (w1 + w2).

    Args:
        K: (nf, nf) stiffness (or a stack, first sample used for the modes).
        M: Mass of the same shape.
        ratio: zeta at both frequencies.
        frequencies_hz: (f1, f2); the first two natural frequencies if omitted.

    Returns:
        C with the type and shape of K.
    """
    if not np.isfinite(ratio) or ratio < 0.0:
        raise ModelError(f"rayleigh: ratio must be >= 0, got {ratio!r}")
    if frequencies_hz is None:
        k0, m0 = _first_sample(K), _first_sample(M)
        f = modes(k0, m0, 2)[0]
        frequencies_hz = (float(f[0]), float(f[1]))
    w1, w2 = (2.0 * np.pi * f for f in frequencies_hz)
    return (2.0 * ratio * w1 * w2 / (w1 + w2)) * M + (2.0 * ratio / (w1 + w2)) * K


def periodic(
    K: ArrayLike,
    M: ArrayLike,
    C: ArrayLike | None,
    F: ArrayLike,
    period_s: float,
    scheme: str = "harmonic",
) -> SeriesResult:
    """Steady periodic response of constant matrices to loads sampled at t_k = k T / N.

    F_k = FFT(f); (K + s_k C + s_k^2 M) U_k = F_k per harmonic; u = IFFT(U). ``scheme="harmonic"``
    uses s_k = i w_k (exact for the trigonometric interpolant of the loads); ``scheme="newmark"`` uses
    the frequency of the average-acceleration map, s_k = (2 i / h) tan(w_k h / 2), h = T / N, which is
    exactly the periodic orbit of :func:`newmark` with step h (the Nyquist harmonic of u is then 0).

    Args:
        K: (nf, nf) stiffness.
        M: (nf, nf) mass.
        C: (nf, nf) damping, or ``None``.
        F: (N, nf) loads at the samples [N, N m].
        period_s: T [s].
        scheme: ``"harmonic"`` or ``"newmark"``.

    Returns:
        u, v, a at the N samples.
    """
    if scheme not in ("harmonic", "newmark"):
        raise ModelError(f"periodic: scheme must be 'harmonic' or 'newmark', got {scheme!r}")
    if not period_s > 0.0:
        raise ModelError(f"periodic: period_s must be positive, got {period_s!r}")
    Kd, Md = _dense(K), _dense(M)
    nf = Kd.shape[0]
    Cd = np.zeros_like(Kd) if C is None else _dense(C)
    f = _check_f(F, nf, "periodic")
    n = len(f)
    check_regular(Kd, where="periodic")
    h = period_s / n
    k = np.arange(n // 2 + 1)
    w = 2.0 * np.pi * k / period_s
    nyquist = (n % 2 == 0) & (k == n // 2)
    if scheme == "harmonic":
        s = 1j * w
    else:
        s = np.where(nyquist, 0.0, 2j / h * np.tan(np.where(nyquist, 0.0, w * h / 2.0)))
    Fk = np.fft.rfft(f, axis=0)
    A = Kd[None] + s[:, None, None] * Cd[None] + (s**2)[:, None, None] * Md[None]
    Uk = np.linalg.solve(A, Fk[..., None])[..., 0]
    Vk, Ak = s[:, None] * Uk, (s**2)[:, None] * Uk
    if scheme == "newmark" and nyquist.any():
        Uk[nyquist] = 0.0
        Vk[nyquist] = 0.0
        Ak[nyquist] = np.linalg.solve(Md, Fk[nyquist].T).T
    back = lambda X: np.fft.irfft(X, n=n, axis=0)  # noqa: E731
    return SeriesResult(np.arange(n, dtype=float) * h, back(Uk), back(Vk), back(Ak))


def newmark(
    K: ArrayLike,
    M: ArrayLike,
    C: ArrayLike | None,
    F: ArrayLike,
    dt_s: float,
    u0: ArrayLike | None = None,
    v0: ArrayLike | None = None,
) -> SeriesResult:
    """Newmark average acceleration (gamma = 1/2, beta = 1/4) with constant matrices, one factorization.

    (K + 2/h C + 4/h^2 M) u_{n+1} = f_{n+1} + M (4/h^2 u_n + 4/h v_n + a_n) + C (2/h u_n + v_n),
    v_{n+1} = 2/h (u_{n+1} - u_n) - v_n, a_{n+1} = 4/h^2 (u_{n+1} - u_n) - 4/h v_n - a_n.

    Args:
        K: (nf, nf) stiffness.
        M: (nf, nf) mass.
        C: (nf, nf) damping, or ``None``.
        F: (steps + 1, nf) loads at t_n = n h.
        dt_s: h [s].
        u0: (nf,) initial displacement (default 0).
        v0: (nf,) initial velocity (default 0).

    Returns:
        u, v, a at the steps + 1 instants.
    """
    if not dt_s > 0.0:
        raise ModelError(f"newmark: dt_s must be positive, got {dt_s!r}")
    Kd, Md = _dense(K), _dense(M)
    nf = Kd.shape[0]
    Cd = np.zeros_like(Kd) if C is None else _dense(C)
    f = _check_f(F, nf, "newmark")
    u = np.zeros((len(f), nf))
    v = np.zeros_like(u)
    a = np.zeros_like(u)
    u[0] = 0.0 if u0 is None else np.asarray(u0, dtype=float)
    v[0] = 0.0 if v0 is None else np.asarray(v0, dtype=float)
    a[0] = np.linalg.solve(Md, f[0] - Cd @ v[0] - Kd @ u[0])
    h = float(dt_s)
    c0, c1, c2 = 4.0 / h**2, 4.0 / h, 2.0 / h
    factor = sla.lu_factor(Kd + c2 * Cd + c0 * Md)
    for n in range(len(f) - 1):
        rhs = f[n + 1] + Md @ (c0 * u[n] + c1 * v[n] + a[n]) + Cd @ (c2 * u[n] + v[n])
        u[n + 1] = sla.lu_solve(factor, rhs)
        v[n + 1] = c2 * (u[n + 1] - u[n]) - v[n]
        a[n + 1] = c0 * (u[n + 1] - u[n]) - c1 * v[n] - a[n]
    return SeriesResult(np.arange(len(f), dtype=float) * h, u, v, a)
