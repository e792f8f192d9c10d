"""The content of an arm's model as digests: what keys the reuse of its stages across sweep points.

Read from the Pinocchio model itself, so an arm built from a URDF and one built from a user's
``pin.Model`` are keyed alike, by what they are. :func:`kinematics_digest` covers what the inverse
kinematics reads (joint types, placements, limits, frames); :func:`model_digest` adds the inertias,
gravity, mass mode and the flexible links' segments.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from flexpin.base.digest import content_digest
from flexpin.robot.segments import LinkSegment

__all__ = ["kinematics_digest", "model_digest"]


def kinematics_digest(model: Any, end_frame: str) -> str:
    """Digest of a model's kinematics: joint types and names, placements, position limits, frames."""
    joints = [model.joints[j].shortname() for j in range(model.njoints)]
    placements = np.array([model.jointPlacements[j].homogeneous for j in range(model.njoints)])
    frames = [(f.name, int(f.parentJoint), int(f.parentFrame), str(f.type)) for f in model.frames]
    frame_placements = np.array([f.placement.homogeneous for f in model.frames])
    limits = np.concatenate([model.lowerPositionLimit, model.upperPositionLimit])
    return content_digest(joints, list(model.names), placements, frames, frame_placements, limits, end_frame)


def model_digest(model: Any, end_frame: str, segments: Sequence[LinkSegment], mass_mode: str) -> str:
    """Digest of the kinematics, inertias and gravity of a model, its mass mode and the segments."""
    inertias = np.array([model.inertias[j].toDynamicParameters() for j in range(model.njoints)])
    parts: list[Any] = [
        kinematics_digest(model, end_frame),
        inertias,
        np.asarray(model.gravity.vector),
        mass_mode,
    ]
    for s in segments:
        parts += [s.name, s.joint_id, s.child_joint_id, s.start_in_joint_m, s.end_in_joint_m, s.link_in_joint]
    return content_digest(*parts)
