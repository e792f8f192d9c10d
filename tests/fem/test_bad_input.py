"""Bad input raises a flexpin error that names the value."""

from __future__ import annotations

import numpy as np
import pytest

from flexpin.errors import FlexpinError, ModelError, SingularStiffness
from flexpin.fem import (
    FrameStructure,
    assemble,
    element_loads_to_global,
    mass_local,
    nodal_loads,
    periodic,
    periodic_series,
    quasistatic_series,
    static,
    stiffness_local,
)
from tests.fem._helpers import cantilever, chain, square


@pytest.mark.parametrize(
    "field", ["youngs_modulus_pa", "density_kg_m3", "area_m2", "iy_m4", "iz_m4", "shear_modulus_pa"]
)
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan")])
def test_non_physical_properties(field, value):
    with pytest.raises(ModelError, match=field):
        square(**{}).__class__(**{**square().__dict__, field: value})


@pytest.mark.parametrize("length", [0.0, -0.2])
def test_bad_length(length):
    with pytest.raises(ModelError, match="length_m"):
        stiffness_local(square(), length, planar=True)
    with pytest.raises(ModelError, match="length_m"):
        mass_local(square(), length, planar=False)
    nodes = np.array([[0.0, 0, 0], [0.0, 0, 0], [1.0, 0, 0]])
    with pytest.raises(ModelError, match="zero length"):
        FrameStructure(nodes, chain(2), square(), planar=True, clamped=(0,))


def test_no_elements():
    with pytest.raises(ModelError, match="no elements"):
        FrameStructure(np.zeros((2, 3)), np.zeros((0, 2), dtype=int), square())


def test_unrestrained_structure_names_the_mechanism():
    s = cantilever(0.5, 3, True)
    free = FrameStructure(s.nodes_m, s.elements, square(), planar=True)
    K, _ = assemble(free)
    with pytest.raises(SingularStiffness, match="node") as info:
        static(K, np.zeros(free.n_free), free.dof_names)
    assert isinstance(info.value, FlexpinError) and len(info.value.dofs) > 0
    with pytest.raises(SingularStiffness):
        static(K.toarray(), np.zeros(free.n_free), free.dof_names)
    with pytest.raises(SingularStiffness, match="sample 0"):
        quasistatic_series(np.repeat(K.toarray()[None], 2, 0), np.zeros((2, free.n_free)))
    # only uy supported at the root: the structure still rotates about it
    pinned = FrameStructure(s.nodes_m, s.elements, square(), planar=True, supports=((0, 0), (0, 1)))
    K, _ = assemble(pinned)
    with pytest.raises(SingularStiffness, match="node 3 uy"):
        static(K, np.ones(pinned.n_free), pinned.dof_names)


def test_wrong_load_shapes():
    s = cantilever(0.5, 3, True)
    K, M = assemble(s)
    with pytest.raises(ModelError, match=r"\(9,\)"):
        static(K, np.zeros(8))
    with pytest.raises(ModelError, match="element loads"):
        element_loads_to_global(s, np.zeros((3, 5)))
    with pytest.raises(ModelError, match="nodal loads"):
        nodal_loads(s, np.zeros((4, 6)))
    with pytest.raises(ModelError, match="loads must have shape"):
        periodic(K, M, None, np.zeros((8, 7)), 1.0)
    with pytest.raises(ModelError, match="K must be"):
        periodic_series(M.toarray(), None, np.zeros((3, 9, 9)), np.zeros((8, 9)), 1.0)
    with pytest.raises(ModelError, match="period_s"):
        periodic(K, M, None, np.zeros((8, 9)), 0.0)


def test_periodic_series_names_a_mechanism_also_with_a_non_symmetric_stiffness():
    """K + G (co-rotational damping) is not symmetric: singular still names the free dofs; merely
    indefinite symmetric part is no mechanism (tests/test_ked.py solves such a case)."""
    s = cantilever(0.5, 3, True)
    free = FrameStructure(s.nodes_m, s.elements, square(), planar=True)
    K, M = (A.toarray() for A in assemble(free))
    skew = np.triu(np.ones_like(K), 1) * 1e-3 * np.abs(K).max()
    G = skew - skew.T  # a non-symmetric part that leaves K's null space: still a mechanism
    null = np.linalg.eigh(K)[1][:, :3]
    G = G - G @ null @ null.T
    F = np.zeros((4, free.n_free))
    for stiffness in (K, K + G):
        with pytest.raises(SingularStiffness, match="periodic_series"):
            periodic_series(M, 1e-3 * K, stiffness, F, 1.0)
