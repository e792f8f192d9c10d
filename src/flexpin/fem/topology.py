"""The topology of a frame structure and its dof map.

Full nodal dofs ``u_full`` (node-major, ``dpn`` per node, plus one relative-rotation dof per spatial
one-axis joint) relate to the free dofs by a constant sparse map ``u_full = B u_free``: clamped and
supported dofs are zero rows, the translations of a spring's second node repeat the first node's rows
(tied), and a one-axis joint gives ``r_b = r_a + axis * phi``. Assembled matrices are ``B^T K_full B``.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar, cast

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from flexpin.errors import ModelError
from flexpin.fem.elements import dofs_per_node

__all__ = ["Topology"]

T = TypeVar("T")
_NAMES = {3: ("ux", "uy", "rz"), 6: ("ux", "uy", "uz", "rx", "ry", "rz")}

_Spring = tuple[int, int, tuple[float, ...] | None]  # node_a, node_b, axis of a one-axis joint


@dataclass(frozen=True)
class Topology:
    """The connectivity of a frame structure, and what depends on it alone, built once and kept with it.

    Two structures with equal topologies (the same nodes count, elements, supports and springs, whatever
    their properties, positions and rigid bodies) share the dof map and the assembly's scatter plans:
    :meth:`memo` keeps such results with the topology object, so whoever reuses the object (a sweep's
    ``AnalysisCache``) reuses them; a new object starts empty. Equality and hashing use the fields.

    Attributes:
        n_nodes: Number of nodes.
        planar: 3 dofs per node, else 6.
        elements: (node_i, node_j) of each element.
        clamped: Clamped nodes.
        supports: Extra fixed (node, dof index) pairs.
        springs: (node_a, node_b, axis or ``None``) of each spring (stiffness values excluded).
    """

    n_nodes: int
    planar: bool
    elements: tuple[tuple[int, int], ...]
    clamped: tuple[int, ...]
    supports: tuple[tuple[int, int], ...]
    springs: tuple[_Spring, ...]
    _memo: dict[Hashable, Any] = field(default_factory=dict, compare=False, hash=False, repr=False)

    @classmethod
    def of(
        cls,
        n_nodes: int,
        planar: bool,
        elements: Any,
        clamped: Sequence[int] = (),
        supports: Sequence[tuple[int, int]] = (),
        springs: Sequence[Any] = (),
    ) -> Topology:
        """The topology of a structure's parts.

        ``elements`` are (ne, 2) node pairs; ``springs`` have ``node_a``, ``node_b`` and ``axis``
        (``None`` or a unit 3-vector), as :class:`flexpin.fem.RotationalSpring`.
        """
        return cls(
            n_nodes=int(n_nodes),
            planar=bool(planar),
            elements=tuple((int(i), int(j)) for i, j in np.asarray(elements, dtype=np.int64).reshape(-1, 2)),
            clamped=tuple(int(c) for c in clamped),
            supports=tuple((int(node), int(dof)) for node, dof in supports),
            springs=tuple(
                (int(s.node_a), int(s.node_b), None if s.axis is None else tuple(float(x) for x in s.axis))
                for s in springs
            ),
        )

    @property
    def dpn(self) -> int:
        """Dofs per node."""
        return dofs_per_node(self.planar)

    def memo(self, key: Hashable, make: Callable[[], T]) -> T:
        """``make()``, computed once per ``key`` for this topology object (a pure function of it)."""
        if key not in self._memo:
            self._memo[key] = make()
        return cast(T, self._memo[key])

    def dof_map(self) -> sp.csr_matrix:
        """The dof map B (n_full, nf) of this topology (not to be modified)."""
        return self._dofs()[0]

    def dof_names(self) -> tuple[str, ...]:
        """Names of the free dofs, e.g. ``"node 3 uy"``."""
        return self._dofs()[1]

    def _dofs(self) -> tuple[sp.csr_matrix, tuple[str, ...]]:
        return self.memo(
            "dof map",
            lambda: _dof_map(self.n_nodes, self.dpn, self.planar, self.clamped, self.supports, self.springs),
        )

    def element_dofs(self) -> NDArray[np.int64]:
        """(ne, 2 dpn) full-dof indices of each element's dofs."""
        elems = np.array(self.elements, dtype=np.int64).reshape(-1, 2)
        return (elems[:, :, None] * self.dpn + np.arange(self.dpn)).reshape(len(elems), 2 * self.dpn)


def _dof_map(
    n: int,
    dpn: int,
    planar: bool,
    clamped: tuple[int, ...],
    supports: tuple[tuple[int, int], ...],
    springs: tuple[_Spring, ...],
) -> tuple[sp.csr_matrix, tuple[str, ...]]:
    """The dof map B and the free dofs' names of a topology (see the module docstring)."""
    n_trans = 2 if planar else 3
    fixed = {c * dpn + k for c in clamped for k in range(dpn)}
    for node, dof in supports:
        if not (0 <= node < n and 0 <= dof < dpn):
            raise ModelError(f"FrameStructure: support {(node, dof)} is outside {n} nodes x {dpn} dofs")
        fixed.add(node * dpn + dof)
    tied: dict[int, int] = {}
    one_axis: list[tuple[int, int, tuple[float, ...]]] = []
    for node_a, node_b, axis in springs:
        if not (0 <= node_a < n and 0 <= node_b < n):
            raise ModelError(f"FrameStructure: spring nodes {(node_a, node_b)} outside [0, {n - 1}]")
        for k in range(n_trans):
            tied[node_b * dpn + k] = node_a * dpn + k
        if axis is not None:
            if planar:
                if abs(abs(axis[2]) - 1.0) > 1e-9:
                    raise ModelError(f"FrameStructure: planar spring axis must be +-z, got {np.array(axis)}")
            else:
                one_axis.append((node_a, node_b, axis))
                for k in range(3, 6):
                    tied[node_b * dpn + k] = -1  # resolved below
    cols: dict[int, int] = {}
    names: list[str] = []
    for d in range(n * dpn):
        if d not in fixed and d not in tied:
            cols[d] = len(names)
            names.append(f"node {d // dpn} {_NAMES[dpn][d % dpn]}")
    phi_col = {}
    for i, (node_a, node_b, _) in enumerate(one_axis):
        phi_col[i] = len(names)
        names.append(f"joint {node_a}-{node_b} phi")
    n_full = n * dpn + len(one_axis)
    rows: dict[int, dict[int, float]] = {}

    def row(d: int, depth: int = 0) -> dict[int, float]:
        if depth > n * dpn:
            raise ModelError("FrameStructure: springs tie nodes in a loop")
        if d in rows:
            return rows[d]
        if d in fixed:
            r: dict[int, float] = {}
        elif d in cols:
            r = {cols[d]: 1.0}
        else:
            r = dict(row(tied[d], depth + 1)) if tied[d] >= 0 else {}
        rows[d] = r
        return r

    for i, (node_a, node_b, axis) in enumerate(one_axis):
        for k in range(3):
            d = node_b * dpn + 3 + k
            if d in fixed:
                rows[d] = {}
                continue
            r = dict(row(node_a * dpn + 3 + k))
            r[phi_col[i]] = r.get(phi_col[i], 0.0) + axis[k]
            rows[d] = r
    ri, ci, vi = [], [], []
    for d in range(n * dpn):
        for c, v in row(d).items():
            ri.append(d)
            ci.append(c)
            vi.append(v)
    for i in range(len(one_axis)):
        ri.append(n * dpn + i)
        ci.append(phi_col[i])
        vi.append(1.0)
    if not names:
        raise ModelError("FrameStructure: every dof is fixed; nothing to solve")
    B = sp.csr_matrix((vi, (ri, ci)), shape=(n_full, len(names)))
    return B, tuple(names)
