"""Rigid links between nodes: exact master-slave constraints as a transformation of the free dofs.

A rigid link makes a slave node move with its master as one rigid body (small rotations):

    u_s = u_m + theta_m x r,   theta_s = theta_m      (r: from the master to the slave node)

(planar: u_s = u_m + theta_z (-r_y, r_x)). The offset r follows the configuration, so the constraint is
a per-sample transformation of the assembled free dofs, ``u_free = T(t) u_red``, and the reduced
matrices are ``T^T K T``, ``T^T M T``, loads ``T^T F``. Loads on the slave node are thus carried to the
master with their moment arm, and the slave's inertia joins the master's: the link is exactly rigid,
with no penalty stiffness.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexpin.errors import ModelError
from flexpin.fem.structure import FrameStructure

__all__ = ["RigidLink", "rigid_link_transform", "reduce_series"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class RigidLink:
    """A rigid body joining two nodes: the slave's dofs follow the master's.

    Attributes:
        master: The node that keeps its dofs.
        slave: The node whose dofs are eliminated (all of them must be free in the structure).
    """

    master: int
    slave: int

    def __post_init__(self) -> None:
        if self.master == self.slave:
            raise ModelError(f"RigidLink: master and slave must differ, got {self.master}")


def _follow(offset: Array, planar: bool) -> Array:
    """(N, dpn, dpn) map from master dofs to slave dofs for offsets r (N, 3)."""
    n = len(offset)
    if planar:
        C = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
        C[:, 0, 2], C[:, 1, 2] = -offset[:, 1], offset[:, 0]
        return C
    C = np.broadcast_to(np.eye(6), (n, 6, 6)).copy()
    x, y, z = offset[:, 0], offset[:, 1], offset[:, 2]
    # theta x r = -S(r) theta
    C[:, 0, 4], C[:, 0, 5] = z, -y
    C[:, 1, 3], C[:, 1, 5] = -z, x
    C[:, 2, 3], C[:, 2, 4] = y, -x
    return C


def rigid_link_transform(
    structure: FrameStructure, links: tuple[RigidLink, ...], offsets_m: ArrayLike
) -> tuple[Array, NDArray[np.int64]]:
    """The per-sample transformation from reduced dofs to the structure's free dofs.

    Args:
        structure: The structure without the constraints (slave nodes free, typically joined to the
            rest only by the links).
        links: The rigid links, each master resolved before it is used as a slave's master.
        offsets_m: (N, n_links, 3) vector r from master to slave node, global frame [m] (planar:
            x, y used).

    Returns:
        ``(T, kept)``: T (N, nf, nr) with ``u_free = T u_red``, and the free-dof indices kept as the
        reduced dofs (in order).

    Raises:
        ModelError: Bad shapes, or a slave dof that is not a plain free dof.
    """
    r = np.asarray(offsets_m, dtype=float)
    if r.ndim != 3 or r.shape[1:] != (len(links), 3):
        raise ModelError(f"rigid_link_transform: offsets_m must be (N, {len(links)}, 3), got {r.shape}")
    dpn, nf = structure.dpn, structure.n_free
    B = structure.dof_map.toarray()[: structure.n_nodes * dpn]
    slave_cols: list[int] = []
    for link in links:
        for k in range(dpn):
            row = B[link.slave * dpn + k]
            cols = np.flatnonzero(row)
            if len(cols) != 1 or row[cols[0]] != 1.0 or np.count_nonzero(B[:, cols[0]]) != 1:
                raise ModelError(
                    f"rigid_link_transform: dof {k} of slave node {link.slave} is not a plain free dof "
                    "(clamped, tied or shared): a slave node must be free"
                )
            slave_cols.append(int(cols[0]))
    if len(set(slave_cols)) != len(slave_cols):
        raise ModelError("rigid_link_transform: a node is the slave of two rigid links")
    kept = np.array([c for c in range(nf) if c not in set(slave_cols)], dtype=np.int64)
    n = r.shape[0]
    T = np.zeros((n, nf, len(kept)))
    T[:, kept, np.arange(len(kept))] = 1.0
    for i, link in enumerate(links):
        master_rows = B[link.master * dpn + np.arange(dpn)]  # (dpn, nf): u_m = B_m u_free
        u_master = np.einsum("df,nfr->ndr", master_rows, T)  # u_m in reduced dofs
        cols = slave_cols[i * dpn : (i + 1) * dpn]
        T[:, cols, :] = np.einsum("nde,ner->ndr", _follow(r[:, i], structure.planar), u_master)
    return T, kept


def reduce_series(T: Array, *stacks: Array) -> tuple[Array, ...]:
    """Apply ``u_free = T u_red`` to (N, nf, nf) matrices (T^T A T) and (N, nf) vectors (T^T f)."""
    out = []
    for a in stacks:
        if a.ndim == 3:
            out.append(np.einsum("nfr,nfg,ngs->nrs", T, a, T, optimize=True))
        else:
            out.append(np.einsum("nfr,nf->nr", T, a))
    return tuple(out)
