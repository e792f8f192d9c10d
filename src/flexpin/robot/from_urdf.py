"""The kinematic arm of a URDF: topology checks, off-chain joints welded, link lengths edited, the model.

The description is read from the study's snapshot of the file (yourdfpy), checked, edited in memory
(a new beam length moves the downstream joint; in mass mode "section" the flexible links' inertials
are removed, their beams are added on the model later) and built by Pinocchio from the edited XML.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flexpin.errors import FrameNotFound, StudyError
from flexpin.robot import urdf as ue
from flexpin.robot.digest import kinematics_digest, model_digest
from flexpin.robot.joints import apply_joint_limits, q_from_angles
from flexpin.robot.model import KinematicArm
from flexpin.robot.segments import ZERO_LENGTH_M, LinkSegment, link_segments
from flexpin.robot.topology import (
    check_flexible_on_chain,
    check_serial,
    check_topology,
    end_frame_id,
    plane_normal,
    resolve_frame,
    select_flexible,
)
from flexpin.study.spec import RobotSpec

__all__ = ["kinematic_arm_from_urdf"]


def kinematic_arm_from_urdf(spec: RobotSpec) -> KinematicArm:
    """Build the :class:`KinematicArm` of a robot spec from its URDF bytes.

    Raises:
        RobotError: Malformed URDF, closed loop, free base, branching or multi-dof joints.
        FrameNotFound: Unknown end frame or link name.
        StudyError: Inconsistent lengths, flexible links or initial configuration.
    """
    if spec.urdf_path is None:
        raise StudyError(
            "robot.urdf is required (path of the URDF, relative to the study file, or "
            "example-robot-data:NAME) unless a pinocchio.Model is given: build_arm(study, model=...)",
            key="robot.urdf",
        )
    where = str(spec.urdf_path)
    urdf = ue.load_urdf(spec.urdf_bytes, spec.urdf_path)
    check_topology(urdf, where)
    check_flexible_on_chain(urdf, spec.end_frame, spec.flexible or ())
    frozen = ue.freeze_off_chain(urdf, spec.end_frame)
    ue.check_chain(urdf, where, spec.end_frame)
    model = ue.build_model(ue.to_xml(urdf), where)
    check_serial(model, where)
    _check_link_names(spec, [li.name for li in urdf.robot.links])
    segments = link_segments(model, end_frame_id(model, spec.end_frame), spec.frames)
    flexible, rigid = select_flexible(spec.flexible, spec.end_frame, segments)
    replaced = set(flexible) if spec.mass_mode == "section" else set()  # their beams replace them
    used = [li.name for li in urdf.robot.links if li.name not in replaced]
    ue.check_inertias(urdf, where, used, spec.mass_mode)
    for name, length in _target_lengths(spec, segments, flexible).items():
        _set_length(urdf, spec, segments[name], length)
    if spec.mass_mode == "section":
        for name in flexible:  # their beams are added on the model when the section is known
            ue.clear_inertial(urdf, name)
    xml = ue.to_xml(urdf)
    model = ue.build_model(xml, where)
    import pinocchio as pin

    model.gravity = pin.Motion(np.asarray(spec.gravity_m_s2, dtype=float), np.zeros(3))
    end_id, note = resolve_frame(model, spec.end_frame)
    notes: tuple[str, ...] = (note,) if note else ()
    notes += apply_joint_limits(model, spec.joint_limits_rad)
    segments = link_segments(model, end_id, spec.frames)
    if spec.initial_q_rad is not None:
        q_from_angles(model, spec.initial_q_rad)  # nv values
    chain = tuple(segments[name] for name in flexible)
    section_mode = spec.mass_mode == "section"
    return KinematicArm(
        model=model,
        urdf_xml=xml,
        urdf_path=spec.urdf_path,
        end_frame=spec.end_frame,
        end_frame_id=end_id,
        joint_names=tuple(model.names[1:]),
        segments=chain,
        mass_mode=spec.mass_mode,
        beam_free_inertias=(
            tuple(model.inertias[s.joint_id].toDynamicParameters() for s in chain) if section_mode else None
        ),
        link_masses_kg=None if section_mode else tuple(_urdf_mass(urdf, s.name) for s in chain),
        plane_normal=plane_normal(model),
        package_dirs=spec.package_dirs,
        frozen_joints=frozen,
        rigid_links=rigid,
        digest=model_digest(model, spec.end_frame, chain, spec.mass_mode),
        kinematics_digest=kinematics_digest(model, spec.end_frame),
        notes=notes,
    )


def _check_link_names(spec: RobotSpec, link_names: list[str]) -> None:
    """Every link the study names (per-link tables, new lengths, flexible links) is in the URDF."""
    named = {"links": spec.link_names, "geometry.link_lengths_m": tuple(spec.link_lengths_m)}
    for key, names in (*named.items(), ("links.flexible", spec.flexible or ())):
        for name in names:
            if name not in link_names:
                raise FrameNotFound(name, link_names, what="link", key=key)


def _target_lengths(
    spec: RobotSpec, segments: dict[str, LinkSegment], flexible: list[str]
) -> dict[str, float]:
    """The new beam length of each link to resize: ``geometry.link_lengths_m`` or ``length_ratio``."""
    if spec.length_ratio is None:
        return dict(spec.link_lengths_m)
    if len(flexible) != 2:
        raise StudyError(
            f"geometry.length_ratio needs exactly two flexible links, got {flexible}",
            key="geometry.length_ratio",
        )
    total = segments[flexible[0]].length_m + segments[flexible[-1]].length_m
    r = spec.length_ratio
    return {flexible[0]: total / (1 + r), flexible[-1]: total * r / (1 + r)}


def _set_length(urdf: Any, spec: RobotSpec, seg: LinkSegment, length_m: float) -> None:
    """Move the downstream joint of ``seg``'s link so that its beam is ``length_m`` long."""
    key = f"geometry.link_lengths_m.{seg.name}"
    if seg.length_m <= ZERO_LENGTH_M:
        raise StudyError(f"{key}: the link has no beam to resize", key=key)
    if seg.name in spec.frames:
        raise StudyError(f"{key} cannot be combined with from_frame/to_frame", key=key)
    R, p = seg.link_in_joint[:3, :3], seg.link_in_joint[:3, 3]
    start, end = R.T @ (seg.start_in_joint_m - p), R.T @ (seg.end_in_joint_m - p)  # in the link frame
    ue.set_beam_length(urdf, seg.name, seg.child_joint, spec.end_frame, start, end, length_m, spec.mass_mode)


def _urdf_mass(urdf: Any, name: str) -> float:
    link = next(li for li in urdf.robot.links if li.name == name)
    return float(link.inertial.mass) if link.inertial is not None else 0.0
