"""Rigid links between nodes: exact master-slave constraints as a transformation of the free dofs.

A rigid link makes a slave node move with its master as one rigid body (small rotations):

    u_s = u_m + theta_m x r,   theta_s = theta_m      (r: from the master to the slave node)

(planar: u_s = u_m + theta_z (-r_y, r_x)). The offset r follows the configuration, so the constraint is
a per-sample transformation of the assembled free dofs, ``u_free = T(t) u_red``, and the reduced
matrices are ``T^T K T``, ``T^T M T``, loads ``T^T F``. Loads on the slave node are thus carried to the
master with their moment arm, and the slave's inertia joins the master's: the link is exactly rigid,
with no penalty stiffness.

A hinge makes a node turn with another about an axis that may turn with the configuration (a joint
whose axis the joints before it move):

    theta_b = theta_a + a(t) phi      (a(t): unit axis at the sample; phi: a new reduced dof)

so a ball spring of equal stiffness k about every axis between the two nodes (a
:class:`~flexpin.fem.RotationalSpring` without axis, which ties their translations) becomes the one-axis
spring k phi^2 / 2 of the joint at every sample, exactly: the spring energy k |theta_b - theta_a|^2 / 2
does not depend on the axes it is written in.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexpin.errors import ModelError
from flexpin.fem.structure import FrameStructure

__all__ = ["RigidLink", "Hinge", "RigidLinkMap", "rigid_link_transform", "constraint_transform"]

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


@dataclass(frozen=True)
class Hinge:
    """Node b's rotations follow node a's plus one rotation phi about a per-sample axis (spatial only).

    Attributes:
        node_a: The node that keeps its dofs.
        node_b: The node whose rotation dofs are eliminated (they must be plain free dofs; its
            translations are left as the structure has them, e.g. tied to node a's by a spring).
    """

    node_a: int
    node_b: int

    def __post_init__(self) -> None:
        if self.node_a == self.node_b:
            raise ModelError(f"Hinge: node_a and node_b must differ, got {self.node_a}")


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

    T selects the kept free dofs (identity) and gives the slave dofs as ``u_slave = C(t) u_red``. The
    reduced dofs are the kept free dofs, in order, then ``extra`` new ones (the hinges' angles phi).

    Attributes:
        n_free: Free dofs nf of the unconstrained structure.
        kept: (nk,) free-dof indices kept as the first reduced dofs, in order.
        slaves: (ns,) free-dof indices of the slave dofs.
        C: (N, ns, nr) slave dofs in terms of the reduced dofs at each sample.
        extra: Reduced dofs that are no free dof (one per hinge, after the kept ones).
    """

    n_free: int
    kept: NDArray[np.int64]
    slaves: NDArray[np.int64]
    C: Array
    extra: int = 0

    @property
    def n_reduced(self) -> int:
        """Reduced dofs nr."""
        return len(self.kept) + self.extra

    def dense(self, k: slice = slice(None)) -> Array:
        """T at samples ``k`` as a dense (n, nf, nr) array."""
        C = self.C[k]
        T = np.zeros((len(C), self.n_free, self.n_reduced))
        T[:, self.kept, np.arange(len(self.kept))] = 1.0
        T[:, self.slaves] = C
        return T

    def expand(self, u_red: Array, k: slice = slice(None)) -> Array:
        """Reduced vectors (n, nr) at samples ``k`` to free-dof vectors (n, nf): T u."""
        u = np.asarray(u_red, dtype=float)
        out = np.zeros((len(u), self.n_free))
        out[:, self.kept] = u[:, : len(self.kept)]
        out[:, self.slaves] = np.einsum("nsr,nr->ns", self.C[k], u)
        return out

    def reduce(self, a: Array, k: slice = slice(None)) -> Array:
        """T^T A T of (n, nf, nf) matrices or T^T f of (n, nf) vectors at samples ``k``.

        With A split into kept (k) and slave (s) blocks: T^T A T = A_kk + A_ks C + C^T A_sk + C^T A_ss C;
        C has few nonzero columns (the masters' dofs), so only those are touched.
        """
        C, kk, ss, nk = self.C[k], self.kept, self.slaves, len(self.kept)
        cc = np.flatnonzero(np.any(C != 0.0, axis=(0, 1)))
        Cc = C[:, :, cc]
        if a.ndim == 2:
            out = _pad(a[:, kk], self.extra, 1)
            out[:, cc] += np.einsum("nsr,ns->nr", Cc, a[:, ss])
            return out
        out = _pad(_pad(a[:, kk[:, None], kk[None, :]], self.extra, 1), self.extra, 2)
        A_ks = a[:, kk[:, None], ss[None, :]]
        A_ss = a[:, ss[:, None], ss[None, :]]
        Cct = np.swapaxes(Cc, 1, 2)
        out[:, :nk, cc] += A_ks @ Cc
        out[:, cc, :nk] += Cct @ a[:, ss[:, None], kk[None, :]]
        out[:, cc[:, None], cc[None, :]] += Cct @ (A_ss @ Cc)
        return out


def _pad(a: Array, extra: int, axis: int) -> Array:
    """``a`` with ``extra`` zero entries appended along ``axis`` (``a`` itself when none)."""
    if not extra:
        return a
    width = [(0, 0)] * a.ndim
    width[axis] = (0, extra)
    return np.pad(a, width)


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
    return constraint_transform(structure, links, offsets_m)


def constraint_transform(
    structure: FrameStructure, constraints: Sequence[RigidLink | Hinge], vectors: ArrayLike
) -> RigidLinkMap:
    """The per-sample transformation of rigid links and hinges, from reduced dofs to free dofs.

    Args:
        structure: The structure without the constraints (slave dofs free).
        constraints: Rigid links and hinges in the order they resolve: a node a constraint reads
            (master, node a) is resolved before, if it is itself a slave.
        vectors: (N, n_constraints, 3), global frame: a rigid link's offset r from master to slave [m],
            a hinge's unit axis a(t).

    Returns:
        The :class:`RigidLinkMap` (``u_free = T u_red``); a hinge's phi is reduced dof
        ``len(kept) + i`` (i: its place among the hinges).

    Raises:
        ModelError: Bad shapes, a slave dof that is not a plain free dof, a node slave twice, a hinge
            in a planar structure or with an axis that is not a unit vector.
    """
    r = np.asarray(vectors, dtype=float)
    if r.ndim != 3 or r.shape[1:] != (len(constraints), 3):
        raise ModelError(f"rigid_link_transform: offsets_m must be (N, {len(constraints)}, 3), got {r.shape}")
    dpn, nf = structure.dpn, structure.n_free
    B = structure.dof_map.toarray()[: structure.n_nodes * dpn]
    slave_cols: list[int] = []
    blocks: list[tuple[int, int]] = []  # where each constraint's slave rows start, and how many
    for c in constraints:
        if isinstance(c, Hinge):
            if structure.planar:
                raise ModelError("constraint_transform: a hinge needs a spatial structure")
            norms = np.linalg.norm(r[:, len(blocks)], axis=1)
            if np.any(np.abs(norms - 1.0) > 1e-9):
                raise ModelError(f"constraint_transform: hinge {c} axis is not a unit vector")
            node, dofs = c.node_b, range(3, 6)
        else:
            node, dofs = c.slave, range(dpn)
        blocks.append((len(slave_cols), len(dofs)))
        for k in dofs:
            row = B[node * dpn + k]
            cols = np.flatnonzero(row)
            if len(cols) != 1 or row[cols[0]] != 1.0:
                raise ModelError(
                    f"rigid_link_transform: dof {k} of slave node {node} is not a plain free dof "
                    "(clamped or tied to another node): a slave node must be free"
                )
            slave_cols.append(int(cols[0]))
    if len(set(slave_cols)) != len(slave_cols):
        raise ModelError("rigid_link_transform: a node is the slave of two rigid links")
    kept = np.array([c for c in range(nf) if c not in set(slave_cols)], dtype=np.int64)
    slaves = np.array(slave_cols, dtype=np.int64)
    n, extra = r.shape[0], sum(isinstance(c, Hinge) for c in constraints)
    nk = len(kept)
    # T rows of every free dof, in reduced dofs; only the rows of masters and slaves are needed
    C = np.zeros((n, len(slaves), nk + extra))
    position = {int(c): i for i, c in enumerate(kept)}

    def reduced_rows(rows: Array) -> Array:
        """(n, len(rows), nr): the free-dof combinations ``rows`` in reduced dofs."""
        out = np.zeros((n, len(rows), nk + extra))
        for d, row in enumerate(rows):
            for c in np.flatnonzero(row):
                if int(c) in position:
                    out[:, d, position[int(c)]] += row[c]
                else:  # a slave dof resolved earlier
                    out[:, d] += row[c] * C[:, slave_cols.index(int(c))]
        return out

    hinge = 0
    for i, c in enumerate(constraints):
        start, count = blocks[i]
        if isinstance(c, Hinge):
            rows = reduced_rows(B[c.node_a * dpn + np.arange(3, 6)])
            rows[:, :, nk + hinge] += r[:, i]
            hinge += 1
        else:
            master = reduced_rows(B[c.master * dpn + np.arange(dpn)])
            rows = np.einsum("nde,ner->ndr", _follow(r[:, i], structure.planar), master)
        C[:, start : start + count] = rows
    return RigidLinkMap(nf, kept, slaves, C, extra)
