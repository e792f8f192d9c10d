"""The rigid motion: the task path, inverse kinematics, RNEA and every link's rigid-body motion.

:func:`sample_path` gives the :class:`TaskPath` (end-frame motion and payload), :func:`solve_ik` the
:class:`JointMotion`, :func:`rigid_motion` the :class:`RigidMotion` (torques, joint wrenches, link
motion) with the free-body check of every body; :func:`arm_pose` the end frame at one configuration
and the arm's reach (``flexpin pose``).
"""

from flexpin.motion.dynamics import RigidMotion, rigid_motion
from flexpin.motion.ik import JointMotion, solve_ik
from flexpin.motion.links import LinkKinematics, link_kinematics
from flexpin.motion.moves import JointTrajectory
from flexpin.motion.path import TaskPath, payload_force, rpy_matrix, sample_path
from flexpin.motion.pose import ArmPose, arm_pose
from flexpin.motion.task import posture_rows, reach

__all__ = [
    "ArmPose",
    "JointMotion",
    "JointTrajectory",
    "LinkKinematics",
    "RigidMotion",
    "TaskPath",
    "arm_pose",
    "link_kinematics",
    "payload_force",
    "posture_rows",
    "reach",
    "rigid_motion",
    "rpy_matrix",
    "sample_path",
    "solve_ik",
]
