"""Scatter plans: where each entry of element (or rigid-body) blocks lands on the free dofs.

A block with full dofs ``d`` adds ``B[d]^T b B[d]`` to the free matrix (``B[d]^T b`` to a free vector),
B the dof map. A plan lists, for every entry of every block, the free entries it feeds (target), where
it sits in the stacked block values (source) and the product of the dof-map weights. All samples are
summed at once by one ``np.bincount`` with weights (``np.add.at`` is slow), each target's terms in block
order, as a loop over the blocks would add them. Plans depend on the topology only: built once per mesh.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import cast

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

__all__ = ["ScatterPlan", "matrix_plan", "vector_plan"]

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Contributions (samples times plan entries) up to which a plan keeps its stacked index arrays.
KEEP_ENTRIES = 1 << 20


@dataclass(frozen=True, eq=False)
class ScatterPlan:
    """Contributions of flattened block values (one sample) to a flattened free-dof matrix or vector.

    Contribution c adds ``weights[c] * values[sources[c]]`` to ``out[targets[c]]``; contributions are in
    block order, so every target sums its terms in that order.

    Attributes:
        size: Length of the flattened target (nf * nf or nf).
        targets: (n_c,) target index of each contribution.
        sources: (n_c,) source index of each contribution.
        weights: (n_c,) dof-map weight, or ``None`` where every weight is 1.
        distinct: The distinct targets, ascending.
        slot: (n_c,) position of each contribution's target in ``distinct``.
    """

    size: int
    targets: IntArray
    sources: IntArray
    weights: Array | None
    distinct: IntArray
    slot: IntArray
    _stacked: dict[tuple[int, ...], tuple[IntArray, IntArray, Array | None]] = field(
        default_factory=dict, repr=False
    )

    def _indices(self, shape: tuple[int, ...], compact: bool) -> tuple[IntArray, IntArray, Array | None]:
        """Targets, sources and weights of values (n, n_values), flattened.

        Kept for a few shapes while they are small (at most ``KEEP_ENTRIES`` contributions); for long
        stacks they are made per call, so a large analysis leaves no index arrays of its size behind.
        """
        key = (*shape, compact)
        found = self._stacked.get(key)
        if found is not None:
            return found
        rows = np.arange(shape[0])[:, None]
        targets = rows * len(self.distinct) + self.slot if compact else rows * self.size + self.targets
        w = None if self.weights is None else np.tile(self.weights, shape[0])
        found = (targets.ravel(), (rows * shape[1] + self.sources).ravel(), w)
        if shape[0] * len(self.targets) <= KEEP_ENTRIES:
            if len(self._stacked) >= 8:
                self._stacked.clear()
            self._stacked[key] = found
        return found

    def _sums(self, values: Array, compact: bool) -> Array:
        targets, sources, weights = self._indices(values.shape, compact)
        part = values.reshape(-1)[sources]
        if weights is not None:
            part *= weights
        width = len(self.distinct) if compact else self.size
        total = np.bincount(targets, weights=part, minlength=len(values) * width)  # float64 with weights
        return cast(Array, total).reshape(len(values), width)

    def apply(self, values: Array) -> Array:
        """Sum the blocks ``values`` (N, n_values) onto the free dofs: (N, size), one bincount."""
        return self._sums(values, compact=False)

    def add_to(self, out: Array, values: Array) -> None:
        """Add the blocks ``values`` (N, n_values) onto ``out`` (N, size) in place.

        Only the distinct targets are touched (for a few blocks on a large matrix).
        """
        out[:, self.distinct] += self._sums(values, compact=True)


def _row_entries(B: sp.csr_matrix, dofs: IntArray) -> tuple[IntArray, IntArray, Array]:
    """The nonzeros of the rows ``dofs`` (flat) of B: (owner position in ``dofs``, column, value)."""
    d = dofs.ravel()
    start, count = B.indptr[d], B.indptr[d + 1] - B.indptr[d]
    owner = np.repeat(np.arange(len(d)), count)
    first = np.repeat(np.cumsum(count) - count, count)
    idx = np.repeat(start, count) + np.arange(len(owner)) - first
    return owner, B.indices[idx].astype(np.int64), B.data[idx].astype(float)


def matrix_plan(B: sp.csr_matrix, dofs: IntArray, sources: IntArray) -> ScatterPlan:
    """Plan of ``sum_k B[d_k]^T b_k B[d_k]`` on the flattened (nf * nf) free matrix.

    Args:
        B: Dof map (n_full, nf), CSR.
        dofs: (n_blocks, p) full dofs of each block.
        sources: (n_blocks, p, p) position of each block entry in the flattened block values.
    """
    nf = B.shape[1]
    n_blocks, p = dofs.shape
    owner, col, val = _row_entries(B, dofs)
    block = owner // p
    tg, sc, wt = [], [], []
    for k in range(n_blocks):
        mine = np.flatnonzero(block == k)
        r, f, w = owner[mine] % p, col[mine], val[mine]
        tg.append((f[:, None] * nf + f[None, :]).ravel())
        sc.append(sources[k][r[:, None], r[None, :]].ravel())
        wt.append((w[:, None] * w[None, :]).ravel())
    return _plan(nf * nf, np.concatenate(tg), np.concatenate(sc), np.concatenate(wt))


def vector_plan(B: sp.csr_matrix, dofs: IntArray, sources: IntArray) -> ScatterPlan:
    """Plan of ``sum_k B[d_k]^T f_k`` on the free vector (nf).

    Args:
        B: Dof map (n_full, nf), CSR.
        dofs: (n_blocks, p) full dofs of each block.
        sources: (n_blocks, p) position of each block entry in the flattened block values.
    """
    owner, col, val = _row_entries(B, dofs)
    return _plan(B.shape[1], col, sources.ravel()[owner], val)


def _plan(size: int, targets: IntArray, sources: IntArray, weights: Array) -> ScatterPlan:
    for a in (targets, sources, weights):
        a.flags.writeable = False
    distinct, slot = np.unique(targets, return_inverse=True)
    return ScatterPlan(
        size, targets, sources, None if np.all(weights == 1.0) else weights, distinct, slot.ravel()
    )
