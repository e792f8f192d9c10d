"""Build the arm of a study: the kinematic arm (from the URDF or a user's ``pin.Model``), then its beams."""

from __future__ import annotations

from typing import Any

from flexpin.errors import UsageError
from flexpin.robot.beams import beam_specs, section_arm
from flexpin.robot.from_model import kinematic_arm_from_model
from flexpin.robot.from_urdf import kinematic_arm_from_urdf
from flexpin.robot.model import ArmModel, KinematicArm
from flexpin.study.spec import Study

__all__ = ["build_arm", "kinematic_arm"]


def kinematic_arm(study: Study, model: Any = None, visual_model: Any = None) -> KinematicArm:
    """The arm of a study before its beams get a section (see :func:`build_arm`)."""
    if not isinstance(study, Study):
        raise UsageError(f"build_arm: study must be a flexpin Study (load_study), got {type(study).__name__}")
    if model is not None:
        import pinocchio as pin

        if not isinstance(model, pin.Model):
            raise UsageError(
                f"build_arm: model must be a pinocchio.Model or None, got {type(model).__name__}"
            )
        if visual_model is not None and not isinstance(visual_model, pin.GeometryModel):
            raise UsageError(
                f"build_arm: visual_model must be a pinocchio.GeometryModel or None, got "
                f"{type(visual_model).__name__}"
            )
        return kinematic_arm_from_model(study.robot, model, visual_model)
    return kinematic_arm_from_urdf(study.robot)


def build_arm(study: Study, model: Any = None, visual_model: Any = None) -> ArmModel:
    """Build the arm of a study: load the URDF, apply length edits and the mass mode, find the beams.

    With ``model`` (a ``pin.Model``, e.g. from ``pin.buildModelsFromUrdf`` or a ``RobotWrapper``'s
    ``.model``) the arm uses that model's kinematics and inertias instead of reading ``robot.urdf``
    (copied; joints off the chain to the end frame are locked at neutral; ``geometry`` edits refused).
    The study's payload body (``[payload] mass_kg``) joins the end frame's body.

    Args:
        study: The validated study.
        model: Optional Pinocchio model to use instead of the study's URDF.
        visual_model: Optional visual ``pin.GeometryModel`` of ``model`` (kept for the animation).

    Returns:
        The arm model.

    Raises:
        RobotError: Malformed URDF, branching or multi-dof joints.
        FrameNotFound: Unknown end frame, link or joint name.
        StudyError: Inconsistent lengths or initial configuration.
        UsageError: An argument of the wrong type.
    """
    kinematic = kinematic_arm(study, model, visual_model)
    return section_arm(kinematic, beam_specs(study, [s.name for s in kinematic.segments]), study.payload)
