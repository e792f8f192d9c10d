"""The equilibrium check of the whole-arm loads: the quasi-static cut wrenches against RNEA's.

Under the d'Alembert loads alone the structure is in equilibrium, so the internal wrench at the cut just
past each flexible link's root joint must equal the wrench RNEA says the joint transmits (Pinocchio's
``data.f``, the parent on the subtree, in the joint frame), whatever the stiffness, when the beams'
mass model equals the link inertias of the Pinocchio model. A joint spring carries its joint's moment
about the axis: k phi = -tau, RNEA's joint torque (the load the motor balances in the rigid motion turns
the spring), which is the check of an arm of rigid links on springs (it has no cut through a beam).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexpin import fem
from flexpin.elastic.loads import joint_wrench_world
from flexpin.elastic.whole_arm import ArmStructure
from flexpin.motion.dynamics import RigidMotion

__all__ = ["cut_wrenches", "spring_moments", "equilibrium_residual", "equilibrium_worst"]

FloatArray = NDArray[np.float64]


def _cut_wrenches_world(structure: ArmStructure, end_forces: FloatArray, k: slice) -> FloatArray:
    """(N, n_links, 6) wrench of the upstream structure on each link's subtree, about its root node."""
    planar = structure.planar
    out = []
    for b, (_, e) in enumerate(structure.cuts):
        f_loc = end_forces[:, e, 0]  # the node's force on the link's first element, element frame
        axes = structure.element_axes[k, e]
        if planar:
            force = np.einsum("nij,nj->ni", axes[:, :, :2], f_loc[:, :2])
            moment = np.zeros_like(force)
            moment[:, 2] = f_loc[:, 2]
            extra = structure.cut_loads[k, b]
            force[:, :2] -= extra[:, :2]
            moment[:, 2] -= extra[:, 2]
        else:
            force = np.einsum("nij,nj->ni", axes, f_loc[:, :3]) - structure.cut_loads[k, b, :3]
            moment = np.einsum("nij,nj->ni", axes, f_loc[:, 3:]) - structure.cut_loads[k, b, 3:]
        P = structure.world_to_fe
        out.append(np.concatenate([force @ P, moment @ P], axis=1))
    return np.stack(out, axis=1)


def cut_wrenches(
    structure: ArmStructure,
    rigid: RigidMotion,
    every: int = 1,
    u_static: FloatArray | None = None,
    end_forces: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Quasi-static internal wrench at the cut past each flexible link's root joint, and RNEA's.

    Both (N / every, n_links, 6), world axes, (force, moment about the link's root node); the first is
    the force the upstream structure exerts on the link's subtree under K u = f, the second Pinocchio's
    ``data.f`` of the link's joint transported to the same point. ``every``: use every n-th sample;
    ``u_static``: the solution of K u = f at those samples (N / every, nf) when already solved;
    ``end_forces``: its element end forces (:func:`flexpin.fem.end_forces`) when already recovered.
    """
    k = slice(None, None, every)
    n = len(structure.F[k])
    if not structure.cuts:
        return np.zeros((n, 0, 6)), np.zeros((n, 0, 6))
    ends = end_forces
    if ends is None:
        if u_static is None:
            u_static = fem.quasistatic_series(structure.K[k], structure.F[k]).u
        u = structure.frame_dofs(u_static, k)
        ends = fem.end_forces(structure.frame, u, structure.element_axes[k], structure.element_loads[k])
    cut = _cut_wrenches_world(structure, ends, k)
    ref = [
        joint_wrench_world(rigid, j, structure.node_positions_m[k, structure.links[b].nodes[0]], k)
        for b, (j, _) in enumerate(structure.cuts)
    ]
    return cut, np.stack(ref, axis=1)


def spring_moments(
    structure: ArmStructure, rigid: RigidMotion, every: int = 1, u_static: FloatArray | None = None
) -> tuple[FloatArray, FloatArray]:
    """Quasi-static moment of each joint spring about its axis, k phi, and RNEA's joint torque.

    Both (N / every, n_springs) [N m]; in equilibrium ``k phi = -tau``. ``every``, ``u_static``: as for
    :func:`cut_wrenches`.
    """
    k = slice(None, None, every)
    springs = structure.frame.springs
    n = len(structure.F[k])
    if not springs:
        return np.zeros((n, 0)), np.zeros((n, 0))
    if u_static is None:
        u_static = fem.quasistatic_series(structure.K[k], structure.F[k]).u
    fields = fem.expand(structure.frame, structure.frame_dofs(u_static, k))
    rot = fields[..., 2:3] if structure.planar else fields[..., 3:]
    axes = structure.spring_axes[k]
    if structure.planar:
        axes = axes[..., 2:3]
    turn = np.stack([rot[:, s.node_b] - rot[:, s.node_a] for s in springs], axis=1)  # (n, ns, 3 or 1)
    stiffness = np.array([float(s.stiffness_nm_rad[0]) for s in springs])
    moment = stiffness * np.einsum("nsi,nsi->ns", turn, axes)
    return moment, rigid.tau[k][:, list(structure.spring_dofs)]


def _length(structure: ArmStructure) -> float:
    """The arm's size [m]: the largest extent of its nodes at the first sample (at least 1 mm)."""
    nodes = np.asarray(structure.node_positions_m[0])
    return max(float(np.ptp(nodes, axis=0).max()) if len(nodes) else 0.0, 1e-3)


def _scales(force: float, moment: float, length_m: float) -> tuple[float, float]:
    """The force and moment scales of a relative residual: each at least the other over (times) the size.

    A motion whose joints carry forces but (almost) no moments (a link spinning at a constant rate)
    measures its moment imbalance against force x size, not against a round-off moment.
    """
    f = max(force, moment / length_m, 1e-300)
    return f, max(moment, force * length_m, 1e-300)


def equilibrium_residual(
    structure: ArmStructure,
    rigid: RigidMotion,
    every: int = 1,
    u_static: FloatArray | None = None,
    end_forces: FloatArray | None = None,
) -> float:
    """Max relative difference between the quasi-static cut wrenches and RNEA's joint wrenches.

    Forces and moments are scaled separately by their largest magnitude over samples and joints; a
    planar structure is compared on what it carries (in-plane force, moment about the normal).
    ``every``, ``u_static``, ``end_forces``: as for :func:`cut_wrenches`.
    """
    return equilibrium_worst(structure, rigid, every, u_static, end_forces)[0]


def equilibrium_worst(
    structure: ArmStructure,
    rigid: RigidMotion,
    every: int = 1,
    u_static: FloatArray | None = None,
    end_forces: FloatArray | None = None,
) -> tuple[float, int, int]:
    """The residual of :func:`equilibrium_residual` and where it is largest.

    Returns:
        ``(residual, sample, joint_id)``: the sample index (of the structure's samples) and the
        Pinocchio joint of the cut with the largest relative difference.
    """
    if u_static is None and structure.frame.springs:  # one solve for both checks
        k = slice(None, None, every)
        u_static = fem.quasistatic_series(structure.K[k], structure.F[k]).u
    cut, ref = cut_wrenches(structure, rigid, every, u_static, end_forces)
    if structure.planar:
        P = structure.world_to_fe
        ref = np.concatenate([ref[..., :3] @ P.T, ref[..., 3:] @ P.T], axis=-1)[..., [0, 1, 5]]
        cut = np.concatenate([cut[..., :3] @ P.T, cut[..., 3:] @ P.T], axis=-1)[..., [0, 1, 5]]
        groups = [slice(0, 2), slice(2, 3)]
    else:
        groups = [slice(0, 3), slice(3, 6)]
    worst, where = 0.0, (0, 0)
    size = [float(np.max(np.linalg.norm(ref[..., g], axis=-1))) if structure.cuts else 0.0 for g in groups]
    moment, tau = spring_moments(structure, rigid, every, u_static)
    size[1] = max(size[1], float(np.abs(tau).max()) if tau.size else 0.0)
    force_scale, moment_scale = _scales(size[0], size[1], _length(structure))
    for g, scale in zip(groups if structure.cuts else [], (force_scale, moment_scale), strict=False):
        err = np.linalg.norm(cut[..., g] - ref[..., g], axis=-1) / scale  # (N / every, n_links)
        at = np.unravel_index(int(np.argmax(err)), err.shape)
        if float(err[at]) > worst:
            worst, where = float(err[at]), (int(at[0]), int(at[1]))
    joint = structure.cuts[where[1]][0] if structure.cuts else 0
    if moment.size:
        err = np.abs(moment + tau) / moment_scale
        at = np.unravel_index(int(np.argmax(err)), err.shape)
        if float(err[at]) > worst or not structure.cuts:
            worst, where = float(err[at]), (int(at[0]), int(at[1]))
            joint = structure.spring_joints[where[1]]
    return worst, where[0] * every, joint
