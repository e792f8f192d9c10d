"""Rigid dynamics: RNEA with the payload, joint wrenches, each link's rigid motion, free-body check.

``tau = M(q) a + b(q, v) - sum_i J_i^T f_ext,i`` (``pin.rnea``), with the payload ``(F, M)`` acting at the
end frame, transported to the end frame's parent joint: ``f = R^T F``, ``m = R^T (M + (p - o) x F)``.
Free body of the body of joint i (world frame, about its origin ``o_i``):
``f_i + f_ext,i - sum_c X_c f_c = h_i``, with ``h_i`` the rate of momentum minus gravity of the beam
(``mu`` along the segment, ``a(r) = a_O - g + alpha x r + omega x (omega x r)``), its torsional
inertia and the remainder inertia (or the whole Pinocchio body inertia of a link without beam).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexpin._arrays import cross
from flexpin.kinematics import JointMotion
from flexpin.rigidfield import dalembert_wrench, rotate_inertia
from flexpin.robot import ArmModel, LinkBeam
from flexpin.trajectory import TaskPath

__all__ = ["LinkKinematics", "RigidMotion", "link_kinematics", "rigid_motion", "body_load_world"]

_SHAPES = {
    "q": ("nq",),
    "v": ("nv",),
    "a": ("nv",),
    "tau": ("nv",),
    "wrench_in_joint": ("nj", 6),
    "rotation_joint_to_world": ("nj", 3, 3),
    "position_joint_m": ("nj", 3),
    "omega_world": ("nj", 3),
    "alpha_world": ("nj", 3),
    "velocity_origin_world": ("nj", 3),
    "acceleration_origin_world": ("nj", 3),
    "end_position_m": (3,),
    "payload_force_n": (3,),
    "payload_moment_nm": (3,),
}


@dataclass(frozen=True)
class RigidMotion:
    """Rigid motion and loads at N samples (see docs/internals.md for every field)."""

    time_s: NDArray[np.float64]
    q: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    tau: NDArray[np.float64]
    wrench_in_joint: NDArray[np.float64]
    rotation_joint_to_world: NDArray[np.float64]
    position_joint_m: NDArray[np.float64]
    omega_world: NDArray[np.float64]
    alpha_world: NDArray[np.float64]
    velocity_origin_world: NDArray[np.float64]
    acceleration_origin_world: NDArray[np.float64]
    end_position_m: NDArray[np.float64]
    payload_force_n: NDArray[np.float64]
    payload_moment_nm: NDArray[np.float64]
    equilibrium_residual: float

    def __post_init__(self) -> None:
        n = np.shape(self.time_s)[0]
        dims = {"nq": np.shape(self.q)[1], "nv": np.shape(self.v)[1], "nj": np.shape(self.wrench_in_joint)[1]}
        for name in ("time_s", *_SHAPES):
            arr = np.array(getattr(self, name), dtype=float)
            want = (n,) + tuple(dims[d] if isinstance(d, str) else d for d in _SHAPES.get(name, ()))
            if arr.shape != want:
                raise ValueError(f"RigidMotion.{name}: expected shape {want}, got {arr.shape}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __repr__(self) -> str:
        return (
            f"RigidMotion(samples={self.time_s.size}, joints={self.wrench_in_joint.shape[1] - 1}, "
            f"equilibrium_residual={self.equilibrium_residual:.2g})"
        )


@dataclass(frozen=True)
class LinkKinematics:
    """Motion of every joint frame at N samples, world axes (what RNEA's forward pass computes).

    It depends on the kinematic model and the joint motion only, not on the inertias: a sweep over
    sections reuses it (read-only arrays, index 0 the universe).
    """

    rotation_joint_to_world: NDArray[np.float64]  # (N, nj, 3, 3)
    position_joint_m: NDArray[np.float64]  # (N, nj, 3)
    end_position_m: NDArray[np.float64]  # (N, 3)
    velocity_origin_world: NDArray[np.float64]  # (N, nj, 3)
    omega_world: NDArray[np.float64]  # (N, nj, 3)
    acceleration_origin_world: NDArray[np.float64]  # (N, nj, 3), classical
    alpha_world: NDArray[np.float64]  # (N, nj, 3)

    def __post_init__(self) -> None:
        for value in vars(self).values():
            value.setflags(write=False)


def link_kinematics(arm: ArmModel, joints: JointMotion) -> LinkKinematics:
    """Forward kinematics (placements, velocities, accelerations) of every joint along the motion."""
    import pinocchio as pin

    model, data = arm.model, arm.model.createData()
    n, nj = joints.q.shape[0], model.njoints
    bodies = range(1, nj)
    placements = np.zeros((n, nj, 4, 4))
    local = np.zeros((n, nj, 2, 6))  # v, a: spatial, local frame
    end = np.zeros((n, 3))
    oMi, v_local, a_local = data.oMi, data.v, data.a  # views of data's vectors: FK updates them
    kinematics, frame, fid = pin.forwardKinematics, pin.updateFramePlacement, arm.end_frame_id
    for k in range(n):  # Pinocchio per sample; everything else on the stack
        kinematics(model, data, joints.q[k], joints.v[k], joints.a[k])
        placement, motion = placements[k], local[k]
        for i in bodies:  # entry by entry: a list of arrays would be converted first
            placement[i] = oMi[i].homogeneous
            motion[i, 0] = v_local[i].vector
            motion[i, 1] = a_local[i].vector
        end[k] = frame(model, data, fid).translation
    R = np.ascontiguousarray(placements[..., :3, :3])
    # the four local 3-vectors of every body (v, omega, a, alpha) to world axes at once
    world = R @ np.swapaxes(local.reshape(n, nj, 4, 3), -1, -2)
    v_lin, v_ang, a_lin, a_ang = np.moveaxis(world, -1, 0)
    return LinkKinematics(
        rotation_joint_to_world=R,
        position_joint_m=np.ascontiguousarray(placements[..., :3, 3]),
        end_position_m=end,
        velocity_origin_world=v_lin,
        omega_world=v_ang,
        acceleration_origin_world=a_lin + cross(v_ang, v_lin),
        alpha_world=a_ang,
    )


def body_load_world(
    beam: LinkBeam | None,
    Y_body: NDArray[np.float64],
    R: NDArray[np.float64],
    v_origin: NDArray[np.float64],
    omega: NDArray[np.float64],
    a_origin: NDArray[np.float64],
    alpha: NDArray[np.float64],
    g_world: NDArray[np.float64],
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

    Returns:
        (N, 6) wrench (force, moment about the joint origin).
    """
    a0 = a_origin - g_world
    rigid_part = Y_body if beam is None else np.asarray(beam.remainder_inertia_in_joint)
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


def rigid_motion(
    arm: ArmModel, path: TaskPath, joints: JointMotion, kinematics: LinkKinematics | None = None
) -> RigidMotion:
    """Torques, joint wrenches and link motion along the path, with the free-body check.

    Args:
        arm: The arm (gravity in ``arm.model.gravity``).
        path: The task path (payload at the end frame).
        joints: The joint motion from :func:`flexpin.kinematics.solve_ik`.
        kinematics: :func:`link_kinematics` of this arm's kinematic model and ``joints``, when known.

    Returns:
        The rigid motion; ``equilibrium_residual`` is the largest relative imbalance of any body
        (forces over the largest joint force, moments over the largest joint moment).
    """
    import pinocchio as pin

    kin = link_kinematics(arm, joints) if kinematics is None else kinematics
    model, data = arm.model, arm.model.createData()
    n, nj = path.time_s.size, model.njoints
    jend = model.frames[arm.end_frame_id].parentJoint
    beams = {b.joint_id: b for b in arm.beams}
    tau = np.zeros((n, model.nv))
    sums = np.zeros((n, nj, 6))
    f_local = np.zeros((n, nj, 6))
    fext = [pin.Force.Zero() for _ in range(nj)]
    g = np.asarray(arm.gravity_m_s2)
    Q, V, A = joints.q, joints.v, joints.a
    bodies = range(1, nj)
    R_all, o_all, end = kin.rotation_joint_to_world, kin.position_joint_m, kin.end_position_m
    # the payload at the end frame, as a wrench in the local frame of the end frame's parent joint
    Rj, lever = R_all[:, jend], end - o_all[:, jend]
    Fp, Mp = path.payload_force_n, path.payload_moment_nm
    payload_local = np.concatenate(
        [np.einsum("nji,nj->ni", Rj, Fp), np.einsum("nji,nj->ni", Rj, Mp + cross(lever, Fp))], axis=1
    )
    payload, f_data, rnea = fext[jend], data.f, pin.rnea
    for k in range(n):
        payload.vector = payload_local[k]  # the Force in fext, set in place
        tau[k] = rnea(model, data, Q[k], V[k], A[k], fext)
        wrenches = f_local[k]
        for i in bodies:
            wrenches[i] = f_data[i].vector
    f_world, m_world = np.moveaxis(R_all @ np.swapaxes(f_local.reshape(n, nj, 2, 3), -1, -2), -1, 0)
    v_lin, v_ang, a_ang = kin.velocity_origin_world, kin.omega_world, kin.alpha_world
    a_origin = kin.acceleration_origin_world
    # free-body check of every body: what its parent and children apply, the payload, its inertia
    for i in range(1, nj):
        bal = np.concatenate([f_world[:, i], m_world[:, i]], axis=1)
        if i == jend:
            lever = end - o_all[:, i]
            bal += np.concatenate([Fp, Mp + cross(lever, Fp)], axis=1)
        for c in range(i + 1, nj):
            if model.parents[c] == i:
                lever = o_all[:, c] - o_all[:, i]
                bal -= np.concatenate([f_world[:, c], m_world[:, c] + cross(lever, f_world[:, c])], axis=1)
        bal -= body_load_world(
            beams.get(i),
            model.inertias[i].matrix(),
            R_all[:, i],
            v_lin[:, i],
            v_ang[:, i],
            a_origin[:, i],
            a_ang[:, i],
            g,
        )
        sums[:, i] = bal
    f_all = f_local
    f_scale = max(np.abs(f_all[..., :3]).max(), np.abs(path.payload_force_n).max(), 1e-300)
    m_scale = max(np.abs(f_all[..., 3:]).max(), np.abs(path.payload_moment_nm).max(), 1e-300)
    residual = float(
        max(
            np.linalg.norm(sums[..., :3], axis=-1).max() / f_scale,
            np.linalg.norm(sums[..., 3:], axis=-1).max() / m_scale,
        )
    )
    return RigidMotion(
        path.time_s,
        joints.q,
        joints.v,
        joints.a,
        tau,
        wrench_in_joint=f_local,
        rotation_joint_to_world=R_all,
        position_joint_m=o_all,
        omega_world=v_ang,
        alpha_world=a_ang,
        velocity_origin_world=v_lin,
        acceleration_origin_world=a_origin,
        end_position_m=end,
        payload_force_n=path.payload_force_n,
        payload_moment_nm=path.payload_moment_nm,
        equilibrium_residual=residual,
    )
