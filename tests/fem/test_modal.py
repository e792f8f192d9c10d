"""Natural frequencies, rigid-body null space, symmetry and buckling against closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from flexpin.errors import ModelError
from flexpin.fem import (
    FrameStructure,
    assemble,
    assemble_geometric,
    buckling,
    frequencies,
    modes,
    rigid_body_mass,
)
from tests.fem._helpers import E_PA, RHO, cantilever, chain, square

L = 0.5
BETA_L = np.array([1.87510407, 4.69409113, 7.85475744])


def exact_hz(beta_l, props):
    return beta_l**2 / (2 * np.pi * L**2) * np.sqrt(E_PA * props.iz_m4 / (RHO * props.area_m2))


def frequency_errors(n_el, planar=True, **kw):
    s = cantilever(L, n_el, planar, **kw)
    K, M = assemble(s)
    count = 3 if planar else 6
    f = modes(K, M, count)[0]
    if not planar:
        f = f[::2]  # the two bending planes of the square section pair up
    return np.abs(f[:3] / exact_hz(BETA_L, s.properties[0]) - 1.0)


@pytest.mark.parametrize("planar", [True, False])
def test_clamped_free_frequencies_and_convergence(planar):
    e8 = frequency_errors(8, planar)
    assert e8[0] < 1e-3 and e8[1] < 1e-3
    e2, e4 = frequency_errors(2, planar), frequency_errors(4, planar)
    assert np.log2(e2[0] / e4[0]) >= 3.0 and np.log2(e4[0] / e8[0]) >= 3.0
    assert e8[2] < e4[2] < e2[2]


def test_frequencies_alone_are_those_of_the_modes_and_bad_matrices_are_named():
    s = cantilever(L, 8, True)
    K, M = assemble(s)
    f, phi = modes(K, M, 3)
    np.testing.assert_allclose(frequencies(K, M, 3), f, rtol=1e-12)
    np.testing.assert_allclose(phi.T @ M @ phi, np.eye(3), atol=1e-10)  # mass-normalised
    assert abs(frequencies(K, M, 1)[0] / exact_hz(BETA_L[0], s.properties[0]) - 1.0) < 1e-3
    with pytest.raises(ModelError, match="mass matrix is not positive definite"):
        modes(K, -M, 1)
    bad = K.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ModelError, match="non-finite"):
        frequencies(bad, M, 1)
    with pytest.raises(ModelError, match="count"):
        modes(K, M, 0)


def test_lumped_mass_converges_too():
    errors = [frequency_errors(n, lumped=True)[0] for n in (4, 8, 16)]
    assert errors[2] < errors[1] < errors[0] and errors[2] < 5e-3


@pytest.mark.parametrize("mass_ratio", [0.2, 1.0])
def test_tip_mass_frequency(mass_ratio):
    props = square()
    beam_mass = RHO * props.area_m2 * L

    def char(b):
        return 1 + np.cos(b) * np.cosh(b) + mass_ratio * b * (np.cos(b) * np.sinh(b) - np.sin(b) * np.cosh(b))

    root = brentq(char, 0.5, BETA_L[0])
    s = cantilever(
        L, 16, True, body_nodes=(16,), body_masses=rigid_body_mass(mass_ratio * beam_mass, [0, 0, 0])[None]
    )
    K, M = assemble(s)
    f = modes(K, M, 1)[0][0]
    assert f == pytest.approx(exact_hz(root, props), rel=1e-4)


def l_frame(planar):
    nodes = np.array([[0.0, 0, 0], [0.2, 0, 0], [0.4, 0, 0], [0.4, 0.15, 0], [0.4, 0.3, 0]])
    return FrameStructure(nodes, chain(4), square(), planar=planar)


@pytest.mark.parametrize(("planar", "rigid"), [(True, 3), (False, 6)])
def test_free_free_null_space_and_symmetry(planar, rigid):
    K, M = assemble(l_frame(planar))
    Kd, Md = K.toarray(), M.toarray()
    assert np.abs(Kd - Kd.T).max() <= 1e-12 * np.abs(Kd).max()
    assert np.abs(Md - Md.T).max() <= 1e-14 * np.abs(Md).max()
    w = np.linalg.eigvalsh(Kd)
    assert np.sum(np.abs(w) < 1e-9 * w.max()) == rigid
    assert w[rigid] > 1e-6 * w.max()
    assert np.all(np.linalg.eigvalsh(Md) > 0)


@pytest.mark.parametrize("planar", [True, False])
def test_buckling_of_cantilever(planar):
    s = cantilever(L, 8, planar)
    K, _ = assemble(s)
    KG = assemble_geometric(s, np.full(8, -1.0))  # unit compression
    factors, _ = buckling(K, KG, 1)
    euler = np.pi**2 * E_PA * s.properties[0].iz_m4 / (4 * L**2)
    assert abs(factors[0] / euler - 1.0) < 5e-3
