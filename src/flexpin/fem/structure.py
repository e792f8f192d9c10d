"""A frame structure: nodes, elements with local frames, supports, joint springs, rigid bodies, dof map.

Full nodal dofs ``u_full`` (node-major, ``dpn`` per node, plus one relative-rotation dof per spatial
one-axis joint) relate to the free dofs by a constant sparse map ``u_full = B u_free``: clamped and
supported dofs are zero rows, the translations of a spring's second node repeat the first node's rows
(tied), and a one-axis joint gives ``r_b = r_a + axis * phi``. Assembled matrices are ``B^T K_full B``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from flexpin.errors import ModelError
from flexpin.fem.elements import BeamProperties, dofs_per_node, mass_local, stiffness_local

__all__ = ["RotationalSpring", "FrameStructure", "Topology", "default_axes", "rigid_body_mass"]

Array = NDArray[np.float64]
_NAMES = {3: ("ux", "uy", "rz"), 6: ("ux", "uy", "uz", "rx", "ry", "rz")}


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
    m = float(mass_kg)
    if not np.isfinite(m) or m < 0.0:
        raise ModelError(f"rigid_body_mass: mass_kg must be >= 0, got {mass_kg!r}")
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
        k = np.atleast_1d(np.asarray(self.stiffness_nm_rad, dtype=float)).copy()
        if k.shape not in ((1,), (3,)) or not np.all(np.isfinite(k)) or np.any(k < 0.0):
            raise ModelError(f"RotationalSpring: stiffness_nm_rad must be 1 or 3 values >= 0, got {k}")
        k.flags.writeable = False
        object.__setattr__(self, "stiffness_nm_rad", k)
        if self.axis is not None:
            a = np.asarray(self.axis, dtype=float).reshape(3).copy()
            if abs(np.linalg.norm(a) - 1.0) > 1e-9 or k.shape != (1,):
                raise ModelError(
                    f"RotationalSpring: axis must be a unit vector with one stiffness, got {a}, {k}"
                )
            a.flags.writeable = False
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


def _readonly(a: ArrayLike, dtype: type = float) -> NDArray:
    out: NDArray = np.array(a, dtype=dtype)
    out.flags.writeable = False
    return out


_Spring = tuple[int, int, tuple[float, ...] | None]  # node_a, node_b, axis of a one-axis joint


class Topology(NamedTuple):
    """What the dof map and the assembly's index arrays depend on: a hashable key for their caches.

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

    @property
    def dpn(self) -> int:
        """Dofs per node."""
        return dofs_per_node(self.planar)

    def dof_map(self) -> sp.csr_matrix:
        """The dof map B (n_full, nf) of this topology (cached; not to be modified)."""
        return _dof_map(self.n_nodes, self.dpn, self.planar, self.clamped, self.supports, self.springs)[0]

    def element_dofs(self) -> NDArray[np.int64]:
        """(ne, 2 dpn) full-dof indices of each element's dofs."""
        elems = np.array(self.elements, dtype=np.int64).reshape(-1, 2)
        return (elems[:, :, None] * self.dpn + np.arange(self.dpn)).reshape(len(elems), 2 * self.dpn)


@lru_cache(maxsize=32)
def _dof_map(
    n: int,
    dpn: int,
    planar: bool,
    clamped: tuple[int, ...],
    supports: tuple[tuple[int, int], ...],
    springs: tuple[_Spring, ...],
) -> tuple[sp.csr_matrix, tuple[str, ...]]:
    """The dof map B and the free dofs' names of a topology (see the module docstring).

    Cached: every sample and every analysis of one mesh share it (B is not to be modified).
    """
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


@lru_cache(maxsize=256)
def _element_matrices(
    props: BeamProperties, length_m: float, planar: bool, timoshenko: bool, lumped: bool, rotary_inertia: bool
) -> tuple[Array, Array]:
    """Stiffness and mass of one element, element frame (cached per properties and length; read-only)."""
    k = stiffness_local(props, length_m, planar=planar, timoshenko=timoshenko)
    m = mass_local(props, length_m, planar=planar, lumped=lumped, rotary_inertia=rotary_inertia)
    k.flags.writeable = m.flags.writeable = False
    return k, m


@dataclass(frozen=True, eq=False)
class FrameStructure:
    """Frame structure description (built once; solvers and assembly never change it).

    Attributes:
        nodes_m: (n, 3) node positions [m] (planar: z = 0).
        elements: (ne, 2) node pairs.
        properties: one :class:`BeamProperties` per element (a single one is repeated).
        planar: 3 dofs per node (ux, uy, rz) in the global x-y plane, else 6.
        element_axes: (ne, 3, 3) columns local x, y, z; ``None`` gives :func:`default_axes`.
        clamped: nodes with every dof fixed.
        supports: extra fixed (node, dof index) pairs, e.g. (4, 1) = uy of node 4.
        springs: compliant joints.
        body_nodes: (nb,) node of each rigid body.
        body_masses: (nb, 6, 6) mass about the node, global frame (planar uses ux, uy, rz).
        timoshenko, lumped, rotary_inertia: element options (see :mod:`flexpin.fem.elements`).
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
    lengths_m: Array = field(init=False, repr=False)
    k_local: Array = field(init=False, repr=False)
    m_local: Array = field(init=False, repr=False)
    element_dofs: NDArray[np.int64] = field(init=False, repr=False)
    dof_map: sp.csr_matrix = field(init=False, repr=False)
    dof_names: tuple[str, ...] = field(init=False, repr=False)
    topology: Topology = field(init=False, repr=False)

    def __post_init__(self) -> None:
        put = object.__setattr__
        nodes = np.asarray(self.nodes_m, dtype=float)
        if nodes.ndim != 2 or nodes.shape[1] != 3 or len(nodes) < 2:
            raise ModelError(f"FrameStructure: nodes_m must be (n >= 2, 3), got {nodes.shape}")
        elems = np.asarray(self.elements, dtype=np.int64).reshape(-1, 2) if np.size(self.elements) else None
        if elems is None or len(elems) == 0:
            raise ModelError("FrameStructure: the structure has no elements")
        if elems.min() < 0 or elems.max() >= len(nodes):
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
        dpn = dofs_per_node(self.planar)
        nb = len(self.body_nodes)
        bodies = (
            np.zeros((0, 6, 6)) if self.body_masses is None else np.asarray(self.body_masses, dtype=float)
        )
        if bodies.shape != (nb, 6, 6):
            raise ModelError(f"FrameStructure: body_masses must be ({nb}, 6, 6), got {bodies.shape}")
        for name, value in (("nodes_m", nodes), ("element_axes", axes), ("lengths_m", lengths)):
            put(self, name, _readonly(value))
        put(self, "elements", _readonly(elems, np.int64))
        put(self, "properties", props)
        put(self, "body_masses", _readonly(bodies))
        put(self, "clamped", tuple(int(c) for c in self.clamped))
        options = (bool(self.planar), bool(self.timoshenko), bool(self.lumped), bool(self.rotary_inertia))
        # elements of one link share their properties object and (up to round-off) their length: one
        # pair of matrices per distinct element, built at the first one's length (13 digits equal)
        exponent = np.floor(np.log10(lengths))
        digits = np.round(lengths / 10.0**exponent, 12)
        distinct: dict[tuple[int, float, float], int] = {}
        keys = zip(map(id, props), exponent.tolist(), digits.tolist(), strict=True)
        first = [distinct.setdefault(key, e) for e, key in enumerate(keys)]
        unique = list(distinct.values())
        pairs = [_element_matrices(props[e], float(lengths[e]), *options) for e in unique]
        where = np.searchsorted(unique, first)  # each element's pair (unique is ascending)
        put(self, "k_local", _readonly(np.array([k for k, _ in pairs])[where]))
        put(self, "m_local", _readonly(np.array([m for _, m in pairs])[where]))
        topology = self._topology(elems)
        put(self, "element_dofs", _readonly(topology.element_dofs(), np.int64))
        dof_map, names = _dof_map(
            topology.n_nodes, dpn, topology.planar, topology.clamped, topology.supports, topology.springs
        )
        put(self, "dof_map", dof_map)
        put(self, "dof_names", names)
        put(self, "topology", topology)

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
    def n_free(self) -> int:
        """Number of free dofs nf."""
        return int(self.dof_map.shape[1])

    def __repr__(self) -> str:
        kind = "planar" if self.planar else "spatial"
        return (
            f"FrameStructure({kind}, {self.n_nodes} nodes, {self.n_elements} elements, "
            f"{len(self.springs)} springs, {len(self.body_nodes)} bodies, {self.n_free} free dofs)"
        )

    # -- dof map ------------------------------------------------------------------------------------
    def _topology(self, elems: NDArray[np.int64]) -> Topology:
        springs = tuple(
            (s.node_a, s.node_b, None if s.axis is None else tuple(float(x) for x in s.axis))
            for s in self.springs
        )
        return Topology(
            n_nodes=len(self.nodes_m),
            planar=bool(self.planar),
            elements=tuple(map(tuple, elems.tolist())),  # Python ints
            clamped=self.clamped,
            supports=tuple((int(node), int(dof)) for node, dof in self.supports),
            springs=springs,
        )

    def one_axis_springs(self) -> list[RotationalSpring]:
        """The spatial one-axis joints, in the order of their ``phi`` dofs."""
        if self.planar:
            return []
        return [s for s in self.springs if s.axis is not None]
