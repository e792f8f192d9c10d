"""The whole-arm structure at one sample as a plain FE model: what a deck for another FE program holds.

:func:`deck_model` freezes an :class:`~flexpin.elastic.whole_arm.ArmStructure` at sample ``k``: the
nodes at their rigid positions (FE coordinates, the base node at the origin), the beam elements with
their axes and sections, the clamped base, the rigid bodies and the total nodal load of that sample:
the consistent element loads of the d'Alembert load (gravity included, as ``acceleration - g``) turned
into nodal forces and moments in FE axes, plus the nodal loads (the payload at the end node, the
inertial wrenches of rigid bodies). :func:`reference_solution` gives flexpin's own answer on the same
sample: the quasi-static displacement ``K u = f`` and the natural frequencies of ``K``, ``M`` frozen there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexpin import fem
from flexpin.elastic.whole_arm import ArmStructure
from flexpin.errors import ModelError, UsageError

__all__ = ["DeckModel", "deck_model", "reference_solution"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class DeckModel:
    """One sample of the whole-arm structure, in FE coordinates, every quantity 3-D (6 dofs per node).

    Attributes:
        sample: The sample index k of the structure.
        planar: Whether the structure is planar (its plane is FE x-y; the deck holds uz at every node).
        nodes_m: (n, 3) node positions [m], FE coordinates, node 0 (the clamped base) at the origin.
        elements: (ne, 2) node pairs.
        element_axes: (ne, 3, 3) element axes (columns x, y, z), FE coordinates.
        properties: One :class:`flexpin.fem.BeamProperties` per element.
        links: (link name, (ne_link,) element indices) of each flexible link, root to tip.
        clamped: Nodes with every dof fixed.
        body_nodes: (nb,) node of each rigid body.
        body_masses: (nb, 6, 6) spatial inertia of each body about its node, FE coordinates.
        loads: (n, 6) nodal forces [N] and moments [N m], FE coordinates.
        rigid_links: (master, slave) node pairs of the rigid links between flexible links that do not
            touch (the slave follows the master as one rigid body).
    """

    sample: int
    planar: bool
    nodes_m: FloatArray
    elements: IntArray
    element_axes: FloatArray
    properties: tuple[fem.BeamProperties, ...]
    links: tuple[tuple[str, IntArray], ...]
    clamped: tuple[int, ...]
    body_nodes: tuple[int, ...]
    body_masses: FloatArray
    loads: FloatArray
    rigid_links: tuple[tuple[int, int], ...] = ()


def _sample(structure: ArmStructure, k: int) -> int:
    n = structure.F.shape[0]
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= int(k) < n:
        raise UsageError(f"--sample must be an integer in [0, {n - 1}] (the structure's samples), got {k!r}")
    return int(k)


def deck_model(structure: ArmStructure, k: int) -> DeckModel:
    """The structure at sample ``k`` as a :class:`DeckModel`.

    Args:
        structure: The whole arm (``Result.structure``).
        k: Sample index, 0 <= k < N.

    Returns:
        The :class:`DeckModel`.

    Raises:
        UsageError: ``k`` is not a sample of the structure.
        ModelError: The structure has joint springs (not exported).
    """
    k = _sample(structure, k)
    frame = structure.frame
    if frame.springs:
        raise ModelError(
            "export: joint springs (joints.stiffness_nm_rad) are not exported; remove them to export the deck"
        )
    P = structure.world_to_fe
    nodes = (structure.node_positions_m[k] - structure.node_positions_m[k, 0]) @ P.T
    if structure.planar:
        nodes[:, 2] = 0.0
    axes = np.array(structure.element_axes[k], dtype=float)
    dpn = frame.dpn
    loads = np.zeros((frame.n_nodes, 6))
    which = [0, 1, 5] if structure.planar else list(range(6))
    loads[:, which] = structure.nodal_loads[k]
    for e, (i, j) in enumerate(frame.elements):
        f = np.zeros(12)
        local = structure.element_loads[k, e]
        f[[w for w in which]] = local[:dpn]
        f[[6 + w for w in which]] = local[dpn:]
        R = axes[e]
        for block, node in enumerate((i, i, j, j)):
            part = slice(3 * (block % 2), 3 * (block % 2) + 3)
            loads[node, part] += R @ f[3 * block : 3 * block + 3]
    return DeckModel(
        sample=k,
        planar=structure.planar,
        nodes_m=nodes,
        elements=np.asarray(frame.elements, dtype=np.int64),
        element_axes=axes,
        properties=tuple(frame.properties),  # type: ignore[arg-type]  # always a tuple once built
        links=tuple((mesh.name, np.asarray(mesh.elements, dtype=np.int64)) for mesh in structure.links),
        clamped=tuple(frame.clamped),
        body_nodes=tuple(frame.body_nodes),
        body_masses=np.array(structure.body_masses[k], dtype=float),
        loads=loads,
        rigid_links=tuple((int(r.master), int(r.slave)) for r in structure.rigid_links),
    )


def reference_solution(structure: ArmStructure, k: int, count: int = 3) -> tuple[FloatArray, FloatArray]:
    """Flexpin's own answer at sample ``k``: nodal translations of ``K u = f`` and the lowest frequencies.

    Args:
        structure: The whole arm.
        k: Sample index.
        count: Number of frequencies.

    Returns:
        ((n, 3) elastic translation of every node in FE coordinates [m], (count,) frequencies [Hz]).
    """
    k = _sample(structure, k)
    if len(structure.K) != len(structure.F):
        raise UsageError(
            "reference_solution: the structure holds its loads alone (a move's Result.structure); build "
            "the sample with flexpin.elastic.whole_arm.build_structure(arm, rigid.take([k]))"
        )
    u = fem.static(structure.K[k], structure.F[k])
    full = fem.expand(structure.frame, structure.frame_dofs(u[None], slice(k, k + 1))[0])
    trans = np.zeros((structure.frame.n_nodes, 3))
    if structure.planar:
        trans[:, :2] = full[:, :2]
    else:
        trans = np.array(full[:, :3])
    return trans, fem.frequencies(structure.K[k], structure.M[k], count)
