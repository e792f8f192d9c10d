"""The rigid motion of every joint frame along a joint motion: what RNEA's forward pass computes.

Placements, velocities and classical accelerations in world axes. Pinocchio's ``data.a`` is a spatial
acceleration: the classical acceleration of a joint origin is ``a.linear + omega x v.linear``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexpin.base.arrays import cross, readonly
from flexpin.motion.ik import JointMotion
from flexpin.robot.model import ArmModel

__all__ = ["LinkKinematics", "link_kinematics"]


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
        for name, value in vars(self).items():
            object.__setattr__(self, name, readonly(value, name=f"LinkKinematics.{name}"))


def link_kinematics(arm: ArmModel, joints: JointMotion) -> LinkKinematics:
    """Forward kinematics (placements, velocities, accelerations) of every joint along the motion."""
    import pinocchio as pin

    model, data = arm.model, arm.model.createData()
    n, nj = joints.q.shape[0], model.njoints
    placements = np.zeros((n, nj, 4, 4))
    local = np.zeros((n, nj, 2, 6))  # v, a: spatial, local frame
    end = np.zeros((n, 3))
    for k in range(n):  # Pinocchio per sample; everything else on the stack
        pin.forwardKinematics(model, data, joints.q[k], joints.v[k], joints.a[k])
        for i in range(1, nj):
            placements[k, i] = data.oMi[i].homogeneous
            local[k, i, 0] = data.v[i].vector
            local[k, i, 1] = data.a[i].vector
        end[k] = pin.updateFramePlacement(model, data, arm.end_frame_id).translation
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
