"""Two-node frame elements in their own frame: stiffness, mass, geometric stiffness, consistent loads.

Euler-Bernoulli (optionally Timoshenko) beam of length L along its local x axis. DOF order per node:
spatial ``[ux, uy, uz, rx, ry, rz]`` (12 per element), planar ``[ux, uy, rz]`` (6 per element), planar
bending about z uses ``iz_m4``. Transverse fields use the cubic Hermite functions of xi = x / L::

    v(x) = H1 v1 + H2 rz1 + H3 v2 + H4 rz2,   rz = dv/dx          (bending in x-y, EI = E Iz)
    w(x) = H1 w1 - H2 ry1 + H3 w2 - H4 ry2,   ry = -dw/dx         (bending in x-z, EI = E Iy)

The element equation is ``k_e u_e = f_e + (end forces)``; ``u_local = T u_global`` with
``T = blockdiag(R^T, ...)`` and R the 3x3 matrix whose columns are the local axes in the global frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexpin.base.checks import number
from flexpin.errors import ModelError

__all__ = [
    "BeamProperties",
    "stiffness_local",
    "mass_local",
    "geometric_stiffness_local",
    "distributed_load_local",
    "point_load_local",
    "linear_load_maps",
    "shear_factor_rectangle",
    "dofs_per_node",
]

Array = NDArray[np.float64]


def dofs_per_node(planar: bool) -> int:
    """Return 3 for a planar frame, 6 for a spatial one."""
    return 3 if planar else 6


def shear_factor_rectangle(poisson_ratio: float) -> float:
    """Cowper's shear factor of a solid rectangle: k = 10 (1 + nu) / (12 + 11 nu)."""
    return 10.0 * (1.0 + poisson_ratio) / (12.0 + 11.0 * poisson_ratio)


def _positive(name: str, value: float, where: str = "BeamProperties") -> None:
    number(value, f"{where}: {name}", error=ModelError)


@dataclass(frozen=True)
class BeamProperties:
    """Material and cross-section of a beam element (SI units).

    Attributes:
        youngs_modulus_pa: E [Pa].
        shear_modulus_pa: G [Pa] (torsion GJ, Timoshenko shear k G A).
        density_kg_m3: rho [kg/m^3]; the mass per length is rho A unless overridden.
        area_m2: A [m^2].
        iy_m4: second moment about local y (bending in x-z) [m^4].
        iz_m4: second moment about local z (bending in x-y, the planar one) [m^4].
        j_m4: torsion constant [m^4].
        shear_factor_y: k_y of the shear in local y (Timoshenko), e.g. :func:`shear_factor_rectangle`.
        shear_factor_z: k_z of the shear in local z.
        extreme_y_m: largest fibre distance along y (stress from Mz) [m].
        extreme_z_m: largest fibre distance along z (stress from My) [m].
        torsion_radius_m: distance where the torsional shear tau = T r / J is largest [m].
        mass_per_length_kg_m: mu [kg/m]; ``None`` means rho A. Torsional inertia per length is
            mu / A (Iy + Iz).
    """

    youngs_modulus_pa: float
    shear_modulus_pa: float
    density_kg_m3: float
    area_m2: float
    iy_m4: float
    iz_m4: float
    j_m4: float
    shear_factor_y: float = 5.0 / 6.0
    shear_factor_z: float = 5.0 / 6.0
    extreme_y_m: float = 0.0
    extreme_z_m: float = 0.0
    torsion_radius_m: float = 0.0
    mass_per_length_kg_m: float | None = None

    def __post_init__(self) -> None:
        for name in (
            "youngs_modulus_pa",
            "shear_modulus_pa",
            "density_kg_m3",
            "area_m2",
            "iy_m4",
            "iz_m4",
            "j_m4",
            "shear_factor_y",
            "shear_factor_z",
        ):
            _positive(name, getattr(self, name))
        for name in ("extreme_y_m", "extreme_z_m", "torsion_radius_m"):
            number(getattr(self, name), f"BeamProperties: {name}", strict=False, error=ModelError)
        if self.mass_per_length_kg_m is not None:
            _positive("mass_per_length_kg_m", self.mass_per_length_kg_m)

    @property
    def mu_kg_m(self) -> float:
        """Mass per length mu [kg/m]: the override, else rho A."""
        if self.mass_per_length_kg_m is not None:
            return float(self.mass_per_length_kg_m)
        return self.density_kg_m3 * self.area_m2

    @property
    def polar_inertia_per_length_kg_m(self) -> float:
        """Torsional mass moment per length mu / A (Iy + Iz) [kg m]."""
        return self.mu_kg_m / self.area_m2 * (self.iy_m4 + self.iz_m4)


def _check_length(length_m: float) -> float:
    return number(length_m, "element: length_m", error=ModelError)


def _bending(ei: float, length: float, phi: float, sign: float) -> Array:
    """Timoshenko/Euler bending block for (v1, r1, v2, r2); sign -1 for the x-z plane."""
    L = length
    k = ei / (L**3 * (1.0 + phi))
    m = k * np.array(
        [
            [12.0, 6 * L, -12.0, 6 * L],
            [6 * L, (4 + phi) * L**2, -6 * L, (2 - phi) * L**2],
            [-12.0, -6 * L, 12.0, -6 * L],
            [6 * L, (2 - phi) * L**2, -6 * L, (4 + phi) * L**2],
        ]
    )
    d = np.array([1.0, sign, 1.0, sign])
    return d[:, None] * m * d[None, :]


def _bar(value: float) -> Array:
    return value * np.array([[1.0, -1.0], [-1.0, 1.0]])


#: Indices in the element vector of each field: axial, torsion, x-y and x-z bending (planar, spatial).
_LAYOUTS = {
    True: {"ax": [0, 3], "xy": [1, 2, 4, 5]},
    False: {"ax": [0, 6], "tor": [3, 9], "xy": [1, 5, 7, 11], "xz": [2, 4, 8, 10]},
}
#: Flat positions, row-major in the element matrix, of the block of each field's rows and columns.
_POSITIONS = {
    (planar, tuple(idx)): (np.array(idx)[:, None] * (6 if planar else 12) + np.array(idx)[None, :]).ravel()
    for planar, fields in _LAYOUTS.items()
    for idx in fields.values()
}


def _layout(planar: bool) -> dict[str, list[int]]:
    """Indices in the element vector of each field: axial, torsion, x-y and x-z bending."""
    return _LAYOUTS[planar]


def _place(out: Array, idx: list[int], block: Array) -> None:
    """Add ``block`` to the rows and columns ``idx`` of the element matrix ``out``."""
    out.reshape(-1)[_POSITIONS[out.shape[0] == 6, tuple(idx)]] += block.ravel()


def stiffness_local(props: BeamProperties, length_m: float, planar: bool, timoshenko: bool = False) -> Array:
    """Element stiffness in the element frame.

    Axial EA/L [[1,-1],[-1,1]], torsion GJ/L, bending (EI/(L^3 (1+phi))) [[12, 6L, ...]] with
    phi = 12 EI / (k G A L^2) for Timoshenko (phi = 0: Euler-Bernoulli).

    Args:
        props: Section and material.
        length_m: Element length L [m].
        planar: 6x6 planar element if True, else 12x12 spatial.
        timoshenko: Include shear deformation.

    Returns:
        The symmetric stiffness matrix [N/m, N, N m].
    """
    L = _check_length(length_m)
    E, G, A = props.youngs_modulus_pa, props.shear_modulus_pa, props.area_m2
    n = 6 if planar else 12
    k = np.zeros((n, n))
    lay = _layout(planar)

    def phi(inertia: float, factor: float) -> float:
        return 12.0 * E * inertia / (factor * G * A * L**2) if timoshenko else 0.0

    _place(k, lay["ax"], _bar(E * A / L))
    _place(k, lay["xy"], _bending(E * props.iz_m4, L, phi(props.iz_m4, props.shear_factor_y), 1.0))
    if not planar:
        _place(k, lay["tor"], _bar(G * props.j_m4 / L))
        _place(k, lay["xz"], _bending(E * props.iy_m4, L, phi(props.iy_m4, props.shear_factor_z), -1.0))
    return k


def _consistent_bending_mass(mu: float, L: float, sign: float) -> Array:
    m = (mu * L / 420.0) * np.array(
        [
            [156.0, 22 * L, 54.0, -13 * L],
            [22 * L, 4 * L**2, 13 * L, -3 * L**2],
            [54.0, 13 * L, 156.0, -22 * L],
            [-13 * L, -3 * L**2, -22 * L, 4 * L**2],
        ]
    )
    d = np.array([1.0, sign, 1.0, sign])
    return d[:, None] * m * d[None, :]


def _rotary_mass(rho_i: float, L: float, sign: float) -> Array:
    m = (rho_i / (30.0 * L)) * np.array(
        [
            [36.0, 3 * L, -36.0, 3 * L],
            [3 * L, 4 * L**2, -3 * L, -(L**2)],
            [-36.0, -3 * L, 36.0, -3 * L],
            [3 * L, -(L**2), -3 * L, 4 * L**2],
        ]
    )
    d = np.array([1.0, sign, 1.0, sign])
    return d[:, None] * m * d[None, :]


def mass_local(
    props: BeamProperties,
    length_m: float,
    planar: bool,
    lumped: bool = False,
    rotary_inertia: bool = False,
) -> Array:
    """Element mass in the element frame.

    Consistent: axial mu L/6 [[2,1],[1,2]], torsion (mu/A)(Iy+Iz) L/6 [[2,1],[1,2]], bending
    mu L/420 [[156, 22L, 54, -13L], ...]; optional rotary inertia (mu/A) I/(30 L) [[36, 3L, ...]].
    Lumped (HRZ): the diagonal of the consistent matrix scaled so that each field keeps its total
    mass: translations mu L/2, bending rotations mu L^3/78, torsion (mu/A)(Iy+Iz) L/2.

    Args:
        props: Section and material (mu from :attr:`BeamProperties.mu_kg_m`).
        length_m: Element length L [m].
        planar: 6x6 planar element if True, else 12x12 spatial.
        lumped: Diagonal (HRZ) instead of consistent mass.
        rotary_inertia: Add the transverse rotary inertia of the section (consistent only).

    Returns:
        The symmetric mass matrix [kg, kg m, kg m^2].
    """
    L = _check_length(length_m)
    mu = props.mu_kg_m
    n = 6 if planar else 12
    m = np.zeros((n, n))
    lay = _layout(planar)
    if lumped:
        diag = np.zeros(n)
        for key in ("xy", "xz"):
            if key in lay:
                i = lay[key]
                diag[[i[0], i[2]]] = mu * L / 2.0
                diag[[i[1], i[3]]] = mu * L**3 / 78.0
        diag[lay["ax"]] = mu * L / 2.0
        if not planar:
            diag[lay["tor"]] = props.polar_inertia_per_length_kg_m * L / 2.0
        return np.diag(diag)
    axial = (L / 6.0) * np.array([[2.0, 1.0], [1.0, 2.0]])
    _place(m, lay["ax"], mu * axial)
    _place(m, lay["xy"], _consistent_bending_mass(mu, L, 1.0))
    if rotary_inertia:
        _place(m, lay["xy"], _rotary_mass(mu / props.area_m2 * props.iz_m4, L, 1.0))
    if not planar:
        _place(m, lay["tor"], props.polar_inertia_per_length_kg_m * axial)
        _place(m, lay["xz"], _consistent_bending_mass(mu, L, -1.0))
        if rotary_inertia:
            _place(m, lay["xz"], _rotary_mass(mu / props.area_m2 * props.iy_m4, L, -1.0))
    return m


def geometric_stiffness_local(length_m: float, axial_force_n: float, planar: bool) -> Array:
    """Geometric (stress) stiffness of a beam-column with axial force N (tension positive).

    k_G = N/(30 L) [[36, 3L, -36, 3L], [3L, 4L^2, -3L, -L^2], ...] in each bending plane (from the
    work of N over the rotation of the axis, 1/2 N int (v'^2 + w'^2) dx); no axial or torsion terms.

    Args:
        length_m: Element length L [m].
        axial_force_n: N [N], tension positive (compression buckles: K + k_G singular).
        planar: 6x6 planar element if True, else 12x12 spatial.

    Returns:
        The symmetric geometric stiffness [N/m, N, N m].
    """
    L = _check_length(length_m)
    n = 6 if planar else 12
    k = np.zeros((n, n))
    lay = _layout(planar)
    _place(k, lay["xy"], _rotary_mass(float(axial_force_n), L, 1.0))
    if not planar:
        _place(k, lay["xz"], _rotary_mass(float(axial_force_n), L, -1.0))
    return k


# Gauss-Legendre points on [0, 1]: 4 points integrate the cubic Hermite times a linear load exactly.
_GP, _GW = np.polynomial.legendre.leggauss(4)
_XI = 0.5 * (_GP + 1.0)
_WXI = 0.5 * _GW


def _unit_shapes(xi: Array) -> tuple[Array, Array, Array]:
    """The shape polynomials at xi before the length enters: linear (2, q), Hermite (4, q), dH/dxi (4, q)."""
    lin = np.array([1.0 - xi, xi])
    h = np.array([1 - 3 * xi**2 + 2 * xi**3, xi - 2 * xi**2 + xi**3, 3 * xi**2 - 2 * xi**3, xi**3 - xi**2])
    dh = np.array([-6 * xi + 6 * xi**2, 1 - 4 * xi + 3 * xi**2, 6 * xi - 6 * xi**2, 3 * xi**2 - 2 * xi])
    return lin, h, dh


def _shapes(
    xi: Array, L: float, unit: tuple[Array, Array, Array] | None = None
) -> tuple[Array, Array, Array]:
    """Linear N (2, q), Hermite H (4, q) and dH/dx (4, q) at xi (``unit``: :func:`_unit_shapes` of xi)."""
    lin, h, dh = _unit_shapes(xi) if unit is None else unit
    h = np.array([h[0], L * h[1], h[2], L * h[3]])  # the rotation dofs carry the length
    dh = np.array([dh[0] / L, dh[1], dh[2] / L, dh[3]])
    return lin, h, dh


_GAUSS_SHAPES = _unit_shapes(_XI)  # at the quadrature points, computed once (constants of the rule)


def _vec(value: ArrayLike | None, size: int, name: str) -> Array:
    if value is None:
        return np.zeros(size)
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.shape != (size,):
        raise ModelError(f"distributed load: {name} must have shape ({size},), got {arr.shape}")
    return arr


def _loads_at(xi: Array, weights: Array, L: float, q: Array, m: Array, planar: bool) -> Array:
    """Work-equivalent nodal loads of forces q (3 or 2, nq) and moments m (3 or 1, nq) at points xi."""
    lin, h, dh = _shapes(xi, L)
    lay = _layout(planar)
    n = 6 if planar else 12
    f = np.zeros(n)
    f[lay["ax"]] += lin @ (weights * q[0])
    f[lay["xy"]] += h @ (weights * q[1]) + dh @ (weights * m[-1])
    if not planar:
        sign = np.array([1.0, -1.0, 1.0, -1.0])
        f[lay["xz"]] += sign * (h @ (weights * q[2])) - sign * (dh @ (weights * m[1]))
        f[lay["tor"]] += lin @ (weights * m[0])
    return f


def distributed_load_local(
    length_m: float,
    q_start: ArrayLike,
    q_end: ArrayLike,
    m_start: ArrayLike | None = None,
    m_end: ArrayLike | None = None,
    planar: bool = False,
) -> Array:
    """Consistent nodal loads of forces and moments per length varying linearly along the element.

    f_e = int_0^L N(x)^T q(x) dx with q(x) = q_start (1 - x/L) + q_end x/L; a distributed moment m
    does work on the rotation (rz = v', ry = -w', rx). Uniform q_y gives (qL/2, qL^2/12, qL/2, -qL^2/12).

    Args:
        length_m: Element length L [m].
        q_start: Force per length at node i in the element frame [N/m]: (3,) spatial, (2,) planar (x, y).
        q_end: Same at node j.
        m_start: Moment per length at node i [N m/m]: (3,) spatial, (1,) planar (about z).
        m_end: Same at node j.
        planar: Planar (6,) or spatial (12,) result.

    Returns:
        Element load vector in the element frame [N, N m].
    """
    L = _check_length(length_m)
    nq, nm = (2, 1) if planar else (3, 3)
    q0, q1 = _vec(q_start, nq, "q_start"), _vec(q_end, nq, "q_end")
    m0, m1 = _vec(m_start, nm, "m_start"), _vec(m_end, nm, "m_end")
    q = np.outer(q0, 1.0 - _XI) + np.outer(q1, _XI)
    m = np.outer(m0, 1.0 - _XI) + np.outer(m1, _XI)
    return _loads_at(_XI, _WXI * L, L, q, m, planar)


def linear_load_maps(length_m: float, planar: bool = False) -> tuple[Array, Array]:
    """The consistent loads of linearly varying forces and moments per length, as two matrices.

    ``f_e = Bq @ [q_start; q_end] + Bm @ [m_start; m_end]`` for the end values of the force q and the
    moment m per length (element frame): the loads of :func:`distributed_load_local`, bit for bit (the
    same quadrature, exact for cubic shapes times linear loads).

    Args:
        length_m: Element length L [m].
        planar: Planar (6 loads from q (x, y) and m about z) or spatial (12 loads from q and m (3,)).

    Returns:
        ``(Bq, Bm)``: (2 dpn, 2 nq) and (2 dpn, 2 nm), nq = 2 or 3 and nm = 1 or 3 values per end.
    """
    L = _check_length(length_m)
    lin, h, dh = _shapes(_XI, L, _GAUSS_SHAPES)
    lay = _layout(planar)
    nq, nm = (2, 1) if planar else (3, 3)
    n = 2 * dofs_per_node(planar)
    Bq, Bm = np.zeros((n, 2 * nq)), np.zeros((n, 2 * nm))
    sign = np.array([1.0, -1.0, 1.0, -1.0])
    for end in range(2):
        w = _WXI * L * lin[end]  # the quadrature weights times this end's share of the load
        Bq[lay["ax"], end * nq] = lin @ w
        Bq[lay["xy"], end * nq + 1] = h @ w
        Bm[lay["xy"], end * nm + nm - 1] = dh @ w
        if not planar:
            Bq[lay["xz"], end * nq + 2] = sign * (h @ w)
            Bm[lay["xz"], end * nm + 1] = -sign * (dh @ w)
            Bm[lay["tor"], end * nm] = lin @ w
    return Bq, Bm


def point_load_local(
    length_m: float,
    position_m: float,
    force: ArrayLike,
    moment: ArrayLike | None = None,
    planar: bool = False,
) -> Array:
    """Consistent nodal loads of a point force and moment at distance a from node i: f = N(a)^T P.

    Args:
        length_m: Element length L [m].
        position_m: a in [0, L] [m].
        force: Force in the element frame [N]: (3,) spatial, (2,) planar.
        moment: Moment in the element frame [N m]: (3,) spatial, (1,) planar.
        planar: Planar (6,) or spatial (12,) result.

    Returns:
        Element load vector in the element frame [N, N m].
    """
    L = _check_length(length_m)
    a = float(position_m)
    if not 0.0 <= a <= L:
        raise ModelError(f"point load: position_m must lie in [0, {L}], got {a!r}")
    nq, nm = (2, 1) if planar else (3, 3)
    p = _vec(force, nq, "force")[:, None]
    c = _vec(moment, nm, "moment")[:, None]
    return _loads_at(np.array([a / L]), np.ones(1), L, p, c, planar)
