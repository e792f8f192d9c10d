"""Rigid dynamics: RNEA with the payload, joint wrenches and each link's rigid motion.

``tau = M(q) a + b(q, v) - sum_i J_i^T f_ext,i`` (``pin.rnea``), with the payload ``(F, M)`` acting at the
end frame, transported to the end frame's parent joint: ``f = R^T F``, ``m = R^T (M + (p - o) x F)``.
A payload body is part of that joint's inertia in ``arm.model`` (:func:`flexpin.robot.section_arm`),
so its weight and inertia enter ``tau`` and ``data.f`` through RNEA itself.
Every body's loads are checked against its rate of momentum (:mod:`flexpin.motion.freebody`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from flexpin.base.arrays import cross, readonly, repeats_last_from
from flexpin.motion.freebody import free_body_residual
from flexpin.motion.ik import JointMotion
from flexpin.motion.links import LinkKinematics, link_kinematics
from flexpin.motion.path import TaskPath
from flexpin.robot.model import ArmModel

__all__ = ["RigidMotion", "rigid_motion"]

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
            want = (n,) + tuple(dims[d] if isinstance(d, str) else d for d in _SHAPES.get(name, ()))
            object.__setattr__(self, name, readonly(getattr(self, name), want, f"RigidMotion.{name}"))

    def take(self, index: slice | NDArray[np.int64]) -> RigidMotion:
        """The same motion at a subset of its samples (e.g. ``slice(0, 1)``: the first one)."""
        return replace(self, **{name: getattr(self, name)[index] for name in ("time_s", *_SHAPES)})

    def still_from(self) -> int:
        """The first sample of the final rest: from it on every sample is the last one (its time aside)."""
        return repeats_last_from(*(getattr(self, name) for name in _SHAPES))

    def __repr__(self) -> str:
        return (
            f"RigidMotion(samples={self.time_s.size}, joints={self.wrench_in_joint.shape[1] - 1}, "
            f"equilibrium_residual={self.equilibrium_residual:.2g})"
        )


def _payload_in_joint(kin: LinkKinematics, path: TaskPath, joint: int) -> NDArray[np.float64]:
    """(N, 6) the payload at the end frame as a wrench in the local frame of ``joint`` (the end's parent)."""
    R, lever = kin.rotation_joint_to_world[:, joint], kin.end_position_m - kin.position_joint_m[:, joint]
    F, M = path.payload_force_n, path.payload_moment_nm
    return np.concatenate(
        [np.einsum("nji,nj->ni", R, F), np.einsum("nji,nj->ni", R, M + cross(lever, F))], axis=1
    )


def _rnea(
    arm: ArmModel, joints: JointMotion, joint_end: int, payload_local: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Torques (N, nv) and joint wrenches ``data.f`` (N, nj, 6) (joint frames) by ``pin.rnea`` per sample."""
    import pinocchio as pin

    model = arm.model
    data = model.createData()
    n, nj = joints.q.shape[0], model.njoints
    tau, f_local = np.zeros((n, model.nv)), np.zeros((n, nj, 6))
    fext = [pin.Force.Zero() for _ in range(nj)]
    for k in range(n):
        fext[joint_end].vector = payload_local[k]
        tau[k] = pin.rnea(model, data, joints.q[k], joints.v[k], joints.a[k], fext)
        for i in range(1, nj):
            f_local[k, i] = data.f[i].vector
    return tau, f_local


def rigid_motion(
    arm: ArmModel, path: TaskPath, joints: JointMotion, kinematics: LinkKinematics | None = None
) -> RigidMotion:
    """Torques, joint wrenches and link motion along the path, with the free-body check.

    Args:
        arm: The arm (gravity in ``arm.model.gravity``).
        path: The task path (payload at the end frame).
        joints: The joint motion from :func:`flexpin.motion.ik.solve_ik`.
        kinematics: :func:`link_kinematics` of this arm's kinematic model and ``joints``, when known.

    Returns:
        The rigid motion; ``equilibrium_residual`` is the largest relative imbalance of any body
        (forces over the largest joint force, moments over the largest joint moment).
    """
    kin = link_kinematics(arm, joints) if kinematics is None else kinematics
    joint_end = arm.model.frames[arm.end_frame_id].parentJoint
    tau, f_local = _rnea(arm, joints, joint_end, _payload_in_joint(kin, path, joint_end))
    return RigidMotion(
        path.time_s,
        joints.q,
        joints.v,
        joints.a,
        tau,
        wrench_in_joint=f_local,
        rotation_joint_to_world=kin.rotation_joint_to_world,
        position_joint_m=kin.position_joint_m,
        omega_world=kin.omega_world,
        alpha_world=kin.alpha_world,
        velocity_origin_world=kin.velocity_origin_world,
        acceleration_origin_world=kin.acceleration_origin_world,
        end_position_m=kin.end_position_m,
        payload_force_n=path.payload_force_n,
        payload_moment_nm=path.payload_moment_nm,
        equilibrium_residual=free_body_residual(arm, kin, path, f_local, joint_end),
    )
