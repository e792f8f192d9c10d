"""The end frame at one configuration, and the arm's reach: what a user needs to place a path.

``position_m`` and ``rotation`` are the end frame's placement in the world, ``oMf = FK(q)``;
``rpy_rad`` its roll, pitch, yaw (``R = Rz(yaw) Ry(pitch) Rx(roll)``, Pinocchio's ``matrixToRpy``, the
convention of ``trajectory.orientation_rpy_rad``). The reach is that of the IK's check
(:func:`flexpin.motion.task.reach`): the distance from the first joint's origin that the end frame
cannot pass, the sum of the segment lengths between consecutive joint origins and the end frame (in the
plane of a planar arm, with its inner reach). A planar arm's paths must lie in the plane through the
end frame normal to the joint axes; the pose gives that plane.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.base.arrays import readonly
from flexpin.motion.limits import LIMIT_TOLERANCE_RAD, limited_joints
from flexpin.motion.task import reach
from flexpin.robot.joints import angles_from_q, q_from_angles
from flexpin.robot.model import ArmModel

__all__ = ["ArmPose", "arm_pose"]


@dataclass(frozen=True)
class ArmPose:
    """The end frame at one configuration and the arm's reach.

    Attributes:
        end_frame: The frame's name.
        joint_names: The moving joints, root to tip.
        angles_rad: (nv,) one angle (or length) per joint [rad or m].
        position_m: (3,) the end frame's origin in the world [m].
        rotation: (3, 3) its orientation in the world (columns: its axes).
        rpy_rad: (3,) roll, pitch, yaw of ``rotation`` [rad].
        base_m: (3,) the first joint's origin [m].
        reach_m: The outer reach from ``base_m`` [m].
        inner_reach_m: A planar arm's inner reach [m] (0 for a spatial arm).
        distance_m: The end frame's distance from ``base_m`` (in the plane of a planar arm) [m].
        plane_normal: (3,) a planar arm's joint axis, else ``None``.
        beyond_limits: One line per joint outside its position limits at this configuration.
    """

    end_frame: str
    joint_names: tuple[str, ...]
    angles_rad: NDArray[np.float64]
    position_m: NDArray[np.float64]
    rotation: NDArray[np.float64]
    rpy_rad: NDArray[np.float64]
    base_m: NDArray[np.float64]
    reach_m: float
    inner_reach_m: float
    distance_m: float
    plane_normal: NDArray[np.float64] | None
    beyond_limits: tuple[str, ...]

    def __post_init__(self) -> None:
        for name, shape in (
            ("angles_rad", (None,)),
            ("position_m", (3,)),
            ("rotation", (3, 3)),
            ("rpy_rad", (3,)),
            ("base_m", (3,)),
        ):
            object.__setattr__(self, name, readonly(getattr(self, name), shape, f"ArmPose.{name}"))
        if self.plane_normal is not None:
            object.__setattr__(
                self, "plane_normal", readonly(self.plane_normal, (3,), "ArmPose.plane_normal")
            )

    def __repr__(self) -> str:
        return (
            f"ArmPose({self.end_frame!r}, position_m={np.round(self.position_m, 6).tolist()}, "
            f"reach_m={self.reach_m:.6g})"
        )

    def as_dict(self) -> dict[str, Any]:
        """The pose as plain data (lists and floats), e.g. for a JSON file."""
        return {
            "schema": "flexpin.pose/1",
            "end_frame": self.end_frame,
            "joint_names": list(self.joint_names),
            "q_rad": self.angles_rad.tolist(),
            "position_m": self.position_m.tolist(),
            "rotation": self.rotation.tolist(),
            "rpy_rad": self.rpy_rad.tolist(),
            "base_m": self.base_m.tolist(),
            "reach_m": self.reach_m,
            "inner_reach_m": self.inner_reach_m,
            "distance_m": self.distance_m,
            "plane_normal": None if self.plane_normal is None else self.plane_normal.tolist(),
            "beyond_limits": list(self.beyond_limits),
        }


def arm_pose(arm: ArmModel, angles: Any = None) -> ArmPose:
    """The end frame's placement at ``angles`` and the arm's reach.

    Args:
        arm: The arm.
        angles: One angle per moving joint (nv values, as ``robot.initial_q_rad``); ``None`` = the
            neutral configuration.

    Raises:
        StudyError: ``angles`` does not hold one value per joint.
    """
    import pinocchio as pin

    model = arm.model
    q = pin.neutral(model) if angles is None else q_from_angles(model, angles)
    data = model.createData()
    base, outer, inner = reach(arm, q, data)  # leaves data at q
    oMf = data.oMf[arm.end_frame_id]
    position, rotation = np.array(oMf.translation), np.array(oMf.rotation)
    rel = position - base
    if arm.plane_normal is not None:
        n = np.asarray(arm.plane_normal)
        rel = rel - (rel @ n) * n
    beyond = []
    for j, i, lo, hi in limited_joints(model):
        if not (lo - LIMIT_TOLERANCE_RAD <= q[i] <= hi + LIMIT_TOLERANCE_RAD):
            beyond.append(
                f"joint {model.names[j]!r} at {q[i]:.6g} is outside its limits [{lo:.6g}, {hi:.6g}] "
                "(robot.joint_limits_rad replaces them)"
            )
    return ArmPose(
        end_frame=arm.end_frame,
        joint_names=tuple(arm.joint_names),
        angles_rad=angles_from_q(model, q),
        position_m=position,
        rotation=rotation,
        rpy_rad=np.array(pin.rpy.matrixToRpy(rotation)),
        base_m=np.array(base),
        reach_m=outer,
        inner_reach_m=inner,
        distance_m=float(np.linalg.norm(rel)),
        plane_normal=None if arm.plane_normal is None else np.array(arm.plane_normal),
        beyond_limits=tuple(beyond),
    )
