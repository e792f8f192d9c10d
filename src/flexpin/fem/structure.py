"""A frame structure: nodes, elements with local frames, supports, joint springs, rigid bodies.

Its connectivity is a :class:`~flexpin.fem.topology.Topology`, which holds the dof map from the free
dofs to the nodal ones; element stiffness and mass matrices are built once per run of elements with the
same properties and length (a link's mesh).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from flexpin.base.arrays import readonly
from flexpin.base.checks import number
from flexpin.errors import ModelError
from flexpin.fem.elements import BeamProperties, dofs_per_node, mass_local, stiffness_local
from flexpin.fem.topology import Topology

__all__ = ["RotationalSpring", "FrameStructure", "default_axes", "rigid_body_mass"]

Array = NDArray[np.float64]


def rigid_body_mass(mass_kg: float, offset_m: ArrayLike, inertia_com_kg_m2: ArrayLike | None = None) -> Array:
    """6x6 mass of a rigid body about the node it hangs on, global frame, order (linear, angular).

    With c the offset from the node to the centre of mass and S(c) its cross-product matrix:
    M = [[m I, -m S(c)], [m S(c), I_c - m S(c) S(c)]] (kinetic energy 1/2 m |v - S(c) w|^2 + 1/2 w I_c w).

    Args:
        mass_kg: m [kg], >= 0.
        offset_m: c (3,) [m], global frame.
        inertia_com_kg_m2: I_c (3, 3) about the centre of mass [kg m^2]; zero if omitted.

    Returns:
        The symmetric 6x6 mass matrix.
    """
    m = number(mass_kg, "rigid_body_mass: mass_kg", strict=False, error=ModelError)
    c = np.asarray(offset_m, dtype=float).reshape(3)
    ic = np.zeros((3, 3)) if inertia_com_kg_m2 is None else np.asarray(inertia_com_kg_m2, dtype=float)
    if ic.shape != (3, 3):
        raise ModelError(f"rigid_body_mass: inertia_com_kg_m2 must be (3, 3), got {ic.shape}")
    s = np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])
    return np.block([[m * np.eye(3), -m * s], [m * s, ic - m * s @ s]])


@dataclass(frozen=True)
class RotationalSpring:
    """A compliant joint: node b's translations are tied to node a's, rotations joined by a spring.

    Attributes:
        node_a: First node.
        node_b: Second node (its translation dofs are eliminated).
        stiffness_nm_rad: Without ``axis``: per global rotation axis (3,) (planar: one value, about z).
            With ``axis``: one value, the stiffness about that axis.
        axis: Unit vector (3,) of a one-axis joint; the other relative rotations are rigid (exact
            constraint, not a penalty). Planar structures accept only +-z.
    """

    node_a: int
    node_b: int
    stiffness_nm_rad: Array
    axis: Array | None = None

    def __post_init__(self) -> None:
        k = readonly(np.atleast_1d(np.asarray(self.stiffness_nm_rad, dtype=float)))
        if k.shape not in ((1,), (3,)):
            raise ModelError(f"RotationalSpring: stiffness_nm_rad must be 1 or 3 values, got {k}")
        for value in k:
            number(value, "RotationalSpring: stiffness_nm_rad", strict=False, error=ModelError)
        object.__setattr__(self, "stiffness_nm_rad", k)
        if self.axis is not None:
            a = readonly(np.asarray(self.axis, dtype=float).reshape(3))
            if abs(np.linalg.norm(a) - 1.0) > 1e-9 or k.shape != (1,):
                raise ModelError(
                    f"RotationalSpring: axis must be a unit vector with one stiffness, got {a}, {k}"
                )
            object.__setattr__(self, "axis", a)
        if self.node_a == self.node_b:
            raise ModelError(f"RotationalSpring: node_a and node_b must differ, got {self.node_a}")


def default_axes(nodes_m: Array, elements: NDArray[np.int64], planar: bool) -> Array:
    """Element frames (ne, 3, 3) from the nodes: x from node i to j.

    Planar: z = global z, y = z x x. Spatial: y = normalize(Z x x) (Y when x is along Z), z = x cross y.
    """
    d = nodes_m[elements[:, 1]] - nodes_m[elements[:, 0]]
    length = np.linalg.norm(d, axis=1)
    bad = np.flatnonzero(~(length > 0.0))
    if bad.size:
        raise ModelError(f"FrameStructure: element {int(bad[0])} has zero length ({length[bad[0]]!r} m)")
    x = d / length[:, None]
    ref = np.tile([0.0, 0.0, 1.0], (len(x), 1))
    if not planar:
        along_z = np.abs(x[:, 2]) > 1.0 - 1e-9
        ref[along_z] = [0.0, 1.0, 0.0]
        y = np.cross(ref, x)
        y /= np.linalg.norm(y, axis=1)[:, None]
        z = np.cross(x, y)
    else:
        z = ref
        y = np.cross(z, x)
    return np.stack([x, y, z], axis=2)


@dataclass(frozen=True, eq=False)
class FrameStructure:
    """Frame structure description (built once; solvers and assembly never change it).

    Attributes:
        nodes_m: (n, 3) node positions [m] (planar: z = 0).
        elements: (ne, 2) node pairs; none (shape (0, 2)) for a structure of springs and rigid bodies.
        properties: one :class:`BeamProperties` per element (a single one is repeated).
        planar: 3 dofs per node (ux, uy, rz) in the global x-y plane, else 6.
        element_axes: (ne, 3, 3) columns local x, y, z; ``None`` gives :func:`default_axes`.
        clamped: nodes with every dof fixed.
        supports: extra fixed (node, dof index) pairs, e.g. (4, 1) = uy of node 4.
        springs: compliant joints.
        body_nodes: (nb,) node of each rigid body.
        body_masses: (nb, 6, 6) mass about the node, global frame (planar uses ux, uy, rz).
        timoshenko, lumped, rotary_inertia: element options (see :mod:`flexpin.fem.elements`).
        topology: The connectivity; give an equal :class:`Topology` met before (e.g. the same arm at
            another sweep point) to reuse its dof map and assembly plans, else it is made here.
    """

    nodes_m: Array
    elements: NDArray[np.int64]
    properties: tuple[BeamProperties, ...] | BeamProperties
    planar: bool = False
    element_axes: Array | None = None
    clamped: tuple[int, ...] = ()
    supports: tuple[tuple[int, int], ...] = ()
    springs: tuple[RotationalSpring, ...] = ()
    body_nodes: tuple[int, ...] = ()
    body_masses: Array | None = None
    timoshenko: bool = False
    lumped: bool = False
    rotary_inertia: bool = False
    # ``None`` given means "make it": __post_init__ always leaves a Topology here.
    topology: Topology = field(default=None, repr=False)  # type: ignore[assignment]
    lengths_m: Array = field(init=False, repr=False)
    k_local: Array = field(init=False, repr=False)
    m_local: Array = field(init=False, repr=False)
    element_dofs: NDArray[np.int64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        put = object.__setattr__
        nodes = np.asarray(self.nodes_m, dtype=float)
        if nodes.ndim != 2 or nodes.shape[1] != 3 or len(nodes) < 2:
            raise ModelError(f"FrameStructure: nodes_m must be (n >= 2, 3), got {nodes.shape}")
        elems = np.asarray(self.elements, dtype=np.int64).reshape(-1, 2)
        if len(elems) == 0 and not self.springs:
            raise ModelError("FrameStructure: the structure has no elements (and no springs)")
        if len(elems) and (elems.min() < 0 or elems.max() >= len(nodes)):
            raise ModelError(f"FrameStructure: element node indices must lie in [0, {len(nodes) - 1}]")
        if self.planar and np.any(np.abs(nodes[:, 2]) > 0.0):
            raise ModelError("FrameStructure: planar structures need every node at z = 0")
        props = self.properties
        props = (props,) * len(elems) if isinstance(props, BeamProperties) else tuple(props)
        if len(props) != len(elems) or not all(isinstance(p, BeamProperties) for p in props):
            raise ModelError(f"FrameStructure: need {len(elems)} BeamProperties, got {len(props)}")
        axes = default_axes(nodes, elems, self.planar) if self.element_axes is None else self.element_axes
        axes = np.asarray(axes, dtype=float)
        if axes.shape != (len(elems), 3, 3):
            raise ModelError(f"FrameStructure: element_axes must be ({len(elems)}, 3, 3), got {axes.shape}")
        lengths = np.linalg.norm(nodes[elems[:, 1]] - nodes[elems[:, 0]], axis=1)
        if np.any(~(lengths > 0.0)):
            e = int(np.flatnonzero(~(lengths > 0.0))[0])
            raise ModelError(f"FrameStructure: element {e} has zero length ({lengths[e]!r} m)")
        nb = len(self.body_nodes)
        bodies = (
            np.zeros((0, 6, 6)) if self.body_masses is None else np.asarray(self.body_masses, dtype=float)
        )
        if bodies.shape != (nb, 6, 6):
            raise ModelError(f"FrameStructure: body_masses must be ({nb}, 6, 6), got {bodies.shape}")
        for name, value in (("nodes_m", nodes), ("element_axes", axes), ("lengths_m", lengths)):
            put(self, name, readonly(value))
        put(self, "elements", readonly(elems, dtype=np.int64))
        put(self, "properties", props)
        put(self, "body_masses", readonly(bodies))
        put(self, "clamped", tuple(int(c) for c in self.clamped))
        k_local, m_local = self._element_matrices(props, lengths)
        put(self, "k_local", readonly(k_local))
        put(self, "m_local", readonly(m_local))
        topology = self._topology(elems)
        if self.topology is not None and self.topology != topology:
            raise ModelError("FrameStructure: the given topology is not this structure's")
        put(self, "topology", self.topology if self.topology is not None else topology)
        put(self, "element_dofs", readonly(topology.element_dofs(), dtype=np.int64))

    def _element_matrices(self, props: tuple[BeamProperties, ...], lengths: Array) -> tuple[Array, Array]:
        """Element stiffness and mass (ne, ke, ke), element frames, one pair per run of equal elements.

        A run is consecutive elements of the same properties object whose lengths agree to 1e-12
        (a link meshed in equal elements); its matrices are those at its first element's length.
        """
        k_local: list[Array] = []
        m_local: list[Array] = []
        run_length = 0.0  # the length of the current run's first element
        for e, (p, length) in enumerate(zip(props, lengths.tolist(), strict=True)):
            if e and p is props[e - 1] and abs(length - run_length) <= 1e-12 * run_length:
                k_local.append(k_local[-1])
                m_local.append(m_local[-1])
                continue
            run_length = length
            k_local.append(stiffness_local(p, length, planar=self.planar, timoshenko=self.timoshenko))
            options = {"lumped": self.lumped, "rotary_inertia": self.rotary_inertia}
            m_local.append(mass_local(p, length, planar=self.planar, **options))
        ke = 2 * self.dpn
        return np.array(k_local).reshape(-1, ke, ke), np.array(m_local).reshape(-1, ke, ke)

    # -- sizes ------------------------------------------------------------------------------------
    @property
    def dpn(self) -> int:
        """Dofs per node (3 planar, 6 spatial)."""
        return dofs_per_node(self.planar)

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return len(self.nodes_m)

    @property
    def n_elements(self) -> int:
        """Number of elements."""
        return len(self.elements)

    @property
    def dof_map(self) -> sp.csr_matrix:
        """The dof map B (n_full, nf) from the free dofs to the nodal ones (and one-axis joint angles)."""
        return self.topology.dof_map()

    @property
    def dof_names(self) -> tuple[str, ...]:
        """Names of the free dofs, e.g. ``"node 3 uy"``."""
        return self.topology.dof_names()

    @property
    def n_free(self) -> int:
        """Number of free dofs nf."""
        return int(self.dof_map.shape[1])

    def __repr__(self) -> str:
        kind = "planar" if self.planar else "spatial"
        return (
            f"FrameStructure({kind}, {self.n_nodes} nodes, {self.n_elements} elements, "
            f"{len(self.springs)} springs, {len(self.body_nodes)} bodies, {self.n_free} free dofs)"
        )

    def _topology(self, elems: NDArray[np.int64]) -> Topology:
        return Topology.of(len(self.nodes_m), self.planar, elems, self.clamped, self.supports, self.springs)

    def one_axis_springs(self) -> list[RotationalSpring]:
        """The spatial one-axis joints, in the order of their ``phi`` dofs."""
        if self.planar:
            return []
        return [s for s in self.springs if s.axis is not None]
