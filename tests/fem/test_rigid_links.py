"""Rigid links (master-slave constraints) against hand results: a cantilever with a rigid offset arm."""

from __future__ import annotations

import numpy as np
import pytest

from flexpin.errors import ModelError
from flexpin.fem import (
    FrameStructure,
    RigidLink,
    assemble,
    expand,
    nodal_loads,
    rigid_link_transform,
)
from tests.fem._helpers import E_PA, square

L1, L2, A = 0.6, 0.35, 0.2  # first beam, second beam, rigid offset [m]


def offset_frame(planar: bool, n_el: int, offset, second: bool):
    """Beam 1 along x from the clamp; a rigid arm to a slave node at tip + offset; beam 2 along x."""
    x1 = np.linspace(0.0, L1, n_el + 1)
    nodes = [[x, 0.0, 0.0] for x in x1]
    slave = len(nodes)
    start = np.array([L1, 0.0, 0.0]) + np.asarray(offset)
    nodes.append(list(start))
    elements = [[k, k + 1] for k in range(n_el)]
    if second:
        for k, x in enumerate(np.linspace(0.0, L2, n_el + 1)[1:]):
            nodes.append(list(start + [x, 0.0, 0.0]))
            elements.append([slave + k, slave + k + 1])
    s = FrameStructure(np.array(nodes), np.array(elements), square(), planar=planar, clamped=(0,))
    return s, RigidLink(n_el, slave)


def solve(structure, link, offset, node, load):
    K, _ = assemble(structure)
    T = rigid_link_transform(structure, (link,), np.asarray(offset, dtype=float).reshape(1, 1, 3))
    f = np.zeros((structure.n_nodes, structure.dpn))
    f[node] = load
    Kr, Fr = T.reduce(K.toarray()[None]), T.reduce(nodal_loads(structure, f))
    dense = T.dense()[0]
    assert np.allclose(Kr[0], dense.T @ K.toarray() @ dense, rtol=0, atol=1e-9 * np.abs(Kr).max())
    u_red = np.linalg.solve(Kr[0], Fr[0])
    return expand(structure, T.expand(u_red[None])[0]), Kr[0]


@pytest.mark.parametrize("n_el", [1, 4])
def test_rigid_offset_arm_twists_the_cantilever(n_el):
    s, link = offset_frame(False, n_el, [0.0, A, 0.0], second=False)
    p = s.properties[0]
    P = 40.0
    u, Kr = solve(s, link, [0.0, A, 0.0], link.slave, [0, 0, P, 0, 0, 0])
    EI, GJ = E_PA * p.iy_m4, p.shear_modulus_pa * p.j_m4
    # tip bending plus the twist of the beam under the torque P A, times the arm A
    assert u[link.slave, 2] == pytest.approx(P * L1**3 / (3 * EI) + P * A**2 * L1 / GJ, rel=1e-10)
    assert np.allclose(u[link.slave, 3:], u[link.master, 3:], rtol=0, atol=1e-15)
    assert np.allclose(Kr, Kr.T, rtol=0, atol=1e-9 * np.abs(Kr).max())


@pytest.mark.parametrize("n_el", [1, 3])
def test_beam_beyond_a_rigid_offset_arm(n_el):
    s, link = offset_frame(False, n_el, [0.0, A, 0.0], second=True)
    p = s.properties[0]
    P = 25.0
    u, _ = solve(s, link, [0.0, A, 0.0], s.n_nodes - 1, [0, 0, P, 0, 0, 0])
    EI, GJ = E_PA * p.iy_m4, p.shear_modulus_pa * p.j_m4
    slope = P * L1**2 / (2 * EI) + P * L2 * L1 / EI  # master's rotation, from the tip force and P L2
    expected = (
        P * L1**3 / (3 * EI)
        + P * L2 * L1**2 / (2 * EI)
        + P * A**2 * L1 / GJ
        + slope * L2
        + P * L2**3 / (3 * EI)
    )
    assert u[-1, 2] == pytest.approx(expected, rel=1e-10)


def test_planar_offset_along_the_beam_adds_a_lever():
    s, link = offset_frame(True, 2, [A, 0.0, 0.0], second=False)
    EI = E_PA * s.properties[0].iz_m4
    P = 30.0
    u, _ = solve(s, link, [A, 0.0, 0.0], link.slave, [0, P, 0])
    # the tip sees P and the moment P A; the slave adds A times the tip rotation
    tip = P * L1**3 / (3 * EI) + P * A * L1**2 / (2 * EI)
    rot = P * L1**2 / (2 * EI) + P * A * L1 / EI
    assert u[link.slave, 1] == pytest.approx(tip + A * rot, rel=1e-10)
    assert u[link.slave, 2] == pytest.approx(rot, rel=1e-10)


def test_a_clamped_slave_is_refused():
    s, link = offset_frame(False, 1, [0.0, A, 0.0], second=False)
    with pytest.raises(ModelError, match="slave node"):
        rigid_link_transform(s, (RigidLink(link.slave, 0),), np.zeros((1, 1, 3)))
