"""The whole arm as one elastic frame structure at every sample of its rigid motion.

Each flexible link is a straight beam meshed with frame elements; consecutive links share the node at
their joint (a motor-held, rigid connection) or, with a joint stiffness, two nodes whose translations are
tied and whose rotation about the joint axis is a torsional spring (about the axis at each sample when the
joints before it turn it: a ball spring and a :class:`flexpin.fem.Hinge`); a rigid link between two flexible
ones is a rigid body: the downstream root node follows the upstream end node exactly (master-slave,
u_s = u_m + theta_m x r, theta_s = theta_m, :mod:`flexpin.fem.constraints`) and the link's inertia hangs
on the upstream end node; the base is clamped; a rigid subtree beyond the last flexible link and the URDF
inertia a uniform beam does not carry hang on nodes as rigid bodies; an arm of rigid links on springs
alone is a structure without elements, the springs' angles its dofs. Elastic displacements u are small,
measured from the rigid configuration, in world axes:

    M(t) u'' + C(t) u' + K(t) u = f(t).

Element matrices are constant in their link frame; only rotations change with t. The load is the
d'Alembert load of the rigid motion (:mod:`flexpin.elastic.loads`), plus the payload at the end frame
and the inertial wrenches of the rigid bodies. :func:`build_structure` runs the steps: mesh each link,
attach its root, hang the rigid bodies, then assemble.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from flexpin import fem
from flexpin.base.arrays import cross
from flexpin.elastic.loads import (
    beam_loads,
    beam_properties,
    element_frames,
    joint_wrench_world,
    plane_basis,
    psd_part,
    subtree_inertia_world,
)
from flexpin.errors import FrameNotFound, RobotError
from flexpin.fem.constraints import RigidLinkMap
from flexpin.fem.elements import linear_load_maps
from flexpin.fem.topology import Topology
from flexpin.motion.dynamics import RigidMotion
from flexpin.motion.rigidbody import (
    dalembert_wrench,
    point_acceleration,
    point_velocity,
    rotate_inertia,
    shift_inertia,
)
from flexpin.robot.model import ArmModel, LinkBeam

__all__ = ["LinkMesh", "ArmStructure", "build_structure", "Reuse"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
T = TypeVar("T")
#: ``reuse(kind, key, make)``: an earlier ``make()`` of an equal content ``key``, or ``make()``.
Reuse = Callable[[str, Hashable, Callable[[], Any]], Any]


@dataclass(frozen=True)
class LinkMesh:
    """Where one flexible link sits in the structure.

    Attributes:
        name: Link name.
        joint_id: Pinocchio joint carrying the link.
        nodes: (n_el + 1,) global node indices, root to tip.
        elements: (n_el,) global element indices, root to tip.
        s_m: (n_el + 1,) distance of each node from the beam start [m].
        length_m: Beam length [m].
    """

    name: str
    joint_id: int
    nodes: IntArray
    elements: IntArray
    s_m: FloatArray
    length_m: float


@dataclass(frozen=True)
class ArmStructure:
    """The arm's frame structure over the samples of one period (FE coordinates, see ``world_to_fe``).

    Attributes:
        frame: The FE topology and element properties (:class:`flexpin.fem.FrameStructure`).
        links: One :class:`LinkMesh` per flexible link, root to tip.
        world_to_fe: (3, 3) rotation from world to FE coordinates (planar arms: FE z = plane normal).
        node_positions_m: (N, n_nodes, 3) rigid positions of the nodes, world frame [m].
        element_axes: (N, n_el, 3, 3) element axes in FE coordinates (columns x, y, z).
        element_omega: (N, n_el, 3) angular velocity of each element's link, FE coordinates [rad/s].
        element_loads: (N, n_el, 2 dpn) consistent element loads in element frames [N, N m].
        nodal_loads: (N, n_nodes, dpn) loads applied at nodes, FE coordinates [N, N m].
        body_masses: (N, n_bodies, 6, 6) rigid bodies' spatial inertia about their node, FE coordinates.
        K, M: (N, nf, nf) stiffness and mass on the free dofs ((0, nf, nf) for a structure built for its
            loads alone: ``build_structure(..., matrices=False)``).
        F: (N, nf) load on the free dofs.
        end_node: Node the end frame hangs on.
        end_offset_m: (N, 3) world vector from that node to the end frame [m].
        cuts: Per flexible link, (joint id, element index) of the cut just past its root joint.
        cut_loads: (N, n_links, dpn) loads applied at a link's root node by the link itself (they cross
            the cut with the link's first element), FE coordinates.
        constraint: The rigid links' transformation ``u_frame = T(t) u`` from the free dofs of K, M, F
            to the free dofs of ``frame`` (:class:`flexpin.fem.constraints.RigidLinkMap`; ``None`` when
            there is no rigid link: the same dofs).
        rigid_links: The rigid links between flexible links (master, slave nodes).
        spring_joints: The Pinocchio joint of each of ``frame.springs``.
        spring_dofs: Its velocity index (of ``RigidMotion.tau``).
        spring_axes: (N, n_springs, 3) each spring's joint axis at each sample, FE coordinates.
        off_plane: For a planar structure, what of the arm leaves its plane (beams off the plane,
            loads or inertia out of it), which the planar model drops; ``""``: nothing.
    """

    frame: fem.FrameStructure
    links: tuple[LinkMesh, ...]
    world_to_fe: FloatArray
    node_positions_m: FloatArray
    element_axes: FloatArray
    element_omega: FloatArray
    element_loads: FloatArray
    nodal_loads: FloatArray
    body_masses: FloatArray
    K: FloatArray = field(repr=False)
    M: FloatArray = field(repr=False)
    F: FloatArray = field(repr=False)
    end_node: int = 0
    end_offset_m: FloatArray = field(default_factory=lambda: np.zeros((0, 3)), repr=False)
    cuts: tuple[tuple[int, int], ...] = ()
    cut_loads: FloatArray = field(default_factory=lambda: np.zeros((0, 0, 3)), repr=False)
    constraint: RigidLinkMap | None = field(default=None, repr=False)
    rigid_links: tuple[fem.RigidLink, ...] = ()
    off_plane: str = ""
    spring_joints: tuple[int, ...] = ()
    spring_dofs: tuple[int, ...] = ()
    spring_axes: FloatArray = field(default_factory=lambda: np.zeros((0, 0, 3)), repr=False)

    def frame_dofs(self, u: FloatArray, k: slice = slice(None)) -> FloatArray:
        """Free-dof vectors (n, nf) of K, M, F at samples ``k`` as free dofs of ``frame``: T u."""
        if self.constraint is None:
            return u
        return self.constraint.expand(u, k)

    def frame_matrices(self, A: FloatArray) -> FloatArray:
        """Matrices (N, nf_frame, nf_frame) on the frame's free dofs reduced to K's dofs: T^T A T."""
        if self.constraint is None:
            return A
        return self.constraint.reduce(A)

    @property
    def planar(self) -> bool:
        """Whether the structure is planar (3 dof per node)."""
        return bool(self.frame.planar)

    def at(self, samples: NDArray[np.int64]) -> ArmStructure:
        """The structure at some of its samples, its K and M assembled there.

        What :func:`build_structure` gives for the rigid motion at those samples (each sample's frames,
        loads and constraints are its own): a move builds its loads at every sample once
        (``matrices=False``) and its matrices at its nodes from it.
        """
        k = np.asarray(samples, dtype=np.int64)
        T = None if self.constraint is None else replace(self.constraint, C=self.constraint.C[k])
        axes, bodies = self.element_axes[k], self.body_masses[k]
        K, M = _matrices(self.frame, axes, bodies, T)
        return replace(
            self,
            node_positions_m=self.node_positions_m[k],
            element_axes=axes,
            element_omega=self.element_omega[k],
            element_loads=self.element_loads[k],
            nodal_loads=self.nodal_loads[k],
            body_masses=bodies,
            K=K,
            M=M,
            F=self.F[k],
            end_offset_m=self.end_offset_m[k],
            cut_loads=self.cut_loads[k],
            constraint=T,
            spring_axes=self.spring_axes[k],
        )

    def __repr__(self) -> str:
        n, nf = self.F.shape
        return (
            f"ArmStructure({len(self.links)} flexible links, {self.frame.nodes_m.shape[0]} nodes, "
            f"{nf} free dofs, {n} samples, {'planar' if self.planar else 'spatial'})"
        )


@dataclass
class _Builder:
    """What the steps of :func:`build_structure` collect, node by node and element by element."""

    arm: ArmModel
    rigid: RigidMotion
    P: FloatArray  # world to FE rotation
    planar: bool
    stiffness: dict[str, float]  # joints still to receive their spring
    reuse: Reuse
    positions: list[FloatArray] = field(default_factory=list)  # (N, 3) world, one per node
    elements: list[tuple[int, int]] = field(default_factory=list)
    props: list[fem.BeamProperties] = field(default_factory=list)  # one per element
    link_props: list[tuple[fem.BeamProperties, int]] = field(default_factory=list)  # (props, elements)
    axes: list[FloatArray] = field(default_factory=list)  # (N, n_el, 3, 3) FE coordinates, per link
    omega: list[FloatArray] = field(default_factory=list)  # (N, n_el, 3) FE coordinates, per link
    loads: list[FloatArray] = field(default_factory=list)  # (N, n_el, 2 dpn), per link
    springs: list[fem.RotationalSpring] = field(default_factory=list)
    spring_joints: list[int] = field(default_factory=list)  # the joint of each spring
    spring_axes: list[FloatArray] = field(default_factory=list)  # (N, 3) FE coordinates, per spring
    meshes: list[LinkMesh] = field(default_factory=list)
    cuts: list[tuple[int, int]] = field(default_factory=list)
    body_nodes: list[int] = field(default_factory=list)
    body_inertias: list[FloatArray] = field(default_factory=list)  # (N, 6, 6) world, about the node
    # (node, wrench, owner)
    body_loads: list[tuple[int, FloatArray, int | None]] = field(default_factory=list)
    rigid_links: list[tuple[int, int]] = field(default_factory=list)  # (master, slave) nodes
    # rigid links and hinges in the order they resolve, with their (N, 3) vector: node a to node b
    # (FE coordinates, set at assembly) or the hinge's axis (FE coordinates)
    ties: list[tuple[fem.RigidLink | fem.Hinge, FloatArray | None]] = field(default_factory=list)

    def add_node(self, position: FloatArray) -> int:
        self.positions.append(position)
        return len(self.positions) - 1

    def hang(self, node: int, inertia: FloatArray | None, wrench: FloatArray, owner: int | None) -> None:
        """A rigid body on ``node``: its inertia (N, 6, 6) joins the mass, its wrench (N, 6) the loads.

        ``owner``: the flexible link whose cut the load belongs to when on its root node (``None``: no
        link's, a rigid link upstream of the cut).
        """
        if inertia is not None:
            self.body_nodes.append(node)
            self.body_inertias.append(inertia)
        self.body_loads.append((node, wrench, owner))


def build_structure(
    arm: ArmModel,
    rigid: RigidMotion,
    joint_stiffness_nm_rad: Mapping[str, float] | None = None,
    timoshenko: bool = False,
    spatial: bool = False,
    reuse: Reuse | None = None,
    matrices: bool = True,
) -> ArmStructure:
    """Build the whole arm's structure, matrices and d'Alembert loads at every sample.

    Args:
        arm: The arm.
        rigid: Its rigid motion (N samples).
        joint_stiffness_nm_rad: Joint name to torsional stiffness [N m/rad]; absent joints are rigid.
        timoshenko: Use Timoshenko elements.
        spatial: Use the spatial model (6 dof per node) even for a planar arm.
        reuse: ``reuse(kind, key, make)`` returns an earlier ``make()`` for an equal content ``key``
            (``AnalysisCache.get``): the FE model, its topology (with the dof map and the assembly
            plans) and the load maps of an element length are then built once; ``None``: all built here.
        matrices: Assemble K and M; ``False``: the loads, element frames and node positions alone (K
            and M are then (0, nf, nf): a move builds its matrices at fewer samples than its loads).

    Returns:
        The :class:`ArmStructure`.

    Raises:
        RobotError: No flexible link and no joint stiffness, gravity out of a planar arm's plane without
            ``spatial``, or a joint stiffness on a joint off the chain to the end frame.
        FrameNotFound: A joint stiffness names no joint of the arm.
    """
    stiffness = dict(joint_stiffness_nm_rad or {})
    for name in stiffness:
        if name not in arm.joint_names:
            raise FrameNotFound(name, arm.joint_names, what="joint", key="joints.stiffness_nm_rad")
    planar = arm.plane_normal is not None and not spatial
    g_world = np.asarray(arm.gravity_m_s2, dtype=float)
    P = plane_basis(np.asarray(arm.plane_normal)) if planar else np.eye(3)
    if planar and abs(P[2] @ g_world) > 1e-9 * max(1.0, float(np.linalg.norm(g_world))):
        raise RobotError(
            "gravity has a component normal to the planar arm's plane: that load needs the spatial "
            "analysis (set analysis.spatial = true)"
        )
    b = _Builder(arm, rigid, P, planar, stiffness, reuse or _make)
    end_node: int | None = None
    for k, beam in enumerate(arm.beams):
        nodes_world = _link_nodes(rigid, beam)
        root = _attach_root(b, k, beam, nodes_world[:, 0], end_node)
        nodes = _mesh_link(b, k, beam, nodes_world, root)
        _hang_remainder(b, k, beam, nodes, nodes_world)
        end_node = nodes[-1]
    end_node = _hang_end(b, end_node)
    if b.stiffness:
        raise RobotError(
            f"joint stiffness given for {sorted(b.stiffness)}, which are not on the chain from the base "
            "to the end frame (joints.stiffness_nm_rad)"
        )
    return _assemble(b, end_node, timoshenko, matrices)


def _link_nodes(rigid: RigidMotion, beam: LinkBeam) -> FloatArray:
    """(N, n_el + 1, 3) rigid world positions of a link's nodes, equally spaced along its beam."""
    R, p = rigid.rotation_joint_to_world[:, beam.joint_id], rigid.position_joint_m[:, beam.joint_id]
    start = p + R @ beam.start_in_joint_m
    axis = (R @ beam.rotation_beam_in_joint)[:, :, 0]
    s = np.arange(beam.elements + 1) * (beam.length_m / beam.elements)
    s[-1] = beam.length_m
    return start[:, None, :] + s[None, :, None] * axis[:, None, :]


def _attach_root(
    b: _Builder, k: int, beam: LinkBeam, root_world: FloatArray, upstream_end: int | None
) -> int:
    """The root node of link ``k``: clamped to the base, the upstream end node, or tied through a spring.

    The rigid links before it (between the base or the upstream flexible link and this one) are rigid
    bodies: on the upstream end node, or on the node past a compliant joint among them
    (:func:`_rigid_chain`). A root that does not touch the node before it follows that node as a rigid
    body (master-slave); a compliant joint of the link itself adds a node tied to it by its spring.
    """
    model = b.arm.model
    if k == 0:
        joints = _path(model, 0, beam.joint_id)
    else:
        upstream = b.arm.beams[k - 1]
        c = upstream.child_joint_id
        joints = _path(model, c, beam.joint_id, include_start=True) if c not in (None, beam.joint_id) else []
    node = _rigid_chain(b, upstream_end, joints, beam.joint_id)
    # nothing compliant before it: the clamped base node
    node = b.add_node(root_world) if node is None else _reach(b, node, root_world, beam.length_m)
    if model.names[beam.joint_id] in b.stiffness:
        node = _spring(b, node, beam.joint_id)
    return node


def _path(model: Any, start: int | None, stop: int, include_start: bool = False) -> list[int]:
    """The joints between ``start`` and ``stop`` (exclusive; ``include_start``: with ``start``), root out.

    ``start`` 0: from the first moving joint. ``stop`` must lie in the subtree of ``start``.
    """
    out = []
    j = int(model.parents[stop])
    while j > 0 and j != start:
        out.append(j)
        j = int(model.parents[j])
    if include_start and start is not None and start > 0:
        out.append(int(start))
    return out[::-1]


def _reach(b: _Builder, node: int, position: FloatArray, length_m: float = 1.0) -> int:
    """``node``, or a new node at ``position`` (N, 3) that follows it as a rigid body (master-slave)."""
    gap = np.max(np.linalg.norm(b.positions[node] - position, axis=1))
    if gap <= 1e-9 * max(1.0, length_m):
        return node
    slave = b.add_node(position)
    b.rigid_links.append((node, slave))
    b.ties.append((fem.RigidLink(node, slave), None))
    return slave


def _spring(b: _Builder, node: int, joint_id: int) -> int:
    """A new node at ``node``, joined to it by the torsional spring of joint ``joint_id``.

    A spring whose axis stays fixed in the world is a one-axis spring of the structure; one whose axis
    the joints before it turn (spatial arms) is a ball spring of the same stiffness about every axis,
    made a one-axis spring about the joint's axis at each sample by a hinge
    (:class:`flexpin.fem.Hinge`, exact).

    Raises:
        RobotError: The joint is not revolute, or the axis of a planar structure's joint turns.
    """
    model, rigid = b.arm.model, b.rigid
    name = model.names[joint_id]
    axis_joint = _joint_axis_in_joint(model, joint_id)
    axes = (rigid.rotation_joint_to_world[:, joint_id] @ axis_joint) @ b.P.T  # (N, 3) FE coordinates
    turn = float(np.max(np.linalg.norm(axes - axes[0], axis=1)))
    k = b.stiffness.pop(name)
    new = b.add_node(b.positions[node])
    b.spring_joints.append(joint_id)
    b.spring_axes.append(axes)
    if turn <= 1e-9:  # fixed (to rounding): the exact one-axis spring of the structure
        b.springs.append(fem.RotationalSpring(node, new, np.array([k]), axes[0]))
    elif b.planar:  # a planar arm's joint axes are its normal: not met for a model that passed its checks
        raise RobotError(
            f"joints.stiffness_nm_rad.{name}: the axis of joint {name!r} turns by up to {turn:.3g} rad "
            "in a planar model (set analysis.spatial = true)"
        )
    else:
        b.springs.append(fem.RotationalSpring(node, new, np.full(3, k)))
        b.ties.append((fem.Hinge(node, new), axes / np.linalg.norm(axes, axis=1)[:, None]))
    return new


def _rigid_chain(b: _Builder, node: int | None, joints: list[int], stop: int | None) -> int | None:
    """Carry the rigid links of ``joints`` (root outward) from ``node``; the node they end on.

    A compliant joint gets a node at its origin (reached from ``node`` as a rigid body) and a node tied
    to that one by its spring; each run of rigid links from the start or from a compliant joint to the
    next one (or to ``stop``, the joint after them; ``None``: their whole subtree, payload included)
    hangs on the node it starts at, with RNEA's wrench difference as its load (its own d'Alembert
    wrench, exact). ``node`` ``None``: the ground; links before the first compliant joint are then
    clamped with the base and the first compliant joint's node becomes the clamped base node.
    """
    model, rigid = b.arm.model, b.rigid
    compliant = [j for j in joints if model.names[j] in b.stiffness]
    for i, j in enumerate(joints):
        if j in compliant:
            origin = rigid.position_joint_m[:, j]
            node = b.add_node(origin) if node is None else _reach(b, node, origin)
            node = _spring(b, node, j)
        elif i > 0 or node is None:
            continue  # inside a run (or on the ground)
        if node is None:
            continue
        after = [c for c in compliant if joints.index(c) > i]
        end = after[0] if after else stop
        at = b.positions[node]
        wrench = joint_wrench_world(rigid, j, at)
        if end is not None:
            wrench = wrench - joint_wrench_world(rigid, end, at)
        inertia = subtree_inertia_world(model, rigid, j, at, stop_joint=end)
        b.hang(node, inertia, -wrench, None)
    return node


def _mesh_link(b: _Builder, k: int, beam: LinkBeam, nodes_world: FloatArray, root: int) -> list[int]:
    """Add link ``k``'s nodes past its root and its elements, with their frames, properties and loads."""
    rigid, n_el, N = b.rigid, beam.elements, nodes_world.shape[0]
    nodes = [root] + [b.add_node(nodes_world[:, j]) for j in range(1, n_el + 1)]
    axes_w = b.rigid.rotation_joint_to_world[:, beam.joint_id] @ beam.rotation_beam_in_joint
    frame, swap = element_frames(b.P, axes_w, b.planar)
    prop = beam_properties(beam, planar_swap=swap)
    length = beam.length_m / n_el
    maps = b.reuse("load maps", (length, b.planar), lambda: linear_load_maps(length, b.planar))
    loads = beam_loads(rigid, beam, prop, frame, b.P, nodes_world, np.asarray(b.arm.gravity_m_s2), maps)
    first = len(b.elements)
    b.elements.extend(zip(nodes[:-1], nodes[1:], strict=True))
    b.props.extend([prop] * n_el)
    b.link_props.append((prop, n_el))
    b.axes.append(np.broadcast_to(frame[:, None], (N, n_el, 3, 3)))
    b.omega.append(np.broadcast_to((rigid.omega_world[:, beam.joint_id] @ b.P.T)[:, None], (N, n_el, 3)))
    b.loads.append(loads)
    b.cuts.append((beam.joint_id, first))
    s = np.arange(n_el + 1) * (beam.length_m / n_el)
    s[-1] = beam.length_m
    b.meshes.append(
        LinkMesh(
            beam.name,
            beam.joint_id,
            np.array(nodes),
            np.arange(first, first + n_el),
            s.astype(float),
            float(beam.length_m),
        )
    )
    return nodes


def _hang_remainder(b: _Builder, k: int, beam: LinkBeam, nodes: list[int], nodes_world: FloatArray) -> None:
    """The URDF inertia the uniform beam does not carry: a rigid body on the node nearest its centre."""
    rem = np.asarray(beam.remainder_inertia_in_joint, dtype=float)
    if not np.any(np.abs(rem) > 1e-12 * max(1.0, np.abs(rem).max())):
        return
    i = beam.joint_id
    s = np.arange(beam.elements + 1) * (beam.length_m / beam.elements)
    s[-1] = beam.length_m
    along = s[:, None] * beam.rotation_beam_in_joint[:, 0] + beam.start_in_joint_m
    j = int(np.argmin(np.linalg.norm(along - _link_lever(b.arm, i), axis=1)))
    about, wrench = _rigid_body_on(b, i, rem, nodes_world[:, j])
    b.hang(nodes[j], psd_part(about), wrench, k)


def _link_lever(arm: ArmModel, joint_id: int) -> FloatArray:
    """Centre of mass of a link's body in its joint frame, the payload body left out."""
    Y = arm.model.inertias[joint_id]
    if joint_id == arm.payload_joint and arm.payload_mass_kg > 0.0:
        params = Y.toDynamicParameters() - _dynamic_parameters(arm.payload_inertia_in_joint)
        if params[0] <= 0.0:
            return np.asarray(Y.lever, dtype=float)
        return np.asarray(params[1:4] / params[0], dtype=float)
    return np.asarray(Y.lever, dtype=float)


def _dynamic_parameters(Y: FloatArray) -> FloatArray:
    """The (10,) dynamic parameters (m, m c, I about the origin) of a (6, 6) Pinocchio spatial inertia."""
    m = Y[0, 0]
    mc = np.array([Y[5, 1], Y[3, 2], Y[4, 0]])  # lower-left block is m [c]_x
    Io = Y[3:, 3:]
    return np.array([m, *mc, Io[0, 0], Io[0, 1], Io[1, 1], Io[0, 2], Io[1, 2], Io[2, 2]])


def _rigid_body_on(
    b: _Builder, joint_id: int, Y: FloatArray, at: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """A rigid body riding on joint ``joint_id``'s frame, about the point ``at`` (N, 3).

    ``Y``: (6, 6) its Pinocchio spatial inertia in the joint frame. Returns its spatial inertia about
    ``at`` in world axes (N, 6, 6) and its d'Alembert wrench (weight included) about ``at`` (N, 6).
    """
    rigid, N = b.rigid, at.shape[0]
    R, p = rigid.rotation_joint_to_world[:, joint_id], rigid.position_joint_m[:, joint_id]
    r = (at - p)[:, None, :]
    w, al = rigid.omega_world[:, joint_id], rigid.alpha_world[:, joint_id]
    about = shift_inertia(rotate_inertia(np.broadcast_to(Y, (N, 6, 6)), R), at - p)
    v_node = point_velocity(rigid.velocity_origin_world[:, joint_id], w, r)[:, 0]
    acc = point_acceleration(rigid.acceleration_origin_world[:, joint_id], w, al, r)[:, 0]
    wrench = dalembert_wrench(about, v_node, w, acc - np.asarray(b.arm.gravity_m_s2), al)
    return about, wrench


def _hang_end(b: _Builder, end_node: int | None) -> int:
    """What hangs beyond the last flexible link: the rigid subtree (through RNEA's wrench) or the payload.

    The payload body on the last flexible link is a rigid body on its end node (its inertia joins the
    mass, its d'Alembert wrench and weight the loads); beyond it, it is part of the rigid subtree.

    Compliant joints between the last flexible link and the end frame carry the rigid links past them
    on springs (:func:`_rigid_chain`); an arm without flexible links is that chain from the base.
    Returns the node the end frame follows.
    """
    model = b.arm.model
    end_joint = int(model.frames[b.arm.end_frame_id].parentJoint)
    c = b.arm.beams[-1].child_joint_id if b.arm.beams else 0
    if c is None:  # the end frame on the last flexible link: the payload hangs on its end node
        assert end_node is not None
        F = b.rigid.payload_force_n
        moment = b.rigid.payload_moment_nm + cross(b.rigid.end_position_m - b.positions[end_node], F)
        owner = len(b.arm.beams) - 1
        b.hang(end_node, None, np.concatenate([F, moment], axis=1), owner)
        if b.arm.payload_mass_kg > 0.0:  # the payload body: a rigid body on the end node
            about, wrench = _rigid_body_on(
                b, end_joint, np.asarray(b.arm.payload_inertia_in_joint), b.positions[end_node]
            )
            b.hang(end_node, about, wrench, owner)
        return end_node
    if c == 0:
        joints = _path(model, 0, end_joint) + ([end_joint] if end_joint > 0 else [])
    elif c == end_joint:
        joints = [c]
    elif c in list(model.supports[end_joint]):
        joints = _path(model, c, end_joint, include_start=True) + ([end_joint] if end_joint != c else [])
    else:
        joints = [c]
    node = _rigid_chain(b, end_node, joints, None)
    if node is None:
        raise RobotError(
            "no flexible link and no compliant joint on the chain to the end frame: name a link in "
            "links.flexible or give a joint stiffness in joints.stiffness_nm_rad"
        )
    return node


def _assemble(b: _Builder, end_node: int, timoshenko: bool, matrices: bool = True) -> ArmStructure:
    """The FE structure of what the steps collected: its F and (``matrices``) K and M at every sample."""
    P, planar, N = b.P, b.planar, b.rigid.time_s.shape[0]
    dpn = 3 if planar else 6
    node_world = np.stack(b.positions, axis=1)  # (N, nn, 3)
    # the first flexible joint at t_0 (without flexible links: the base node)
    origin = b.rigid.position_joint_m[0, b.arm.beams[0].joint_id] + 0.0 if b.arm.beams else b.positions[0][0]
    node_fe = (node_world - origin) @ P.T
    off_plane = _off_plane(node_world, node_fe) if planar else ""
    if planar:
        node_fe[..., 2] = 0.0
    if not b.axes:  # springs and rigid bodies only
        b.axes.append(np.zeros((N, 0, 3, 3)))
        b.loads.append(np.zeros((N, 0, 2 * dpn)))
        b.omega.append(np.zeros((N, 0, 3)))
    element_axes, element_loads = np.concatenate(b.axes, axis=1), np.concatenate(b.loads, axis=1)
    Pb = np.zeros((6, 6))
    Pb[:3, :3], Pb[3:, 3:] = P, P
    bodies = (
        np.stack([Pb @ m @ Pb.T for m in b.body_inertias], axis=1)
        if b.body_inertias
        else np.zeros((N, 0, 6, 6))
    )
    nodal = np.zeros((N, len(b.positions), dpn))
    cut_loads = np.zeros((N, len(b.meshes), dpn))  # loads at a link's root node that belong to the link
    dropped, kept = 0.0, 1e-300
    for node, wrench, owner in b.body_loads:
        w_fe = wrench @ Pb.T
        if planar:
            dropped = max(dropped, float(np.abs(w_fe[:, 2:5]).max(initial=0.0)))
            kept = max(kept, float(np.abs(w_fe[:, [0, 1, 5]]).max(initial=0.0)))
        w_fe = w_fe[:, [0, 1, 5]] if planar else w_fe
        nodal[:, node] += w_fe
        if owner is not None and node == b.meshes[owner].nodes[0]:
            cut_loads[:, owner] += w_fe
    if planar and not off_plane and dropped > 1e-9 * kept:
        off_plane = (
            f"loads out of its plane (the payload or the rigid bodies' inertia: {dropped / kept:.3g} of "
            "the in-plane load)"
        )
    frame = _frame(b, node_fe[0], element_axes[0], bodies[0], timoshenko)
    F = fem.element_loads_to_global(frame, element_loads, element_axes) + fem.nodal_loads(frame, nodal)
    links = tuple(fem.RigidLink(m, s) for m, s in b.rigid_links)
    T = None
    if b.ties:
        vectors = [_tie_vector(t, v, node_fe) for t, v in b.ties]
        T = fem.constraint_transform(frame, [t for t, _ in b.ties], np.stack(vectors, axis=1))
        F = T.reduce(F)
    K = M = np.zeros((0, F.shape[1], F.shape[1]))
    if matrices:
        K, M = _matrices(frame, element_axes, bodies, T)
    return ArmStructure(
        frame=frame,
        links=tuple(b.meshes),
        world_to_fe=P,
        node_positions_m=node_world,
        element_axes=element_axes,
        element_omega=np.concatenate(b.omega, axis=1),
        element_loads=element_loads,
        nodal_loads=nodal,
        body_masses=bodies,
        K=K,
        M=M,
        F=np.asarray(F),
        end_node=end_node,
        end_offset_m=b.rigid.end_position_m - b.positions[end_node],
        cuts=tuple(b.cuts),
        cut_loads=cut_loads,
        constraint=T,
        rigid_links=links,
        off_plane=off_plane,
        spring_joints=tuple(b.spring_joints),
        spring_dofs=tuple(int(b.arm.model.joints[j].idx_v) for j in b.spring_joints),
        spring_axes=np.stack(b.spring_axes, axis=1) if b.spring_axes else np.zeros((N, 0, 3)),
    )


def _matrices(
    frame: fem.FrameStructure, element_axes: FloatArray, bodies: FloatArray, T: RigidLinkMap | None
) -> tuple[FloatArray, FloatArray]:
    """K and M (N, nf, nf) of the samples' element axes and rigid bodies, on the constrained dofs."""
    K, M = fem.assemble_series(frame, element_axes, bodies)
    if T is not None:
        K, M = T.reduce(K), T.reduce(M)
        K, M = 0.5 * (K + np.swapaxes(K, 1, 2)), 0.5 * (M + np.swapaxes(M, 1, 2))
    return K, M


def _tie_vector(tie: fem.RigidLink | fem.Hinge, axis: FloatArray | None, node_fe: FloatArray) -> FloatArray:
    """(N, 3) FE coordinates: a rigid link's offset from master to slave node, a hinge's axis."""
    if isinstance(tie, fem.RigidLink):
        return node_fe[:, tie.slave] - node_fe[:, tie.master]
    assert axis is not None
    return axis


def _off_plane(node_world: FloatArray, node_fe: FloatArray) -> str:
    """What of a planar structure's nodes leaves the plane (the planar model projects them onto it)."""
    out = node_fe[..., 2] - node_fe[:1, :1, 2]  # (N, nn) along the plane normal, from the first node
    size = max(1.0, float(np.ptp(node_world.reshape(-1, 3), axis=0).max(initial=0.0)))
    worst = float(np.abs(out).max(initial=0.0))
    if worst <= 1e-9 * size:
        return ""
    return f"beams off its plane (by up to {worst:.3g} m along the joint axis)"


def _frame(
    b: _Builder, nodes_fe: FloatArray, axes: FloatArray, bodies: FloatArray, timoshenko: bool
) -> fem.FrameStructure:
    """The FE model at the first sample (its topology shared when met before; reused when all is)."""
    elements = np.array(b.elements)
    springs = tuple(b.springs)
    topology = Topology.of(len(b.positions), b.planar, elements, (0,), (), springs)
    shared = b.reuse("fe topology", topology, lambda: topology)
    key = (topology, tuple(b.link_props), tuple(tuple(s.stiffness_nm_rad) for s in springs), timoshenko) + (
        tuple(b.body_nodes),
        nodes_fe.tobytes(),
        axes.tobytes(),
        bodies.tobytes(),
    )
    return b.reuse(
        "fe model",
        key,
        lambda: fem.FrameStructure(
            nodes_m=nodes_fe,
            elements=elements,
            properties=tuple(b.props),
            planar=b.planar,
            element_axes=axes,
            clamped=(0,),
            springs=springs,
            body_nodes=tuple(b.body_nodes),
            body_masses=bodies,
            timoshenko=timoshenko,
            topology=shared,
        ),
    )


def _make(kind: str, key: Hashable, make: Callable[[], T]) -> T:
    """The reuse of nothing: ``make()``."""
    return make()


def _joint_axis_in_joint(model: Any, joint_id: int) -> FloatArray:
    """Unit rotation axis of a revolute joint in its own frame (from its motion subspace)."""
    import pinocchio as pin

    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    J = pin.getJointJacobian(model, data, joint_id, pin.ReferenceFrame.LOCAL)
    w = J[3:, model.joints[joint_id].idx_v]
    if model.joints[joint_id].nv != 1 or np.linalg.norm(w) < 1e-9:
        raise RobotError(f"joint {model.names[joint_id]!r}: joint stiffness needs a revolute joint")
    return w / np.linalg.norm(w)
