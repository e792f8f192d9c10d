"""The whole arm as one elastic frame structure at every sample of its rigid motion.

Each flexible link is a straight beam meshed with frame elements; consecutive links share the node at
their joint (a motor-held, rigid connection) or, with a joint stiffness, two nodes whose translations are
tied and whose rotation about the joint axis is a torsional spring; a rigid link between two flexible
ones is a rigid body: the downstream root node follows the upstream end node exactly (master-slave,
u_s = u_m + theta_m x r, theta_s = theta_m, :mod:`flexpin.fem.constraints`) and the link's inertia hangs
on the upstream end node; the base is clamped; a rigid subtree beyond the last flexible link and the URDF
inertia a uniform beam does not carry hang on nodes as rigid bodies. Elastic displacements u are small,
measured from the rigid configuration, in world axes:

    M(t) u'' + C(t) u' + K(t) u = f(t).

Element matrices are constant in their link frame; only rotations change with t. The load is the
d'Alembert load of the rigid motion: per element the distributed load q(s) = mu (g - a(s)), with
a(s) = a_O + alpha x r + omega x (omega x r) linear along the element, as consistent nodal loads, plus
the payload at the end frame and the inertial wrenches of the rigid bodies.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from flexpin import fem
from flexpin._arrays import cross
from flexpin.errors import RobotError
from flexpin.rigidfield import (
    dalembert_wrench,
    point_acceleration,
    point_velocity,
    rotate_inertia,
    shift_inertia,
    spatial_inertia,
)
from flexpin.sections import Material, Section

__all__ = ["LinkMesh", "ArmStructure", "build_structure", "beam_properties", "joint_wrench_world"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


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
        K, M: (N, nf, nf) stiffness and mass on the free dofs.
        F: (N, nf) load on the free dofs.
        end_node: Node the end frame hangs on.
        end_offset_m: (N, 3) world vector from that node to the end frame [m].
        cuts: Per flexible link, (joint id, element index) of the cut just past its root joint.
        cut_loads: (N, n_links, dpn) loads applied at a link's root node by the link itself (they cross
            the cut with the link's first element), FE coordinates.
        constraint: The rigid links' transformation ``u_frame = T(t) u`` from the free dofs of K, M, F
            to the free dofs of ``frame`` (:class:`flexpin.fem.RigidLinkMap`; ``None`` when there is
            no rigid link: the same dofs).
        rigid_links: The rigid links between flexible links (master, slave nodes).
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
    constraint: fem.RigidLinkMap | None = field(default=None, repr=False)
    rigid_links: tuple[fem.RigidLink, ...] = ()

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

    def __repr__(self) -> str:
        n, nf = self.F.shape
        return (
            f"ArmStructure({len(self.links)} flexible links, {self.frame.nodes_m.shape[0]} nodes, "
            f"{nf} free dofs, {n} samples, {'planar' if self.planar else 'spatial'})"
        )


@lru_cache(maxsize=16)
def _plane_basis(normal_xyz: tuple[float, ...]) -> FloatArray:
    """Rows: FE x, y, z in world axes, with FE z = the plane normal and FE x near world x (read-only)."""
    normal = np.array(normal_xyz)
    z = normal / np.linalg.norm(normal)
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    if np.linalg.norm(x) < 1e-6:
        x = np.array([0.0, 1.0, 0.0]) - z[1] * z
    x /= np.linalg.norm(x)
    basis = np.vstack([x, cross(z, x), z])
    basis.flags.writeable = False
    return basis


def _to_frame(frame: FloatArray, P: FloatArray, v: FloatArray) -> FloatArray:
    """Components in element frames, frame^T P v, of world vectors v (N, n, 3); frame (N, 3, 3)."""
    return v @ (P.T @ frame)


def _element_frame(P: FloatArray, axes_w: FloatArray, planar: bool) -> tuple[FloatArray, bool]:
    """A link's element frames (N, 3, 3) in FE coordinates, columns x, y, z, and the planar y-z swap.

    Planar: x is the beam axis in the plane, z the plane normal, y = z x x; the section's y and z swap
    when its beam y axis is nearer the plane normal than its z axis (in-plane bending about FE z).
    """
    if not planar:
        return P @ axes_w, False
    ex = axes_w[:, :, 0] @ P.T
    frame = np.zeros((len(ex), 3, 3))
    frame[:, :, 0] = ex
    frame[:, 0, 1], frame[:, 1, 1] = -ex[:, 1], ex[:, 0]  # z x x with z = (0, 0, 1)
    frame[:, 2, 2] = 1.0
    normal_w = P[2]
    swap = abs(axes_w[0, :, 1] @ normal_w) > abs(axes_w[0, :, 2] @ normal_w)
    return frame, bool(swap)


def beam_properties(beam, planar_swap: bool = False) -> fem.BeamProperties:
    """FE properties of a link's beam; ``planar_swap`` exchanges y and z (in-plane bending about y)."""
    return _beam_properties(beam.section, beam.material, float(beam.mass_per_length_kg_m), bool(planar_swap))


@lru_cache(maxsize=64)
def _beam_properties(
    s: Section, mat: Material, mass_per_length_kg_m: float, planar_swap: bool
) -> fem.BeamProperties:
    """:func:`beam_properties` of a section, material and mass per length (cached: built per build)."""
    iy, iz, cy, cz, ky, kz = (
        s.iy_m4,
        s.iz_m4,
        s.extreme_y_m,
        s.extreme_z_m,
        s.shear_factor_y,
        s.shear_factor_z,
    )
    if planar_swap:
        iy, iz, cy, cz, ky, kz = iz, iy, cz, cy, kz, ky
    return fem.BeamProperties(
        youngs_modulus_pa=mat.youngs_modulus_pa,
        shear_modulus_pa=mat.shear_modulus_pa,
        density_kg_m3=mat.density_kg_m3,
        area_m2=s.area_m2,
        iy_m4=iy,
        iz_m4=iz,
        j_m4=s.j_m4,
        shear_factor_y=ky,
        shear_factor_z=kz,
        extreme_y_m=cy,
        extreme_z_m=cz,
        torsion_radius_m=s.torsion_radius_m,
        mass_per_length_kg_m=mass_per_length_kg_m,
    )


def _psd_part(inertia: FloatArray) -> FloatArray:
    """The positive semi-definite part of symmetric (..., 6, 6) matrices (negative eigenvalues cut).

    A URDF inertia minus the uniform beam's can be indefinite (a first moment with no mass of its own);
    its loads enter exactly, its mass matrix only where it is physical.
    """
    sym = 0.5 * (inertia + np.swapaxes(inertia, -1, -2))
    w, V = np.linalg.eigh(sym)
    return (V * np.clip(w, 0.0, None)[..., None, :]) @ np.swapaxes(V, -1, -2)


@lru_cache(maxsize=64)
def _unit_load_maps(length_m: float, planar: bool) -> tuple[FloatArray, FloatArray]:
    """Linear maps from end values of q (force/length) and m (moment/length) to element loads.

    Returns:
        ``(Bq, Bm)``: f_e = Bq @ [q_start, q_end] + Bm @ [m_start, m_end] (local components), read-only
        (cached per element length).
    """
    nq, nm = (2, 1) if planar else (3, 3)
    cols_q, cols_m = [], []
    for end in range(2):
        for k in range(nq):
            q = np.zeros((2, nq))
            q[end, k] = 1.0
            cols_q.append(fem.distributed_load_local(length_m, q[0], q[1], planar=planar))
        for k in range(nm):
            m = np.zeros((2, nm))
            m[end, k] = 1.0
            cols_m.append(
                fem.distributed_load_local(length_m, np.zeros(nq), np.zeros(nq), m[0], m[1], planar=planar)
            )
    Bq, Bm = np.array(cols_q).T, np.array(cols_m).T
    Bq.flags.writeable = Bm.flags.writeable = False
    return Bq, Bm


def _joint_axis_in_joint(model, joint_id: int) -> FloatArray:
    """Unit rotation axis of a revolute joint in its own frame (from its motion subspace)."""
    import pinocchio as pin

    data = model.createData()
    q = pin.neutral(model)
    pin.computeJointJacobians(model, data, q)
    J = pin.getJointJacobian(model, data, joint_id, pin.ReferenceFrame.LOCAL)
    iv = model.joints[joint_id].idx_v
    w = J[3:, iv]
    if model.joints[joint_id].nv != 1 or np.linalg.norm(w) < 1e-9:
        raise RobotError(f"joint {model.names[joint_id]!r}: joint stiffness needs a revolute joint")
    return w / np.linalg.norm(w)


def _subtree_inertia_world(
    model, rigid, root_joint: int, point_m: FloatArray, stop_joint: int | None = None
) -> FloatArray:
    """Composite spatial inertia (N, 6, 6) of the subtree of ``root_joint`` (locked), about point_m.

    With ``stop_joint``: without the subtree of ``stop_joint`` (a rigid link between flexible ones).
    """
    ids = [
        j
        for j in range(1, model.njoints)
        if root_joint in model.supports[j] and (stop_joint is None or stop_joint not in model.supports[j])
    ]
    total = np.zeros((point_m.shape[0], 6, 6))
    for j in ids:
        Y = model.inertias[j]
        R = rigid.rotation_joint_to_world[:, j]
        com_world = rigid.position_joint_m[:, j] + R @ Y.lever
        inertia_world = R @ Y.inertia @ np.swapaxes(R, -1, -2)
        about_com = spatial_inertia(np.full(R.shape[0], Y.mass), np.zeros_like(com_world), inertia_world)
        total += shift_inertia(about_com, point_m - com_world)
    return total


def joint_wrench_world(rigid, joint_id: int, point_m: FloatArray, k: slice = slice(None)) -> FloatArray:
    """(N, 6) RNEA's wrench of joint ``joint_id`` (data.f) in world axes, about ``point_m`` (N, 3).

    ``k``: the samples (``point_m`` is given at those).
    """
    R = rigid.rotation_joint_to_world[k, joint_id]
    force = np.einsum("nij,nj->ni", R, rigid.wrench_in_joint[k, joint_id, :3])
    moment = np.einsum("nij,nj->ni", R, rigid.wrench_in_joint[k, joint_id, 3:])
    lever = rigid.position_joint_m[k, joint_id] - point_m
    return np.concatenate([force, moment + cross(lever, force)], axis=1)


def build_structure(
    arm,
    rigid,
    joint_stiffness_nm_rad: dict[str, float] | None = None,
    timoshenko: bool = False,
    spatial: bool = False,
) -> ArmStructure:
    """Build the whole arm's structure, matrices and d'Alembert loads at every sample.

    Args:
        arm: The :class:`flexpin.robot.ArmModel`.
        rigid: The :class:`flexpin.dynamics.RigidMotion` (N samples).
        joint_stiffness_nm_rad: Joint name to torsional stiffness [N m/rad]; absent joints are rigid.
        timoshenko: Use Timoshenko elements.
        spatial: Use the spatial model (6 dof per node) even for a planar arm.

    Returns:
        The :class:`ArmStructure`.

    Raises:
        RobotError: Gravity out of a planar arm's plane without ``spatial``, or a joint stiffness on a
            joint that joins no two flexible links.
    """
    model = arm.model
    stiff = dict(joint_stiffness_nm_rad or {})
    beams = tuple(arm.beams)
    if not beams:
        raise RobotError("no flexible link: name at least one in links.flexible")
    planar = arm.plane_normal is not None and not spatial
    g_world = np.asarray(arm.gravity_m_s2, dtype=float)
    P = _plane_basis(tuple(float(c) for c in arm.plane_normal)) if planar else np.eye(3)
    if planar and abs(P[2] @ g_world) > 1e-9 * max(1.0, float(np.linalg.norm(g_world))):
        raise RobotError(
            "gravity has a component normal to the planar arm's plane: that load needs the spatial "
            "analysis (set analysis.spatial = true)"
        )
    N = rigid.time_s.shape[0]
    dpn = 3 if planar else 6
    origin = rigid.position_joint_m[0, beams[0].joint_id] + 0.0

    positions: list[FloatArray] = []  # (N, 3) world, one per node
    elements: list[tuple[int, int]] = []
    props: list[fem.BeamProperties] = []
    axes_series: list[FloatArray] = []  # (N, n_el, 3, 3) FE coordinates, one per link
    omega_series: list[FloatArray] = []  # (N, n_el, 3) FE coordinates, one per link
    loads: list[FloatArray] = []  # (N, n_el, 2 dpn), one per link
    springs: list[fem.RotationalSpring] = []
    meshes: list[LinkMesh] = []
    cuts: list[tuple[int, int]] = []
    body_nodes: list[int] = []
    body_series: list[FloatArray] = []  # (N, 6, 6) world, about the node
    body_loads: list[tuple[int, FloatArray, int]] = []  # (node, (N, 6) world wrench about it, owner link)
    rigid_links: list[tuple[int, int]] = []  # (master, slave) nodes

    prev_end: int | None = None
    prev_child: int | None = None
    for b, beam in enumerate(beams):
        i = beam.joint_id
        R = rigid.rotation_joint_to_world[:, i]
        p = rigid.position_joint_m[:, i]
        start = p + R @ beam.start_in_joint_m
        axes_w = R @ beam.rotation_beam_in_joint
        n_el = int(beam.elements)
        s = np.arange(n_el + 1) * (beam.length_m / n_el)  # np.linspace, without its overhead
        s[-1] = beam.length_m
        pos = start[:, None, :] + s[None, :, None] * axes_w[:, None, :, 0]

        # root node: clamped to the base, shared with the upstream link, or tied through a spring
        if b == 0:
            root = len(positions)
            positions.append(pos[:, 0])
            clamped = (root,)
        else:
            if prev_end is None:  # set at the end of every iteration; positions[None] would raise this
                raise TypeError(f"build_structure: link {b} has no upstream end node")
            gap = np.max(np.linalg.norm(positions[prev_end] - pos[:, 0], axis=1))
            attach = prev_end  # the node the link's root hangs on (rigidly, or through a spring)
            if gap > 1e-9 * max(1.0, beam.length_m):  # a rigid offset: master-slave constraint
                attach = len(positions)
                positions.append(pos[:, 0])
                rigid_links.append((prev_end, attach))
            if prev_child is not None and prev_child != i:
                # rigid links between the two: their bodies ride on the upstream end node; their load
                # is RNEA's wrench difference (their own d'Alembert wrench), exact
                upstream = positions[prev_end]
                rest = joint_wrench_world(rigid, prev_child, upstream) - joint_wrench_world(
                    rigid, i, upstream
                )
                body_loads.append((prev_end, -rest, b - 1))
                body_nodes.append(prev_end)
                body_series.append(_subtree_inertia_world(model, rigid, prev_child, upstream, stop_joint=i))
            name = model.names[i]
            if name in stiff:
                root = len(positions)
                positions.append(pos[:, 0])
                axis = P @ (R[0] @ _joint_axis_in_joint(model, i))
                springs.append(fem.RotationalSpring(attach, root, np.array([stiff.pop(name)]), axis))
            else:
                root = attach
        nodes = [root] + list(range(len(positions), len(positions) + n_el))
        positions.extend(pos[:, k] for k in range(1, n_el + 1))

        frame, swap = _element_frame(P, axes_w, planar)
        prop = beam_properties(beam, planar_swap=swap)

        # d'Alembert distributed load q(s) = mu (g - a(s)) at the nodes, element frame components
        mu = prop.mu_kg_m
        r = pos - p[:, None, :]
        acc = point_acceleration(
            rigid.acceleration_origin_world[:, i], rigid.omega_world[:, i], rigid.alpha_world[:, i], r
        )
        q_world = mu * (g_world[None, None, :] - acc)
        q_local = _to_frame(frame, P, q_world)
        nq = 2 if planar else 3
        Bq, Bm = _unit_load_maps(beam.length_m / n_el, planar)
        f_el = np.concatenate([q_local[:, :-1, :nq], q_local[:, 1:, :nq]], axis=2) @ Bq.T
        if not planar:
            # torsional inertia mu/A (Iy+Iz) per length: moment -(I_t alpha + omega x I_t omega)
            it = prop.polar_inertia_per_length_kg_m
            e = axes_w[:, :, 0]
            w, al = rigid.omega_world[:, i], rigid.alpha_world[:, i]
            m_world = -it * (
                np.einsum("ni,ni->n", al, e)[:, None] * e + np.einsum("ni,ni->n", w, e)[:, None] * cross(w, e)
            )
            m_local = _to_frame(frame, P, m_world[:, None])[:, 0]
            f_el = f_el + (Bm @ np.concatenate([m_local, m_local], axis=1).T).T[:, None, :]
        elements.extend(zip(nodes[:-1], nodes[1:], strict=True))
        props.extend([prop] * n_el)
        axes_series.append(np.broadcast_to(frame[:, None], (N, n_el, 3, 3)))
        omega_series.append(np.broadcast_to((rigid.omega_world[:, i] @ P.T)[:, None], (N, n_el, 3)))
        loads.append(f_el)
        first_el = len(elements) - n_el
        cuts.append((i, first_el))
        meshes.append(
            LinkMesh(
                beam.name, i, np.array(nodes), np.arange(first_el, len(elements)), s, float(beam.length_m)
            )
        )

        # URDF inertia the uniform beam does not carry: a rigid body on the node nearest its centre
        rem = np.asarray(beam.remainder_inertia_in_joint, dtype=float)
        if np.any(np.abs(rem) > 1e-12 * max(1.0, np.abs(rem).max())):
            com = model.inertias[i].lever
            along = s[:, None] * beam.rotation_beam_in_joint[:, 0] + beam.start_in_joint_m
            k = int(np.argmin(np.linalg.norm(along - com, axis=1)))
            node_world = pos[:, k]
            about = shift_inertia(rotate_inertia(np.broadcast_to(rem, (N, 6, 6)), R), node_world - p)
            v_node = point_velocity(
                rigid.velocity_origin_world[:, i],
                rigid.omega_world[:, i],
                node_world[:, None, :] - p[:, None, :],
            )[:, 0]
            wrench = dalembert_wrench(
                about, v_node, rigid.omega_world[:, i], acc[:, k] - g_world, rigid.alpha_world[:, i]
            )
            body_nodes.append(nodes[k])
            body_series.append(_psd_part(about))
            body_loads.append((nodes[k], wrench, b))
        prev_end, prev_child = nodes[-1], beam.child_joint_id

    # what hangs beyond the last flexible link: the rigid subtree (through RNEA's wrench) or the payload
    last = beams[-1]
    if prev_end is None:  # beams is not empty, so the loop set it; positions[None] would raise this
        raise TypeError("build_structure: no end node after the flexible links")
    end_node = prev_end
    end_world = rigid.end_position_m
    end_offset = end_world - positions[end_node]
    if last.child_joint_id is not None:
        c = last.child_joint_id
        body_loads.append((end_node, -joint_wrench_world(rigid, c, positions[end_node]), len(beams) - 1))
        body_nodes.append(end_node)
        body_series.append(_subtree_inertia_world(model, rigid, c, positions[end_node]))
    else:
        F = rigid.payload_force_n
        moment = rigid.payload_moment_nm + cross(end_offset, F)
        body_loads.append((end_node, np.concatenate([F, moment], axis=1), len(beams) - 1))
    if stiff:
        raise RobotError(f"joint stiffness given for {sorted(stiff)}, which join no two flexible links")

    node_world = np.stack(positions, axis=1)  # (N, nn, 3)
    node_fe = (node_world - origin) @ P.T
    if planar:
        node_fe[..., 2] = 0.0
    element_axes = np.concatenate(axes_series, axis=1)
    element_loads = np.concatenate(loads, axis=1)
    Pb = np.zeros((6, 6))
    Pb[:3, :3], Pb[3:, 3:] = P, P
    bodies = np.stack([Pb @ m @ Pb.T for m in body_series], axis=1) if body_series else np.zeros((N, 0, 6, 6))
    nodal = np.zeros((N, len(positions), dpn))
    cut_loads = np.zeros((N, len(beams), dpn))  # loads at a link's root node that belong to the link
    for node, wrench, owner in body_loads:
        w_fe = wrench @ Pb.T
        w_fe = w_fe[:, [0, 1, 5]] if planar else w_fe
        nodal[:, node] += w_fe
        if node == meshes[owner].nodes[0]:
            cut_loads[:, owner] += w_fe
    frame_ref = fem.FrameStructure(
        nodes_m=node_fe[0],
        elements=np.array(elements),
        properties=tuple(props),
        planar=planar,
        element_axes=element_axes[0],
        clamped=clamped,
        springs=tuple(springs),
        body_nodes=tuple(body_nodes),
        body_masses=bodies[0],
        timoshenko=timoshenko,
    )
    K, M = fem.assemble_series(frame_ref, element_axes, bodies)
    F_free = fem.element_loads_to_global(frame_ref, element_loads, element_axes)
    F_free = F_free + fem.nodal_loads(frame_ref, nodal)
    links = tuple(fem.RigidLink(m, sl) for m, sl in rigid_links)
    T = None
    if links:
        offsets = np.stack([node_fe[:, sl] - node_fe[:, m] for m, sl in rigid_links], axis=1)
        T = fem.rigid_link_transform(frame_ref, links, offsets)
        K, M, F_free = T.reduce(K), T.reduce(M), T.reduce(F_free)
        K, M = 0.5 * (K + np.swapaxes(K, 1, 2)), 0.5 * (M + np.swapaxes(M, 1, 2))
    return ArmStructure(
        frame=frame_ref,
        links=tuple(meshes),
        world_to_fe=P,
        node_positions_m=node_world,
        element_axes=element_axes,
        element_omega=np.concatenate(omega_series, axis=1),
        element_loads=element_loads,
        nodal_loads=nodal,
        body_masses=bodies,
        K=K,
        M=M,
        F=np.asarray(F_free),
        end_node=end_node,
        end_offset_m=end_offset,
        cuts=tuple(cuts),
        cut_loads=cut_loads,
        constraint=T,
        rigid_links=links,
    )
