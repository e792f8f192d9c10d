"""The free-body check of the rigid dynamics: every body's loads against its rate of momentum.

Free body of the body of joint i (world frame, about its origin ``o_i``):
``f_i + f_ext,i - sum_c X_c f_c = h_i``, with ``f_i`` the wrench its parent applies (RNEA's ``data.f``),
``f_ext,i`` the payload (on the end frame's body), the children's wrenches transported to ``o_i``, and
``h_i`` the rate of momentum minus gravity of the beam (``mu`` along the segment,
``a(r) = a_O - g + alpha x r + omega x (omega x r)``), its torsional inertia and the remainder inertia
(plus the payload body on the end frame's link), or the whole Pinocchio body inertia of a link without
beam (the payload body included).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexpin.base.arrays import cross
from flexpin.motion.links import LinkKinematics
from flexpin.motion.path import TaskPath
from flexpin.motion.rigidbody import dalembert_wrench, rotate_inertia
from flexpin.robot.model import ArmModel, LinkBeam

__all__ = ["body_load_world", "free_body_residual"]


def body_load_world(
    beam: LinkBeam | None,
    Y_body: NDArray[np.float64],
    R: NDArray[np.float64],
    v_origin: NDArray[np.float64],
    omega: NDArray[np.float64],
    a_origin: NDArray[np.float64],
    alpha: NDArray[np.float64],
    g_world: NDArray[np.float64],
    extra: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """Rate of momentum minus gravity of the body of one joint, world frame, about the joint origin.

    Vectorised over samples: every argument but ``beam``, ``Y_body`` and ``g_world`` has a leading
    sample axis N (world-frame velocities and classical accelerations of the joint origin).

    Args:
        beam: The link's beam, or ``None`` (then the whole body inertia ``Y_body`` is rigid).
        Y_body: (6, 6) Pinocchio spatial inertia of the body (joint frame).
        R: (N, 3, 3) joint-to-world rotations.
        v_origin: (N, 3) velocity of the joint origin [m/s].
        omega: (N, 3) angular velocity [rad/s].
        a_origin: (N, 3) classical acceleration of the joint origin [m/s^2].
        alpha: (N, 3) angular acceleration [rad/s^2].
        g_world: Gravity [m/s^2].
        extra: (6, 6) a rigid body on a beam link besides its remainder (the payload body), joint
            frame; part of ``Y_body`` already when ``beam`` is ``None``.

    Returns:
        (N, 6) wrench (force, moment about the joint origin).
    """
    a0 = a_origin - g_world
    rigid_part = Y_body if beam is None else np.asarray(beam.remainder_inertia_in_joint)
    if beam is not None and extra is not None:
        rigid_part = rigid_part + extra
    if beam is not None and not np.any(rigid_part):  # the beam carries all of the body's inertia
        out = np.zeros((R.shape[0], 6))
    else:
        Y = rotate_inertia(np.broadcast_to(rigid_part, (R.shape[0], 6, 6)), R)
        out = -dalembert_wrench(Y, v_origin, omega, a0, alpha)
    if beam is None:
        return out
    L, mu = beam.length_m, beam.mass_per_length_kg_m
    Rb = R @ beam.rotation_beam_in_joint
    e = Rb[:, :, 0]
    r_m = R @ (np.asarray(beam.start_in_joint_m) + L / 2 * beam.rotation_beam_in_joint[:, 0])

    a_m = a0 + cross(alpha, r_m) + cross(omega, cross(omega, r_m))  # the beam's middle
    sec = beam.section
    it = mu / sec.area_m2 * (sec.iy_m4 + sec.iz_m4) * L  # torsional inertia about the beam axis
    w_e = np.einsum("ni,ni->n", omega, e)[:, None]
    a_e = np.einsum("ni,ni->n", alpha, e)[:, None]
    out[:, :3] += mu * L * a_m
    # e x acc(e) = alpha - (alpha . e) e + (omega . e) e x omega for the unit axis e
    e_x_omega = cross(e, omega)
    out[:, 3:] += (
        mu * L * cross(r_m, a_m)
        + mu * L**3 / 12 * (alpha - a_e * e + w_e * e_x_omega)
        + it * (a_e * e - w_e * e_x_omega)
    )
    return out


def free_body_residual(
    arm: ArmModel, kin: LinkKinematics, path: TaskPath, f_local: NDArray[np.float64], joint_end: int
) -> float:
    """The largest relative imbalance of any body's free-body diagram over the samples.

    Forces are scaled by the largest joint force (or payload force), moments by the largest joint
    moment (or payload moment).

    Args:
        arm: The arm.
        kin: Its link kinematics along the motion.
        path: The task path (payload at the end frame).
        f_local: (N, nj, 6) RNEA's joint wrenches ``data.f``, joint frames.
        joint_end: The end frame's parent joint.
    """
    model = arm.model
    n, nj = f_local.shape[:2]
    beams = {b.joint_id: b for b in arm.beams}
    g = np.asarray(arm.gravity_m_s2)
    R_all, o_all, end = kin.rotation_joint_to_world, kin.position_joint_m, kin.end_position_m
    f_world, m_world = np.moveaxis(R_all @ np.swapaxes(f_local.reshape(n, nj, 2, 3), -1, -2), -1, 0)
    Fp, Mp = path.payload_force_n, path.payload_moment_nm
    sums = np.zeros((n, nj, 6))
    for i in range(1, nj):
        bal = np.concatenate([f_world[:, i], m_world[:, i]], axis=1)
        if i == joint_end:
            bal += np.concatenate([Fp, Mp + cross(end - o_all[:, i], Fp)], axis=1)
        for c in range(i + 1, nj):
            if model.parents[c] == i:
                lever = o_all[:, c] - o_all[:, i]
                bal -= np.concatenate([f_world[:, c], m_world[:, c] + cross(lever, f_world[:, c])], axis=1)
        bal -= body_load_world(
            beams.get(i),
            model.inertias[i].matrix(),
            R_all[:, i],
            kin.velocity_origin_world[:, i],
            kin.omega_world[:, i],
            kin.acceleration_origin_world[:, i],
            kin.alpha_world[:, i],
            g,
            arm.payload_inertia_in_joint if i == joint_end else None,
        )
        sums[:, i] = bal
    # each scale at least the other over (times) the arm's size: a joint that carries a force but (almost)
    # no moment (a link spinning at a constant rate) is not measured against a round-off moment
    size = max(float(np.ptp(np.vstack([o_all[0], end[:1]]), axis=0).max()), 1e-3)
    forces = max(float(np.abs(f_local[..., :3]).max()), float(np.abs(Fp).max()))
    moments = max(float(np.abs(f_local[..., 3:]).max()), float(np.abs(Mp).max()))
    f_scale = max(forces, moments / size, 1e-300)
    m_scale = max(moments, forces * size, 1e-300)
    return float(
        max(
            np.linalg.norm(sums[..., :3], axis=-1).max() / f_scale,
            np.linalg.norm(sums[..., 3:], axis=-1).max() / m_scale,
        )
    )
