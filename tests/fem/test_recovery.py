"""Internal forces and stresses: root moment P L, stress = M c / I + N / A, von Mises with torsion."""

from __future__ import annotations

import numpy as np
import pytest

from flexpin.fem import (
    assemble,
    distributed_load_local,
    element_loads_to_global,
    end_forces,
    expand,
    nodal_displacements,
    nodal_loads,
    section_forces,
    static,
    stresses,
)
from tests.fem._helpers import cantilever, rectangle

L, P_N, N_N = 0.6, 40.0, 2e3


def tip_loaded(planar, props, load):
    s = cantilever(L, 5, planar, props=props)
    f = np.zeros((s.n_nodes, s.dpn))
    f[-1, : len(load)] = load
    K, _ = assemble(s)
    return s, static(K, nodal_loads(s, f)[0])


@pytest.mark.parametrize("planar", [True, False])
def test_root_moment_and_extreme_fibre_stress(planar):
    p = rectangle(0.03, 0.01)
    s, u = tip_loaded(planar, p, [N_N, P_N])
    ends = end_forces(s, u)
    mz = 2 if planar else 5
    assert abs(ends[0, 0, mz]) == pytest.approx(P_N * L, rel=1e-10)  # root moment
    assert ends[0, 0, 1] == pytest.approx(-P_N, rel=1e-10)  # the root pushes the beam down
    sec = section_forces(ends)
    assert np.allclose(sec[:, :, 0], N_N, rtol=1e-10)  # tension along the whole beam
    x_i = s.nodes_m[s.elements[:, 0], 0]
    assert np.allclose(np.abs(sec[:, 0, mz]), P_N * (L - x_i), rtol=1e-9)
    sigma = stresses(s, ends)
    expect = P_N * (L - x_i) * p.extreme_y_m / p.iz_m4 + N_N / p.area_m2
    assert np.allclose(sigma, expect, rtol=1e-9)
    assert nodal_displacements(s, u).shape == (s.n_nodes, s.dpn)


def test_von_mises_with_torsion():
    p = rectangle(0.02, 0.02)
    torque, mz_root = 15.0, P_N * L
    s, u = tip_loaded(False, p, [0.0, P_N, 0.0, torque])
    sigma = stresses(s, end_forces(s, u))
    bend = mz_root * p.extreme_y_m / p.iz_m4
    tau = torque * p.torsion_radius_m / p.j_m4
    assert sigma[0] == pytest.approx(np.sqrt(bend**2 + 3 * tau**2), rel=1e-9)


def test_end_forces_with_element_loads_balance_the_load():
    s = cantilever(L, 4, True, props=rectangle(0.02, 0.02))
    w = 300.0
    fe = np.array([distributed_load_local(le, [0.0, w], [0.0, w], planar=True) for le in s.lengths_m])
    K, _ = assemble(s)
    u = static(K, element_loads_to_global(s, fe)[0])
    ends = end_forces(s, u, f_local=fe)
    # each element: the two end shears balance its share w L_e; the root carries w L and w L^2 / 2
    assert np.allclose(ends[:, 0, 1] + ends[:, 1, 1], -w * s.lengths_m, rtol=1e-10)
    assert ends[0, 0, 1] == pytest.approx(-w * L, rel=1e-10)
    assert abs(ends[0, 0, 2]) == pytest.approx(w * L**2 / 2, rel=1e-10)
    # a sample stack gives the same per sample
    ends2 = end_forces(s, np.stack([u, 2 * u]), f_local=np.stack([fe, 2 * fe]))
    assert np.allclose(ends2[1], 2 * ends, rtol=1e-12)
    assert expand(s, np.stack([u, u])).shape == (2, s.n_nodes, 3)
