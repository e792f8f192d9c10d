"""The robot: a serial Pinocchio arm from a URDF or a ``pin.Model``, with the beam of each flexible link.

:func:`build_arm` gives the :class:`ArmModel`; it is made in two steps, the :class:`KinematicArm`
(:func:`kinematic_arm`: checks, URDF edits, segments) and its beams (:func:`section_arm`, which adds
the payload body, :func:`payload_body_inertia`, to the end frame's joint).
:func:`q_from_angles` / :func:`angles_from_q` convert between one angle per joint (the study's and the
result's form) and Pinocchio's configuration (cos, sin of a continuous joint).
"""

from flexpin.robot.arm import build_arm, kinematic_arm
from flexpin.robot.beams import BeamSpec, beam_specs, payload_body_inertia, section_arm
from flexpin.robot.joints import angles_from_q, q_from_angles
from flexpin.robot.model import ArmModel, KinematicArm, LinkBeam, beam_inertia

__all__ = [
    "ArmModel",
    "BeamSpec",
    "KinematicArm",
    "LinkBeam",
    "angles_from_q",
    "beam_inertia",
    "beam_specs",
    "build_arm",
    "kinematic_arm",
    "payload_body_inertia",
    "q_from_angles",
    "section_arm",
]
