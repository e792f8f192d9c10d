"""Cantilever statics against closed forms, exact at the nodes for any element count."""

from __future__ import annotations

import numpy as np
import pytest

from flexpin.fem import (
    assemble,
    distributed_load_local,
    element_loads_to_global,
    expand,
    nodal_loads,
    point_load_local,
    shear_factor_rectangle,
    static,
)
from tests.fem._helpers import E_PA, NU, cantilever, rectangle, square

L = 0.7
CASES = [(planar, n) for planar in (True, False) for n in (1, 3, 8)]


def solve_tip(structure, load):
    K, _ = assemble(structure)
    f = np.zeros((structure.n_nodes, structure.dpn))
    for dof, value in load.items():
        f[-1, dof] = value
    return expand(structure, static(K, nodal_loads(structure, f)[0], structure.dof_names))


def rel(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b))


@pytest.mark.parametrize(("planar", "n_el"), CASES)
def test_tip_force_and_moment_exact_at_nodes(planar, n_el):
    s = cantilever(L, n_el, planar)
    EI = E_PA * s.properties[0].iz_m4
    x = s.nodes_m[:, 0]
    rz = 2 if planar else 5
    P, Mt = 120.0, 35.0
    u = solve_tip(s, {1: P})
    assert rel(u[:, 1], P * x**2 * (3 * L - x) / (6 * EI)) < 1e-10
    assert u[-1, 1] == pytest.approx(P * L**3 / (3 * EI), rel=1e-10)
    assert rel(u[:, rz], P * x * (2 * L - x) / (2 * EI)) < 1e-10
    u = solve_tip(s, {rz: Mt})
    assert rel(u[:, 1], Mt * x**2 / (2 * EI)) < 1e-10
    assert u[-1, 1] == pytest.approx(Mt * L**2 / (2 * EI), rel=1e-10)


@pytest.mark.parametrize(("planar", "n_el"), CASES)
def test_axial_and_torsion(planar, n_el):
    s = cantilever(L, n_el, planar)
    p = s.properties[0]
    u = solve_tip(s, {0: 1e4})
    assert u[-1, 0] == pytest.approx(1e4 * L / (E_PA * p.area_m2), rel=1e-10)
    if not planar:
        u = solve_tip(s, {3: 50.0})
        assert u[-1, 3] == pytest.approx(50.0 * L / (p.shear_modulus_pa * p.j_m4), rel=1e-10)


def _distributed(s, q_of_x, m_of_x=None):
    """Element loads of a transverse (local y) load q(x) linear on each element, and moment m_z(x)."""
    planar = s.planar
    f = []
    for e, (i, j) in enumerate(s.elements):
        xa, xb = s.nodes_m[i, 0], s.nodes_m[j, 0]
        if planar:
            qa, qb = [0.0, q_of_x(xa)], [0.0, q_of_x(xb)]
            ma = mb = None if m_of_x is None else None
            if m_of_x is not None:
                ma, mb = [m_of_x(xa)], [m_of_x(xb)]
        else:
            qa, qb = [0.0, q_of_x(xa), 0.0], [0.0, q_of_x(xb), 0.0]
            ma = mb = None
            if m_of_x is not None:
                ma, mb = [0.0, 0.0, m_of_x(xa)], [0.0, 0.0, m_of_x(xb)]
        f.append(distributed_load_local(s.lengths_m[e], qa, qb, ma, mb, planar=planar))
    K, _ = assemble(s)
    return expand(s, static(K, element_loads_to_global(s, np.array(f))[0]))


@pytest.mark.parametrize(("planar", "n_el"), CASES)
def test_uniform_and_linear_loads(planar, n_el):
    s = cantilever(L, n_el, planar)
    EI = E_PA * s.properties[0].iz_m4
    x = s.nodes_m[:, 0]
    w = 400.0
    u = _distributed(s, lambda _x: w)
    assert rel(u[:, 1], w * x**2 * (6 * L**2 - 4 * L * x + x**2) / (24 * EI)) < 1e-10
    assert u[-1, 1] == pytest.approx(w * L**4 / (8 * EI), rel=1e-10)
    # q(x) = q0 (1 - x/L): v(x) = q0 x^2 (10 L^3 - 10 L^2 x + 5 L x^2 - x^3) / (120 L EI)
    q0 = 900.0
    u = _distributed(s, lambda xx: q0 * (1 - xx / L))
    exact = q0 * x**2 * (10 * L**3 - 10 * L**2 * x + 5 * L * x**2 - x**3) / (120 * L * EI)
    assert rel(u[:, 1], exact) < 1e-10
    assert u[-1, 1] == pytest.approx(q0 * L**4 / (30 * EI), rel=1e-10)
    # a uniform distributed moment m_z bends like a tip force m: v(L) = m L^3 / (3 EI)
    u = _distributed(s, lambda _x: 0.0, lambda _x: 60.0)
    assert u[-1, 1] == pytest.approx(60.0 * L**3 / (3 * EI), rel=1e-10)


@pytest.mark.parametrize("planar", [True, False])
def test_point_load_inside_an_element(planar):
    s = cantilever(L, 2, planar)
    EI = E_PA * s.properties[0].iz_m4
    a_m = 0.2  # inside element 0 (length 0.35)
    fe = np.zeros((2, 2 * s.dpn))
    force = [0.0, 75.0] if planar else [0.0, 75.0, 0.0]
    fe[0] = point_load_local(s.lengths_m[0], a_m, force, planar=planar)
    K, _ = assemble(s)
    u = expand(s, static(K, element_loads_to_global(s, fe)[0]))
    assert u[-1, 1] == pytest.approx(75.0 * a_m**2 * (3 * L - a_m) / (6 * EI), rel=1e-10)


def test_out_of_plane_bending_uses_iy_and_sign_of_ry():
    p = rectangle(0.03, 0.01)
    s = cantilever(L, 4, planar=False, props=p)
    u = solve_tip(s, {2: 10.0})
    assert u[-1, 2] == pytest.approx(10.0 * L**3 / (3 * E_PA * p.iy_m4), rel=1e-10)
    assert u[-1, 4] == pytest.approx(-10.0 * L**2 / (2 * E_PA * p.iy_m4), rel=1e-10)  # ry = -dw/dx
    u = solve_tip(s, {1: 10.0})
    assert u[-1, 1] == pytest.approx(10.0 * L**3 / (3 * E_PA * p.iz_m4), rel=1e-10)


@pytest.mark.parametrize(("planar", "n_el"), CASES)
def test_timoshenko_adds_shear_deflection(planar, n_el):
    k = shear_factor_rectangle(NU)
    p = square(0.05, shear_factor_y=k, shear_factor_z=k)
    s = cantilever(0.3, n_el, planar, props=p, timoshenko=True)
    u = solve_tip(s, {1: 1e3})
    EI, kGA = E_PA * p.iz_m4, k * p.shear_modulus_pa * p.area_m2
    assert u[-1, 1] == pytest.approx(1e3 * 0.3**3 / (3 * EI) + 1e3 * 0.3 / kGA, rel=1e-10)
    if not planar:
        u = solve_tip(s, {2: 1e3})
        assert u[-1, 2] == pytest.approx(1e3 * 0.3**3 / (3 * EI) + 1e3 * 0.3 / kGA, rel=1e-10)
