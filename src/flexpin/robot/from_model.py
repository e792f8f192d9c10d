"""The kinematic arm of a user's ``pin.Model`` (and visual ``GeometryModel``).

The model is the source of the kinematics and inertias (it is copied, never changed); the study still
gives the flexible description (links, sections, materials, mass mode, end frame, gravity). Joints off
the chain from the root to the end frame are locked at the neutral configuration
(``pin.buildReducedModel``). In mass mode ``"section"`` a flexible link's own share of its joint's body
inertia is taken out, ``Y_free = Y_joint - Y_link`` (the beam is added when the section is known):
``Y_link`` is the joint's inertia minus the links welded to it (Pinocchio keeps a welded link's inertia
on its fixed-joint frame). Length edits (``geometry.*``) need the URDF and are refused.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flexpin.errors import FrameNotFound, RobotError, StudyError
from flexpin.robot.digest import kinematics_digest, model_digest
from flexpin.robot.joints import apply_joint_limits, q_from_angles
from flexpin.robot.model import KinematicArm
from flexpin.robot.segments import link_segments
from flexpin.robot.topology import check_serial, end_frame_id, plane_normal, resolve_frame, select_flexible
from flexpin.study.spec import RobotSpec

__all__ = ["kinematic_arm_from_model", "link_inertia_in_joint"]


def link_inertia_in_joint(model: Any, link: str) -> Any:
    """The spatial inertia (``pin.Inertia``, joint frame) that ``link`` adds to its joint's body."""
    import pinocchio as pin

    fid = next(i for i, f in enumerate(model.frames) if f.name == link and f.type == pin.FrameType.BODY)
    frame = model.frames[fid]
    parent = model.frames[frame.parentFrame]
    if parent.type == pin.FrameType.FIXED_JOINT:
        return parent.placement.act(parent.inertia)
    Y = pin.Inertia(model.inertias[frame.parentJoint])
    for f in model.frames:
        if f.type == pin.FrameType.FIXED_JOINT and f.parentJoint == frame.parentJoint:
            Y = Y - f.placement.act(f.inertia)
    return Y


def _lock_off_chain(model: Any, visual_model: Any, end_frame: str) -> tuple[Any, Any, tuple[str, ...]]:
    import pinocchio as pin

    chain, j = set(), model.frames[end_frame_id(model, end_frame)].parentJoint
    while j > 0:
        chain.add(j)
        j = model.parents[j]
    lock = [j for j in range(1, model.njoints) if j not in chain]
    names = tuple(model.names[j] for j in lock)
    if not lock:
        return pin.Model(model), visual_model, ()
    q = pin.neutral(model)
    if visual_model is None:
        return pin.buildReducedModel(model, lock, q), None, names
    reduced, visual = pin.buildReducedModel(model, visual_model, lock, q)
    return reduced, visual, names


def kinematic_arm_from_model(spec: RobotSpec, model: Any, visual_model: Any = None) -> KinematicArm:
    """Build the :class:`KinematicArm` of a robot spec on a user's Pinocchio model.

    Raises:
        RobotError: Not a ``pin.Model``, branching or multi-dof joints.
        FrameNotFound: Unknown end frame or link name.
        StudyError: Length edits, inconsistent flexible links or initial configuration.
    """
    import pinocchio as pin

    if not isinstance(model, pin.Model):
        raise RobotError(f"build_arm: model must be a pinocchio.Model, got {type(model).__name__}")
    if spec.link_lengths_m or spec.length_ratio is not None:
        raise StudyError(
            "geometry.link_lengths_m / length_ratio edit the URDF; they cannot apply to a given pin.Model",
            key="geometry",
        )
    where = f"pin.Model {model.name!r}"
    model, visual_model, frozen = _lock_off_chain(model, visual_model, spec.end_frame)
    check_serial(model, where)
    links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
    for name in list(spec.link_names) + list(spec.flexible or ()):
        if name not in links:
            raise FrameNotFound(name, links, what="link")
    if spec.initial_q_rad is not None:
        q_from_angles(model, spec.initial_q_rad)  # nv values
    end_id, note = resolve_frame(model, spec.end_frame)
    notes: tuple[str, ...] = (note,) if note else ()
    notes += apply_joint_limits(model, spec.joint_limits_rad)
    segments = link_segments(model, end_id, spec.frames)
    flexible, rigid = select_flexible(spec.flexible, spec.end_frame, segments)
    chain = tuple(segments[name] for name in flexible)
    own = [link_inertia_in_joint(model, s.name) for s in chain]
    beam_free = None
    if spec.mass_mode == "section":  # the link's own inertia leaves; its beam's comes with the section
        beam_free = []
        for s, Y_link in zip(chain, own, strict=True):
            beam_free.append((model.inertias[s.joint_id] - Y_link).toDynamicParameters())
            model.inertias[s.joint_id] = pin.Inertia.FromDynamicParameters(beam_free[-1])
    model.gravity = pin.Motion(np.asarray(spec.gravity_m_s2, dtype=float), np.zeros(3))
    return KinematicArm(
        model=model,
        urdf_xml="",
        urdf_path=spec.urdf_path,
        end_frame=spec.end_frame,
        end_frame_id=end_id,
        joint_names=tuple(model.names[1:]),
        segments=chain,
        mass_mode=spec.mass_mode,
        beam_free_inertias=None if beam_free is None else tuple(beam_free),
        link_masses_kg=None if beam_free is not None else tuple(float(Y.mass) for Y in own),
        plane_normal=plane_normal(model),
        package_dirs=spec.package_dirs,
        frozen_joints=frozen,
        rigid_links=rigid,
        visual_model=visual_model,
        digest=model_digest(model, spec.end_frame, chain, spec.mass_mode),
        kinematics_digest=kinematics_digest(model, spec.end_frame),
        notes=notes,
    )
