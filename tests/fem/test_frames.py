"""Frames: L-frame and two-beam chain against hand calculation, planar = spatial, rotation, joints."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flexpin.errors import ModelError
from flexpin.fem import (
    FrameStructure,
    RotationalSpring,
    assemble,
    assemble_series,
    default_axes,
    expand,
    nodal_loads,
    static,
)
from tests.fem._helpers import E_PA, chain, square

A_M, B_M, P_N = 0.4, 0.3, 80.0


def l_frame(planar, n=3, **kw):
    """Root at the origin, beam 1 along x (length a), beam 2 along y (length b); n elements each."""
    xs = np.linspace(0, A_M, n + 1)
    ys = np.linspace(0, B_M, n + 1)[1:]
    nodes = np.vstack([np.c_[xs, 0 * xs, 0 * xs], np.c_[A_M + 0 * ys, ys, 0 * ys]])
    return FrameStructure(nodes, chain(2 * n), square(), planar=planar, clamped=(0,), **kw)


def tip_solution(s, force):
    f = np.zeros((s.n_nodes, s.dpn))
    f[-1, : len(force)] = force
    K, _ = assemble(s)
    return expand(s, static(K, nodal_loads(s, f)[0]))


def test_l_frame_hand_calculation():
    p = square()
    EI, EA = E_PA * p.iz_m4, E_PA * p.area_m2
    u = tip_solution(l_frame(True), [P_N, 0.0])
    # beam 1: axial P and end moment -P b; beam 2: cantilever with tip force P
    ux = P_N * A_M / EA + P_N * B_M**2 * A_M / EI + P_N * B_M**3 / (3 * EI)
    uy = -P_N * B_M * A_M**2 / (2 * EI)
    assert u[-1, 0] == pytest.approx(ux, rel=1e-10)
    assert u[-1, 1] == pytest.approx(uy, rel=1e-10)
    assert u[-1, 2] == pytest.approx(-P_N * B_M * A_M / EI - P_N * B_M**2 / (2 * EI), rel=1e-10)


def test_two_beam_chain_with_different_sections():
    p1, p2 = square(0.03), square(0.02)
    nodes = np.array([[0.0, 0, 0], [A_M / 2, 0, 0], [A_M, 0, 0], [A_M + B_M, 0, 0]])
    s = FrameStructure(nodes, chain(3), (p1, p1, p2), planar=True, clamped=(0,))
    u = tip_solution(s, [0.0, P_N])
    EI1, EI2 = E_PA * p1.iz_m4, E_PA * p2.iz_m4
    v1 = P_N * A_M**3 / (3 * EI1) + P_N * B_M * A_M**2 / (2 * EI1)
    t1 = P_N * A_M**2 / (2 * EI1) + P_N * B_M * A_M / EI1
    assert u[-1, 1] == pytest.approx(v1 + t1 * B_M + P_N * B_M**3 / (3 * EI2), rel=1e-10)


def test_planar_equals_spatial_in_plane():
    up = tip_solution(l_frame(True), [P_N, -0.5 * P_N, 7.0])
    us = tip_solution(l_frame(False), [P_N, -0.5 * P_N, 0.0, 0.0, 0.0, 7.0])
    assert np.allclose(us[:, [0, 1, 5]], up, rtol=0, atol=1e-12 * np.abs(up).max())
    assert np.abs(us[:, [2, 3, 4]]).max() < 1e-14


def test_rotating_the_structure_rotates_the_answer():
    rng = np.random.default_rng(3)
    R = Rotation.random(random_state=rng).as_matrix()
    base = l_frame(False)
    turned = FrameStructure(
        base.nodes_m @ R.T, base.elements, base.properties, clamped=(0,), element_axes=R @ base.element_axes
    )
    force, moment = np.array([P_N, 20.0, -30.0]), np.array([1.0, -2.0, 3.0])
    u0 = tip_solution(base, np.r_[force, moment])
    u1 = tip_solution(turned, np.r_[R @ force, R @ moment])
    assert np.allclose(u1[:, :3], u0[:, :3] @ R.T, atol=1e-12 * np.abs(u0).max())
    assert np.allclose(u1[:, 3:], u0[:, 3:] @ R.T, atol=1e-12 * np.abs(u0).max())
    # the series path with the rotated axes gives the rotated stiffness
    K0, _ = assemble(turned)
    Ks, _ = assemble_series(base, (R @ base.element_axes)[None])
    assert np.allclose(Ks[0], K0.toarray(), atol=1e-9 * abs(K0).max())


def jointed_chain(planar, spring):
    """Two beams meeting at x = a, the second starting at a duplicate node joined by the spring."""
    nodes = np.array([[0.0, 0, 0], [A_M, 0, 0], [A_M, 0, 0], [A_M + B_M, 0, 0]])
    elements = np.array([[0, 1], [2, 3]])
    axes = default_axes(nodes[[0, 2]], np.array([[0, 1]]), planar)
    return FrameStructure(
        nodes,
        elements,
        square(),
        planar=planar,
        clamped=(0,),
        element_axes=np.repeat(axes, 2, 0),
        springs=(spring,),
    )


@pytest.mark.parametrize(
    ("planar", "spring"),
    [
        (True, RotationalSpring(1, 2, 2e3)),
        (False, RotationalSpring(1, 2, [5e2, 7e2, 2e3])),
        (False, RotationalSpring(1, 2, 2e3, axis=[0.0, 0.0, 1.0])),
    ],
)
def test_joint_spring_adds_rotation(planar, spring):
    s = jointed_chain(planar, spring)
    EI = E_PA * s.properties[0].iz_m4
    u = tip_solution(s, [0.0, P_N])
    rigid = P_N * (A_M + B_M) ** 3 / (3 * EI)
    assert u[-1, 1] == pytest.approx(rigid + P_N * B_M**2 / 2e3, rel=1e-10)
    assert np.allclose(u[1, : 2 if planar else 3], u[2, : 2 if planar else 3])  # translations tied


def test_one_axis_joint_is_rigid_about_other_axes():
    s = jointed_chain(False, RotationalSpring(1, 2, 2e3, axis=[0.0, 0.0, 1.0]))
    rigid = FrameStructure(np.delete(s.nodes_m, 2, 0), chain(2), square(), clamped=(0,))
    u = tip_solution(s, [0.0, 0.0, P_N, 3.0, 0, 0])
    ur = tip_solution(rigid, [0.0, 0.0, P_N, 3.0, 0, 0])
    assert np.allclose(u[-1], ur[-1], rtol=1e-10, atol=1e-16)


def test_structures_of_one_topology_share_the_dof_map_and_a_joint_axis_is_part_of_it():
    about_z = jointed_chain(False, RotationalSpring(1, 2, 2e3, axis=[0.0, 0.0, 1.0]))
    stiffer = jointed_chain(False, RotationalSpring(1, 2, 5e3, axis=[0.0, 0.0, 1.0]))
    about_y = jointed_chain(False, RotationalSpring(1, 2, 2e3, axis=[0.0, 1.0, 0.0]))
    assert stiffer.topology == about_z.topology and stiffer.topology != about_y.topology
    shared = replace(stiffer, topology=about_z.topology)  # an equal topology met before: its dof map
    assert shared.dof_map is about_z.dof_map and stiffer.dof_map is not about_z.dof_map
    with pytest.raises(ModelError, match="not this structure's"):
        replace(stiffer, topology=about_y.topology)
    B_z, B_y = about_z.dof_map.toarray(), about_y.dof_map.toarray()
    phi = about_z.dof_names.index("joint 1-2 phi")
    assert B_z[2 * 6 + 5, phi] == 1.0 and B_y[2 * 6 + 4, phi] == 1.0 and B_y[2 * 6 + 5, phi] == 0.0


@pytest.mark.parametrize(
    ("planar", "spring"),
    [
        (True, RotationalSpring(1, 2, 2e3)),  # tied translations: two full dofs on one free dof
        (False, RotationalSpring(1, 2, 2e3, axis=[0.0, 0.6, 0.8])),  # weighted rows of B
    ],
)
def test_series_assembly_with_springs_and_bodies_equals_the_sparse_one(planar, spring):
    """Scatter plans with tied and weighted dof maps, rigid bodies, per-sample element matrices."""
    from flexpin.fem import element_loads_to_global, rigid_body_mass, transform_series

    base = jointed_chain(planar, spring)
    c, d = np.cos(0.7), np.sin(0.7)
    turn = np.array([[c, -d, 0.0], [d, c, 0.0], [0.0, 0.0, 1.0]])
    if not planar:
        turn = Rotation.random(random_state=np.random.default_rng(4)).as_matrix()
    body = rigid_body_mass(2.0, [0.01, 0.02, 0.0], np.diag([1e-3, 2e-3, 3e-3]))
    s = FrameStructure(
        base.nodes_m,
        base.elements,
        base.properties,
        planar=planar,
        clamped=(0,),
        element_axes=turn @ base.element_axes,
        springs=base.springs,
        body_nodes=(1, 3),
        body_masses=np.stack([body, 2.0 * body]),
    )
    K0, M0 = assemble(s)
    Ks, Ms = assemble_series(s, np.repeat(np.asarray(s.element_axes)[None], 3, axis=0))
    for A0, As in ((K0, Ks), (M0, Ms)):
        assert np.allclose(As, A0.toarray()[None], rtol=0, atol=1e-13 * abs(A0).max())
    # per-sample element matrices: sample k carries k + 1 times the stiffness
    scale = np.arange(1.0, 4.0)[:, None, None, None]
    per_sample = transform_series(s, scale * np.asarray(s.k_local)[None], Ks.shape[0] * [s.element_axes])
    springs = Ks[0] - transform_series(s, s.k_local, [s.element_axes])[0]
    assert np.allclose(per_sample, (Ks - springs) * scale[:, 0], rtol=0, atol=1e-13 * abs(K0).max())
    # element loads: B^T sum_e T_e^T f_e equals the dof map applied to the full vector
    rng = np.random.default_rng(5)
    f = rng.normal(size=(2, s.n_elements, 2 * s.dpn))
    full = np.zeros((2, s.dof_map.shape[0]))
    for e, dofs in enumerate(s.element_dofs):
        full[:, dofs] += np.einsum("ij,nj->ni", _block_diag(s, e), f[:, e])
    F = element_loads_to_global(s, f)
    assert np.allclose(F, full @ s.dof_map.toarray(), rtol=0, atol=1e-14 * np.abs(f).max())


@pytest.mark.parametrize("planar", [True, False])
@pytest.mark.parametrize(("n_samples", "n_elements"), [(1, 3), (40, 16)])
def test_series_rotation_equals_the_einsum_form_in_either_contraction_order(planar, n_samples, n_elements):
    """(R b) R^T or (R (x) R) vec(b), per run of shared frames: the bits of T^T k T by einsum."""
    from flexpin.fem import transform_series
    from flexpin.fem.assembly import _blocks_first

    nodes = np.zeros((n_elements + 1, 3))
    nodes[:, 0] = np.linspace(0.0, A_M, n_elements + 1) ** 1.5  # unequal lengths: distinct matrices
    s = FrameStructure(nodes, chain(n_elements), square(), planar=planar, clamped=(0,))
    rng = np.random.default_rng(7)
    turns = Rotation.from_rotvec(rng.normal(size=(n_samples, 3)) * ([0, 0, 1] if planar else 1)).as_matrix()
    axes = np.repeat(turns[:, None] @ np.asarray(s.element_axes)[None, :1], n_elements, axis=1)
    axes[:, n_elements // 2 :] = turns[:, None] @ np.asarray(s.element_axes)[None, :1]  # two runs, equal
    nb = 2 * s.dpn // 3
    lb = np.asarray(s.k_local).reshape(n_elements, nb, 3, nb, 3)
    r = np.array(axes)
    if planar:
        r[..., 2, :], r[..., :, 2], r[..., 2, 2] = 0.0, 0.0, 1.0
    glob = np.einsum("neip,eapbq,nejq->neaibj", r, lb, r, optimize=True).reshape(
        n_samples, n_elements, 2 * s.dpn, -1
    )
    free = np.flatnonzero(s.dof_map.toarray().any(axis=1))
    expected = np.zeros((n_samples, s.dof_map.shape[0], s.dof_map.shape[0]))
    for e, dofs in enumerate(s.element_dofs):
        expected[:, dofs[:, None], dofs[None, :]] += glob[:, e]
    expected = expected[:, free[:, None], free[None, :]]
    assert np.array_equal(transform_series(s, s.k_local, axes), expected)
    # both orders occur over the parameters (einsum's choice for these shapes)
    assert _blocks_first(r.shape, lb.shape) == (planar or n_samples == 1)


def _block_diag(s, e):
    """T_e^T: the element's rotation on each 3-dof block (planar: the in-plane part and z)."""
    r = np.asarray(s.element_axes[e])
    if s.planar:
        r = np.array([[r[0, 0], r[0, 1], 0.0], [r[1, 0], r[1, 1], 0.0], [0.0, 0.0, 1.0]])
    return np.kron(np.eye(2 * s.dpn // 3), r)


def test_series_assembly_equals_the_sparse_one_with_a_single_dof_support():
    """A support inside an element's dofs drops that dof's entries from the scatter plan."""
    from flexpin.fem.assembly import _element_plan

    nodes = np.zeros((4, 3))
    nodes[:, 0] = np.linspace(0.0, A_M + B_M, 4)
    for supports in ((), ((2, 1),)):
        s = FrameStructure(nodes, chain(3), square(), planar=True, clamped=(0,), supports=supports)
        plan = _element_plan(s.topology, 2, 0, (1, 1, 1))
        # 3 elements x 36 entries, less the clamped node's (1 element, 27) and the support's (2 x 11)
        assert len(plan.targets) == 3 * 36 - 27 - (22 if supports else 0)
        assert plan.weights is None
        K0, M0 = assemble(s)
        Ks, Ms = assemble_series(s, np.asarray(s.element_axes)[None])
        assert np.allclose(Ks[0], K0.toarray(), rtol=0, atol=1e-12 * abs(K0).max())
        assert np.allclose(Ms[0], M0.toarray(), rtol=0, atol=1e-12 * abs(M0).max())


def test_scatter_plans_keep_index_arrays_of_short_stacks_only(monkeypatch):
    """A long stack is scattered with index arrays made for the call: the same sums, nothing kept."""
    import scipy.sparse as sp

    from flexpin.fem import _scatter

    B = sp.csr_matrix(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.5]]))  # clamped, tied rows
    dofs = np.array([[0, 1], [1, 2], [2, 3]])
    plan = _scatter.matrix_plan(B, dofs, np.arange(12).reshape(3, 2, 2))
    values = np.random.default_rng(3).normal(size=(5, 12))
    expected = np.zeros((5, 2, 2))
    for k, d in enumerate(dofs):
        Bd = B.toarray()[d]
        expected += np.einsum("ai,nab,bj->nij", Bd, values[:, 4 * k : 4 * k + 4].reshape(5, 2, 2), Bd)
    kept = plan.apply(values)
    assert len(plan._stacked) == 1
    np.testing.assert_allclose(kept.reshape(5, 2, 2), expected, rtol=1e-14, atol=1e-14)
    monkeypatch.setattr(_scatter, "KEEP_ENTRIES", 0)
    plan._stacked.clear()
    np.testing.assert_array_equal(plan.apply(values), kept)
    assert not plan._stacked


def test_elements_equal_to_round_off_share_their_matrices_and_others_do_not():
    """Evenly spaced nodes give lengths equal up to the last bits: one stiffness for the lot."""
    from flexpin.fem import FrameStructure, elements

    nodes = np.zeros((9, 3))
    nodes[:, 0] = np.linspace(0.0, 0.7, 9)  # 0.0875 m elements, equal to round-off only
    lengths = np.diff(nodes[:, 0])
    assert len(set(lengths.tolist())) > 1
    s = FrameStructure(nodes, chain(8), square(), planar=True, clamped=(0,))
    k_first = elements.stiffness_local(square(), float(lengths[0]), planar=True)
    for k in s.k_local:
        np.testing.assert_array_equal(k, k_first)
    # a length that differs beyond 1e-12 keeps its own matrix
    nodes[-1, 0] += 1e-9
    t = FrameStructure(nodes, chain(8), square(), planar=True, clamped=(0,))
    assert not np.array_equal(t.k_local[-1], t.k_local[0])
    np.testing.assert_array_equal(
        t.k_local[-1], elements.stiffness_local(square(), 0.7 + 1e-9 - nodes[-2, 0], planar=True)
    )
