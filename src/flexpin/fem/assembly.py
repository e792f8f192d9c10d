"""Assembly of a frame structure: K, M (and geometric stiffness, loads) on the free dofs.

K = B^T (sum_e T_e^T k_e T_e + springs) B,  M = B^T (sum_e T_e^T m_e T_e + rigid bodies) B,
F = B^T (sum_e T_e^T f_e + nodal loads). The element matrices k_e, m_e are constant in the element
frame; over a motion only the rotations T_e(t) change. The time-varying path rotates the 3x3 blocks of
every element at every sample with vec(R b R^T) = (R (x) R) vec(b): one matrix product per run of
elements that share their frame (a link), no loop over samples; it scatters onto the free dofs with a
plan built once per topology and kept with it (:meth:`Topology.memo`, :mod:`flexpin.fem._scatter`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from flexpin.errors import ModelError
from flexpin.fem._scatter import ScatterPlan, matrix_plan, vector_plan
from flexpin.fem.elements import geometric_stiffness_local
from flexpin.fem.structure import FrameStructure
from flexpin.fem.topology import Topology

__all__ = [
    "assemble",
    "assemble_series",
    "assemble_geometric",
    "transform_series",
    "element_loads_to_global",
    "nodal_loads",
    "expand",
]

Array = NDArray[np.float64]
_PLANAR = [0, 1, 5]


def _rot_blocks(structure: FrameStructure, axes: Array) -> Array:
    """Per-node-block rotation Q^T (..., 3, 3) mapping local block components to global ones."""
    if structure.planar:
        q = np.zeros(axes.shape)
        q[..., :2, :2] = axes[..., :2, :2]
        q[..., 2, 2] = 1.0
        return q
    return axes


def _check_axes(structure: FrameStructure, element_axes: ArrayLike | None) -> Array:
    if element_axes is None:
        return np.asarray(structure.element_axes)[None]
    axes = np.asarray(element_axes, dtype=float)
    if axes.ndim == 3:
        axes = axes[None]
    ne = structure.n_elements
    if axes.ndim != 4 or axes.shape[1:] != (ne, 3, 3):
        raise ModelError(f"element_axes must be (N, {ne}, 3, 3), got {np.shape(element_axes)}")
    return axes


def _to_global(structure: FrameStructure, local: Array, axes: Array) -> Array:
    """T^T k T for every sample and element: local (ne, ke, ke) or (N, ne, ke, ke) -> (N, ne, ke, ke)."""
    n_blk = 4 if not structure.planar else 2
    r = _rot_blocks(structure, axes)
    ne = structure.n_elements
    lb = local.reshape(local.shape[:-2] + (n_blk, 3, n_blk, 3))
    spec = f"neip,{'eapbq' if local.ndim == 3 else 'neapbq'},nejq->neaibj"
    out = np.empty((len(axes), ne, 3 * n_blk, 3 * n_blk))  # written in place: no copy of the result
    np.einsum(spec, r, lb, r, optimize=True, out=out.reshape(len(axes), ne, n_blk, 3, n_blk, 3))
    return out


def _body_plan(topology: Topology, body_nodes: tuple[int, ...]) -> ScatterPlan:
    """Plan of the rigid-body blocks (nb, dpn, dpn), about their nodes, onto the flattened free M."""

    def make() -> ScatterPlan:
        dpn = topology.dpn
        dofs = np.array([[node * dpn + k for k in range(dpn)] for node in body_nodes], dtype=np.int64)
        sources = np.arange(len(body_nodes) * dpn * dpn).reshape(len(body_nodes), dpn, dpn)
        return matrix_plan(topology.dof_map(), dofs.reshape(-1, dpn), sources)

    return topology.memo(("bodies", body_nodes), make)


def _spring_stiffnesses(structure: FrameStructure) -> tuple[tuple[float, ...], ...]:
    """Each spring's stiffness values [N m/rad], as a hashable key."""
    return tuple(tuple(float(k) for k in s.stiffness_nm_rad) for s in structure.springs)


def _spring_matrix(topology: Topology, stiffness: tuple[tuple[float, ...], ...]) -> sp.csr_matrix:
    """Spring stiffness on the full dofs (constant), springs of ``topology`` with these stiffnesses."""
    dpn, n_nodes = topology.dpn, topology.n_nodes
    n_full = topology.dof_map().shape[0]
    rows, cols, vals = [], [], []
    phi = 0
    for (node_a, node_b, axis), k in zip(topology.springs, stiffness, strict=True):
        if axis is not None and not topology.planar:
            d = n_nodes * dpn + phi
            phi += 1
            rows.append(d)
            cols.append(d)
            vals.append(k[0])
            continue
        if topology.planar:
            kr = np.array([[k[-1]]])  # about z (the last of 3, or the one)
            rot = [2]
        else:
            kr = np.diag(np.broadcast_to(k, (3,)))
            rot = [3, 4, 5]
        dofs = [node_a * dpn + r for r in rot] + [node_b * dpn + r for r in rot]
        block = np.block([[kr, -kr], [-kr, kr]])
        for i, di in enumerate(dofs):
            for j, dj in enumerate(dofs):
                rows.append(di)
                cols.append(dj)
                vals.append(block[i, j])
    return sp.csr_matrix((vals, (rows, cols)), shape=(n_full, n_full))


def _spring_free(topology: Topology, stiffness: tuple[tuple[float, ...], ...]) -> Array:
    """Spring stiffness on the free dofs, dense (nf, nf), read-only (kept per stiffness values)."""

    def make() -> Array:
        B = topology.dof_map()
        out = (B.T @ _spring_matrix(topology, stiffness) @ B).tocsr()
        dense = ((out + out.T) * 0.5).toarray()
        dense.flags.writeable = False
        return dense

    return topology.memo(("springs", stiffness), make)


def _body_part(structure: FrameStructure, masses: Array) -> Array:
    return masses[..., _PLANAR, :][..., :, _PLANAR] if structure.planar else masses


def _reduce(structure: FrameStructure, full: sp.spmatrix) -> sp.csr_matrix:
    B = structure.dof_map
    out = (B.T @ full @ B).tocsr()
    return ((out + out.T) * 0.5).tocsr()


def _scatter_full(structure: FrameStructure, mats: Array, dofs: NDArray[np.int64]) -> sp.coo_matrix:
    n_full = structure.dof_map.shape[0]
    p = dofs.shape[1]
    rows = np.repeat(dofs, p, axis=1).ravel()
    cols = np.tile(dofs, (1, p)).ravel()
    return sp.coo_matrix((mats.ravel(), (rows, cols)), shape=(n_full, n_full))


def assemble(structure: FrameStructure) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Assemble the stiffness and mass of the structure in its own element frames.

    Args:
        structure: The frame structure.

    Returns:
        (K, M): scipy sparse CSR (nf, nf) on the free dofs [N/m, N, N m; kg, kg m, kg m^2].
    """
    axes = np.asarray(structure.element_axes)[None]
    k_g = _to_global(structure, np.asarray(structure.k_local), axes)[0]
    m_g = _to_global(structure, np.asarray(structure.m_local), axes)[0]
    springs = _spring_matrix(structure.topology, _spring_stiffnesses(structure))
    K_full = _scatter_full(structure, k_g, structure.element_dofs).tocsr() + springs
    M_full = _scatter_full(structure, m_g, structure.element_dofs).tocsr()
    if structure.body_nodes:
        dpn = structure.dpn
        dofs = np.array([[b * dpn + k for k in range(dpn)] for b in structure.body_nodes])
        M_full = M_full + _scatter_full(
            structure, _body_part(structure, np.asarray(structure.body_masses)), dofs
        )
    return _reduce(structure, K_full), _reduce(structure, M_full)


def assemble_geometric(structure: FrameStructure, axial_force_n: ArrayLike) -> sp.csr_matrix:
    """Assemble the geometric stiffness K_G for element axial forces N_e (tension positive).

    Args:
        structure: The frame structure.
        axial_force_n: (ne,) axial force of each element [N].

    Returns:
        K_G: scipy sparse CSR (nf, nf); buckling where K + lambda K_G is singular.
    """
    n = np.asarray(axial_force_n, dtype=float)
    if n.shape != (structure.n_elements,):
        raise ModelError(
            f"assemble_geometric: axial_force_n must be ({structure.n_elements},), got {n.shape}"
        )
    local = np.array(
        [
            geometric_stiffness_local(L, f, structure.planar)
            for L, f in zip(structure.lengths_m, n, strict=True)
        ]
    )
    kg = _to_global(structure, local, np.asarray(structure.element_axes)[None])[0]
    return _reduce(structure, _scatter_full(structure, kg, structure.element_dofs).tocsr())


def _frame_runs(axes: Array) -> list[tuple[int, int]]:
    """Runs [e0, e1) of consecutive elements whose frames are equal at every sample (e.g. one link)."""
    same = np.all(axes[:, 1:] == axes[:, :-1], axis=(0, 2, 3))
    bounds = [0, *(np.flatnonzero(~same) + 1).tolist(), axes.shape[1]]
    return list(zip(bounds[:-1], bounds[1:], strict=False))


def _element_blocks(structure: FrameStructure, locals_: list[Array]) -> Array:
    """The element matrices stacked (..., ne, n_mats, nb, 3, nb, 3).

    Entry [e, m, a, p, b, q] is (p, q) of block (a, b) of matrix m of element e; ``...`` is (N,) when a
    matrix varies per sample.
    """
    nb, ne = 2 * structure.dpn // 3, structure.n_elements
    lead = max(m.shape[:-3] for m in locals_)
    stack = np.stack([np.broadcast_to(m, (*lead, *m.shape[-3:])) for m in locals_], axis=-3)
    return stack.reshape(*lead, ne, len(locals_), nb, 3, nb, 3)


def _blocks_first(r_shape: tuple[int, ...], local_shape: tuple[int, ...]) -> bool:
    """Whether ``np.einsum(..., optimize=True)`` contracts R with the blocks first, (R b) R^T.

    Its optimizer forms R (x) R first only for constant 12 x 12 (spatial) element matrices over more
    than one sample (the order it picks for ``neip,eapbq,nejq->neaibj``, checked for 1 to 32768
    samples and 1 to 64 elements); the same order here gives the same bits.
    """
    per_sample = len(local_shape) == 6
    return per_sample or local_shape[-2] != 4 or r_shape[0] < 2


def _rotated_blocks(
    structure: FrameStructure, locals_: list[Array], axes: Array
) -> tuple[Array, tuple[int, int, int]]:
    """Blocks R b R^T of every element matrix at every sample, flattened (N, 9 * ne * n_mats * nb * nb).

    R is the block rotation of the element at the sample. Entry (i, j) of block (a, b) of matrix m of
    element e sits at ``i * s_i + j * s_j + c * s_c``, c = ((e n_mats + m) nb + a) nb + b the block's
    column; returns the values and (s_i, s_j, s_c). Per run of elements that share their frame: either
    (R b) R^T, two 3-term products, or (R (x) R) vec(b), one 9-term product, in the order einsum's
    optimizer picks for ``neip,eapbq,nejq->neaibj`` (the same bits as that form).
    """
    blocks = _element_blocks(structure, locals_)
    k = blocks.ndim - 6  # 1 when the matrices vary per sample
    lead, ne, nb = blocks.shape[:k], structure.n_elements, 2 * structure.dpn // 3
    cols = len(locals_) * nb * nb  # block columns per element
    r = _rot_blocks(structure, axes)
    n = max([len(axes), *lead])
    if _blocks_first(r.shape, blocks.shape[: k + 1] + blocks.shape[k + 2 :]):
        # [..., p, (e, m, a, b, q)]: first sum over p with R, then over q with R^T
        rows = blocks.transpose(*range(k), k + 3, k, k + 1, k + 2, k + 4, k + 5).reshape(*lead, 3, -1)
        out = np.empty((n, 3, ne * cols, 3))
        for e0, e1 in _frame_runs(axes):
            rg = r[:, e0]
            part = rows[..., e0 * cols * 3 : e1 * cols * 3]
            t1 = rg.reshape(-1, 3) @ part if part.ndim == 2 else rg @ part  # (R b)_iq
            t1 = t1.reshape(n, 3 * (e1 - e0) * cols, 3)
            out[:, :, e0 * cols : e1 * cols] = (t1 @ np.swapaxes(rg, 1, 2)).reshape(n, 3, -1, 3)
        return out.reshape(n, -1), (3 * ne * cols, 1, 3)
    # [..., (p, q), (e, m, a, b)]: one sum over (p, q) with (R (x) R)[(i, j), (p, q)] = r_ip r_jq
    vec = blocks.transpose(*range(k), k + 3, k + 5, k, k + 1, k + 2, k + 4).reshape(*lead, 9, -1)
    out = np.empty((n, 9, ne * cols))
    for e0, e1 in _frame_runs(axes):
        rr = r[:, e0, :, None, :, None] * r[:, e0, None, :, None, :]
        part = vec[..., e0 * cols : e1 * cols]
        if part.ndim == 2:  # constant matrices: one product over samples and 3x3 entries
            out[:, :, e0 * cols : e1 * cols] = (rr.reshape(-1, 9) @ part).reshape(n, 9, -1)
        else:
            out[:, :, e0 * cols : e1 * cols] = rr.reshape(-1, 9, 9) @ part
    return out.reshape(n, -1), (3 * ne * cols, ne * cols, 1)


def _element_plan(topology: Topology, n_mats: int, which: int, strides: tuple[int, int, int]) -> ScatterPlan:
    """Plan of element matrix ``which`` of ``n_mats`` (layout of :func:`_rotated_blocks`) onto free K."""

    def make() -> ScatterPlan:
        dofs = topology.element_dofs()
        ne, ke = dofs.shape
        nb = ke // 3
        e, r, c = np.ix_(np.arange(ne), np.arange(ke), np.arange(ke))
        column = ((e * n_mats + which) * nb + r // 3) * nb + c // 3
        sources = (r % 3) * strides[0] + (c % 3) * strides[1] + column * strides[2]
        return matrix_plan(topology.dof_map(), dofs, sources)

    return topology.memo(("elements", n_mats, which, strides), make)


def _series(structure: FrameStructure, locals_: list[Array], axes: Array) -> list[Array]:
    """sum_e B_e^T T_e^T k_e T_e B_e at every sample for each element-matrix set in ``locals_``."""
    if not structure.n_elements:  # springs and rigid bodies only
        n = max([len(axes), *(len(m) for m in locals_ if m.ndim == 4)])
        return [np.zeros((n, structure.n_free, structure.n_free)) for _ in locals_]
    glob, strides = _rotated_blocks(structure, locals_, axes)
    nf, n = structure.n_free, len(glob)
    plans = [_element_plan(structure.topology, len(locals_), m, strides) for m in range(len(locals_))]
    return [plan.apply(glob).reshape(n, nf, nf) for plan in plans]


def transform_series(structure: FrameStructure, local: ArrayLike, element_axes: ArrayLike) -> Array:
    """Rotate element matrices to the global frame at every sample and assemble on the free dofs.

    Args:
        structure: Topology and dof map.
        local: (ne, ke, ke) constant or (N, ne, ke, ke) per-sample element matrices, element frame.
        element_axes: (N, ne, 3, 3) element frames at each sample.

    Returns:
        (N, nf, nf) dense stack sum_e B_e^T T_e^T k_e T_e B_e.
    """
    axes = _check_axes(structure, element_axes)
    mats = np.asarray(local, dtype=float)
    ke = 2 * structure.dpn
    ne = structure.n_elements
    if mats.shape[-3:] != (ne, ke, ke) or mats.ndim not in (3, 4):
        raise ModelError(f"transform_series: local must be ({ne}, {ke}, {ke}) or (N, ...), got {mats.shape}")
    return _series(structure, [mats], axes)[0]


def assemble_series(
    structure: FrameStructure, element_axes: ArrayLike, body_masses: ArrayLike | None = None
) -> tuple[Array, Array]:
    """Stiffness and mass stacks of the same structure at N configurations.

    Args:
        structure: Topology, properties, springs, supports (springs and supports fixed in the world).
        element_axes: (N, ne, 3, 3) element frames at each sample.
        body_masses: (N, nb, 6, 6) rigid-body masses about their nodes, global frame; ``None`` keeps
            ``structure.body_masses`` at every sample.

    Returns:
        (K, M): dense (N, nf, nf) stacks.
    """
    axes = _check_axes(structure, element_axes)
    n_samples, nf = len(axes), structure.n_free
    K, M = _series(structure, [np.asarray(structure.k_local), np.asarray(structure.m_local)], axes)
    if structure.springs:
        K += _spring_free(structure.topology, _spring_stiffnesses(structure))[None]
    nb = len(structure.body_nodes)
    if nb:
        bodies = structure.body_masses if body_masses is None else body_masses
        masses = np.asarray(bodies, dtype=float)
        if masses.ndim == 3:
            masses = np.broadcast_to(masses, (n_samples, *masses.shape))
        if masses.shape != (n_samples, nb, 6, 6):
            raise ModelError(
                f"assemble_series: body_masses must be ({n_samples}, {nb}, 6, 6), got {masses.shape}"
            )
        flat = _body_part(structure, masses).reshape(n_samples, -1)
        _body_plan(structure.topology, structure.body_nodes).add_to(M.reshape(n_samples, nf * nf), flat)
    return K, M


def element_loads_to_global(
    structure: FrameStructure, f_local: ArrayLike, element_axes: ArrayLike | None = None
) -> Array:
    """Element load vectors (element frame) to free-dof load vectors: F = B^T sum_e T_e^T f_e.

    Args:
        structure: The frame structure.
        f_local: (N, ne, 2 dpn) or (ne, 2 dpn) equivalent nodal loads of each element [N, N m].
        element_axes: (N, ne, 3, 3) frames; ``None`` uses ``structure.element_axes``.

    Returns:
        (N, nf) loads (N = 1 for a 2-D input).
    """
    f = np.asarray(f_local, dtype=float)
    ne, ke = structure.n_elements, 2 * structure.dpn
    if f.ndim == 2:
        f = f[None]
    if f.ndim != 3 or f.shape[1:] != (ne, ke):
        raise ModelError(f"element loads must be (N, {ne}, {ke}), got {np.shape(f_local)}")
    axes = _check_axes(structure, element_axes)
    if len(axes) not in (1, len(f)):
        raise ModelError(f"element_axes has {len(axes)} samples, loads have {len(f)}")
    r = _rot_blocks(structure, axes)
    fb = f.reshape(len(f), ne, ke // 3, 3)
    glob = fb @ np.swapaxes(r, -1, -2)  # [n, e, a, i] = sum_p r_ip f_ap
    return _element_vector_plan(structure.topology).apply(glob.reshape(len(f), ne * ke))


def _element_vector_plan(topology: Topology) -> ScatterPlan:
    """Plan of element vectors (ne, 2 dpn), flattened, onto the free dofs."""

    def make() -> ScatterPlan:
        dofs = topology.element_dofs()
        return vector_plan(topology.dof_map(), dofs, np.arange(dofs.size).reshape(dofs.shape))

    return topology.memo("element vectors", make)


def _node_vector_plan(topology: Topology) -> ScatterPlan:
    """Plan of nodal vectors (n, dpn), flattened, onto the free dofs."""

    def make() -> ScatterPlan:
        dofs = np.arange(topology.n_nodes * topology.dpn).reshape(topology.n_nodes, topology.dpn)
        return vector_plan(topology.dof_map(), dofs, dofs)

    return topology.memo("node vectors", make)


def _node_map(topology: Topology) -> sp.csr_matrix:
    """The rows of the dof map B of the nodes' dofs (n * dpn, nf), CSR (not to be modified)."""
    return topology.memo("node map", lambda: topology.dof_map()[: topology.n_nodes * topology.dpn].tocsr())


def nodal_loads(structure: FrameStructure, f_nodal: ArrayLike) -> Array:
    """Nodal forces/moments (global frame) to free-dof loads: F = B^T f_full.

    Args:
        structure: The frame structure.
        f_nodal: (N, n, dpn) or (n, dpn) nodal loads [N, N m], dof order as the structure.

    Returns:
        (N, nf) loads.
    """
    f = np.asarray(f_nodal, dtype=float)
    n, dpn = structure.n_nodes, structure.dpn
    if f.ndim == 2:
        f = f[None]
    if f.ndim != 3 or f.shape[1:] != (n, dpn):
        raise ModelError(f"nodal loads must be (N, {n}, {dpn}), got {np.shape(f_nodal)}")
    return _node_vector_plan(structure.topology).apply(f.reshape(len(f), n * dpn))


def expand(structure: FrameStructure, u_free: ArrayLike) -> Array:
    """Free-dof vectors to nodal fields: u_full = B u_free, reshaped.

    Args:
        structure: The frame structure.
        u_free: (N, nf) or (nf,) free-dof values.

    Returns:
        (N, n, dpn) or (n, dpn) nodal displacements and rotations [m, rad].
    """
    u = np.asarray(u_free, dtype=float)
    nf = structure.n_free
    if u.shape[-1:] != (nf,) or u.ndim not in (1, 2):
        raise ModelError(f"free-dof vector must be (N, {nf}) or ({nf},), got {u.shape}")
    n, dpn = structure.n_nodes, structure.dpn
    full = np.asarray(_node_map(structure.topology) @ np.atleast_2d(u).T).T
    out = full.reshape(-1, n, dpn)
    return out[0] if u.ndim == 1 else out
