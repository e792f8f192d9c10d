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

__all__ = ["RigidLink", "RigidLinkMap", "rigid_link_transform"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class RigidLink:
    """A rigid body joining two nodes: the slave's dofs follow the master's.

    Attributes:
        master: The node that keeps its dofs.
        slave: The node whose dofs are eliminated (all of them must be free in the structure; nodes
            tied to the slave, e.g. by a joint spring, follow it).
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


@dataclass(frozen=True, eq=False)
class RigidLinkMap:
    """The transformation ``u_free = T(t) u_red`` of rigid links, kept in its sparse form.

    T selects the kept free dofs (identity) and gives the slave dofs as ``u_slave = C(t) u_red``.

    Attributes:
        n_free: Free dofs nf of the unconstrained structure.
        kept: (nr,) free-dof indices kept as the reduced dofs, in order.
        slaves: (ns,) free-dof indices of the slave dofs.
        C: (N, ns, nr) slave dofs in terms of the reduced dofs at each sample.
    """

    n_free: int
    kept: NDArray[np.int64]
    slaves: NDArray[np.int64]
    C: Array

    @property
    def n_reduced(self) -> int:
        """Reduced dofs nr."""
        return len(self.kept)

    def dense(self, k: slice = slice(None)) -> Array:
        """T at samples ``k`` as a dense (n, nf, nr) array."""
        C = self.C[k]
        T = np.zeros((len(C), self.n_free, self.n_reduced))
        T[:, self.kept, np.arange(self.n_reduced)] = 1.0
        T[:, self.slaves] = C
        return T

    def expand(self, u_red: Array, k: slice = slice(None)) -> Array:
        """Reduced vectors (n, nr) at samples ``k`` to free-dof vectors (n, nf): T u."""
        u = np.asarray(u_red, dtype=float)
        out = np.zeros((len(u), self.n_free))
        out[:, self.kept] = u
        out[:, self.slaves] = np.einsum("nsr,nr->ns", self.C[k], u)
        return out

    def reduce(self, a: Array, k: slice = slice(None)) -> Array:
        """T^T A T of (n, nf, nf) matrices or T^T f of (n, nf) vectors at samples ``k``.

        With A split into kept (k) and slave (s) blocks: T^T A T = A_kk + A_ks C + C^T A_sk + C^T A_ss C;
        C has few nonzero columns (the masters' dofs), so only those are touched.
        """
        C, kk, ss = self.C[k], self.kept, self.slaves
        cc = np.flatnonzero(np.any(C != 0.0, axis=(0, 1)))
        Cc = C[:, :, cc]
        if a.ndim == 2:
            out = a[:, kk]
            out[:, cc] += np.einsum("nsr,ns->nr", Cc, a[:, ss])
            return out
        out = a[:, kk[:, None], kk[None, :]]
        A_ks = a[:, kk[:, None], ss[None, :]]
        A_ss = a[:, ss[:, None], ss[None, :]]
        Cct = np.swapaxes(Cc, 1, 2)
        out[:, :, cc] += A_ks @ Cc
        out[:, cc, :] += Cct @ a[:, ss[:, None], kk[None, :]]
        out[:, cc[:, None], cc[None, :]] += Cct @ (A_ss @ Cc)
        return out


def rigid_link_transform(
    structure: FrameStructure, links: tuple[RigidLink, ...], offsets_m: ArrayLike
) -> RigidLinkMap:
    """The per-sample transformation from reduced dofs to the structure's free dofs.

    Args:
        structure: The structure without the constraints (slave nodes free, typically joined to the
            rest only by the links).
        links: The rigid links, each master resolved before it is used as a slave's master.
        offsets_m: (N, n_links, 3) vector r from master to slave node, global frame [m] (planar:
            x, y used).

    Returns:
        The :class:`RigidLinkMap` (``u_free = T u_red``).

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
            if len(cols) != 1 or row[cols[0]] != 1.0:
                raise ModelError(
                    f"rigid_link_transform: dof {k} of slave node {link.slave} is not a plain free dof "
                    "(clamped or tied to another node): a slave node must be free"
                )
            slave_cols.append(int(cols[0]))
    if len(set(slave_cols)) != len(slave_cols):
        raise ModelError("rigid_link_transform: a node is the slave of two rigid links")
    kept = np.array([c for c in range(nf) if c not in set(slave_cols)], dtype=np.int64)
    slaves = np.array(slave_cols, dtype=np.int64)
    n = r.shape[0]
    # T rows of every free dof, in reduced dofs; only the rows of masters and slaves are needed
    C = np.zeros((n, len(slaves), len(kept)))
    position = {int(c): i for i, c in enumerate(kept)}
    for i, link in enumerate(links):
        master_rows = B[link.master * dpn + np.arange(dpn)]  # (dpn, nf): u_m = B_m u_free
        u_master = np.zeros((n, dpn, len(kept)))
        for d, row in enumerate(master_rows):
            for c in np.flatnonzero(row):
                if int(c) in position:
                    u_master[:, d, position[int(c)]] += row[c]
                else:  # the master's dof is itself a slave dof resolved earlier
                    j = slave_cols.index(int(c))
                    u_master[:, d] += row[c] * C[:, j]
        C[:, i * dpn : (i + 1) * dpn] = np.einsum(
            "nde,ner->ndr", _follow(r[:, i], structure.planar), u_master
        )
    return RigidLinkMap(nf, kept, slaves, C)
