"""Assembly of a frame structure: K, M (and geometric stiffness, loads) on the free dofs.

K = B^T (sum_e T_e^T k_e T_e + springs) B,  M = B^T (sum_e T_e^T m_e T_e + rigid bodies) B,
F = B^T (sum_e T_e^T f_e + nodal loads). The element matrices k_e, m_e are constant in the element
frame; over a motion only the rotations T_e(t) change, so the time-varying path transforms all samples
and elements at once (einsum) and scatters with one precomputed sparse product (no loop over samples).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from flexpin.errors import ModelError
from flexpin.fem.elements import geometric_stiffness_local
from flexpin.fem.structure import FrameStructure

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
    path = _einsum_path(spec, r.shape, lb.shape, r.shape)
    np.einsum(spec, r, lb, r, optimize=path, out=out.reshape(len(axes), ne, n_blk, 3, n_blk, 3))
    return out


@lru_cache(maxsize=32)
def _einsum_path(spec: str, *shapes: tuple[int, ...]) -> list[str | tuple[int, ...]]:
    """The contraction order ``optimize=True`` picks for operands of these shapes, found once."""
    operands = [np.broadcast_to(0.0, shape) for shape in shapes]
    return np.einsum_path(spec, *operands, optimize=True)[0]


@lru_cache(maxsize=32)
def _body_scatter(structure: FrameStructure) -> sp.csr_matrix:
    """Sparse map from the flattened rigid-body blocks (about their nodes) to the flattened free M."""
    B = structure.dof_map.tocsr()
    dpn = structure.dpn
    body_blocks = [B[node * dpn + np.arange(dpn)].toarray() for node in structure.body_nodes]
    if not body_blocks:
        return sp.csr_matrix((structure.n_free**2, 0))
    return sp.hstack([sp.csr_matrix(np.kron(b, b).T) for b in body_blocks]).tocsr()


def _spring_matrix(structure: FrameStructure) -> sp.csr_matrix:
    """Spring stiffness on the full dofs (constant)."""
    dpn, n_nodes = structure.dpn, structure.n_nodes
    n_full = structure.dof_map.shape[0]
    rows, cols, vals = [], [], []
    phi = 0
    for s in structure.springs:
        if s.axis is not None and not structure.planar:
            d = n_nodes * dpn + phi
            phi += 1
            rows.append(d)
            cols.append(d)
            vals.append(float(s.stiffness_nm_rad[0]))
            continue
        if structure.planar:
            kr = np.array([[float(s.stiffness_nm_rad[-1])]])  # about z (the last of 3, or the one)
            rot = [2]
        else:
            kr = np.diag(np.broadcast_to(s.stiffness_nm_rad, (3,)))
            rot = [3, 4, 5]
        dofs = [s.node_a * dpn + r for r in rot] + [s.node_b * dpn + r for r in rot]
        block = np.block([[kr, -kr], [-kr, kr]])
        for i, di in enumerate(dofs):
            for j, dj in enumerate(dofs):
                rows.append(di)
                cols.append(dj)
                vals.append(block[i, j])
    return sp.csr_matrix((vals, (rows, cols)), shape=(n_full, n_full))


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
    K_full = _scatter_full(structure, k_g, structure.element_dofs).tocsr() + _spring_matrix(structure)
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
    glob = _to_global(structure, mats, axes)
    B, rows = _free_map(structure)
    if rows is not None:  # B selects dofs: add each element straight onto the free dofs
        out = np.zeros((len(axes), structure.n_free, structure.n_free))
        for e, local_rows, local_cols, free_rows, free_cols in _element_scatter(structure):
            out[:, free_rows, free_cols] += glob[:, e][:, local_rows, local_cols]
        return out
    n_full = structure.dof_map.shape[0]
    full = np.zeros((len(axes), n_full, n_full))
    for e, dofs in enumerate(structure.element_dofs):  # a loop over elements, vectorised over samples
        full[:, dofs[:, None], dofs[None, :]] += glob[:, e]
    return B.T @ full @ B


@lru_cache(maxsize=32)
def _element_free_dofs(structure: FrameStructure) -> tuple[tuple[NDArray[np.int64], NDArray[np.int64]], ...]:
    """Per element: positions of its free dofs in the element vector, and their free-dof indices."""
    _, rows = _free_map(structure)
    free_of = {int(r): k for k, r in enumerate(rows)}  # type: ignore[arg-type]
    out = []
    for dofs in structure.element_dofs:
        pairs = [(i, free_of[int(d)]) for i, d in enumerate(dofs) if int(d) in free_of]
        out.append(
            (np.array([p[0] for p in pairs], dtype=np.int64), np.array([p[1] for p in pairs], dtype=np.int64))
        )
    return tuple(out)


_Index = slice | NDArray[np.int64]


def _block_index(idx: NDArray[np.int64]) -> tuple[_Index, _Index]:
    """Row and column indices of the block idx x idx: slices when idx is a run (no copies), else arrays."""
    if np.all(np.diff(idx) == 1):
        run = slice(int(idx[0]), int(idx[-1]) + 1)
        return run, run
    return idx[:, None], idx[None, :]


@lru_cache(maxsize=32)
def _element_scatter(structure: FrameStructure) -> tuple[tuple[int, _Index, _Index, _Index, _Index], ...]:
    """Per element with free dofs: (e, rows, cols in the element matrix, rows, cols in the free matrix)."""
    return tuple(
        (e, *_block_index(local_idx), *_block_index(free_idx))
        for e, (local_idx, free_idx) in enumerate(_element_free_dofs(structure))
        if len(free_idx)
    )


@lru_cache(maxsize=32)
def _free_map(structure: FrameStructure) -> tuple[Array, NDArray[np.int64] | None]:
    """Dense B (n_full, nf), and the full-dof index of each free dof when B merely selects dofs."""
    B = structure.dof_map.toarray()
    ones = np.count_nonzero(B, axis=0) == 1
    rows = np.argmax(B != 0, axis=0)
    selects = np.all(ones) and np.all(B[rows, np.arange(B.shape[1])] == 1.0)
    if selects and len(set(rows)) == len(rows) and np.count_nonzero(B) == B.shape[1]:
        return B, rows
    return B, None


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
    K = transform_series(structure, structure.k_local, axes)
    M = transform_series(structure, structure.m_local, axes)
    if structure.springs:
        K += _reduce(structure, _spring_matrix(structure)).toarray()[None]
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
        g_body = _body_scatter(structure)
        flat = _body_part(structure, masses).reshape(n_samples, -1)
        M += np.asarray(g_body @ flat.T).T.reshape(n_samples, nf, nf)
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
    glob = np.einsum("neip,neap->neai", np.broadcast_to(r, (len(f), *r.shape[1:])), fb)
    n_full = structure.dof_map.shape[0]
    full = np.zeros((len(f), n_full))
    flat = glob.reshape(len(f), ne, ke)
    for e, dofs in enumerate(structure.element_dofs):
        full[:, dofs] += flat[:, e]
    B, rows = _free_map(structure)
    return np.ascontiguousarray(full[:, rows]) if rows is not None else full @ B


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
    B = structure.dof_map[: n * dpn]
    return np.asarray(B.T @ f.reshape(len(f), -1).T).T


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
    full = np.asarray(structure.dof_map[: n * dpn] @ np.atleast_2d(u).T).T
    out = full.reshape(-1, n, dpn)
    return out[0] if u.ndim == 1 else out
