"""An :class:`~flexpin.robot.ArmModel` from a user's ``pin.Model`` (and visual ``GeometryModel``).

The model is the source of the kinematics and inertias (it is copied, never changed); the study still
gives the flexible description (links, sections, materials, mass mode, end frame, gravity). Joints off
the chain from the root to the end frame are locked at the neutral configuration
(``pin.buildReducedModel``). Mass mode ``"section"`` replaces a flexible link's share of its joint's body
inertia, ``Y_joint' = Y_joint - Y_link + Y_beam``: ``Y_link`` is the joint's inertia minus the links
welded to it (Pinocchio keeps a welded link's inertia on its fixed-joint frame). Length edits
(``geometry.*``) need the URDF and are refused.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flexpin._arm_build import (
    _beam_frame,
    _check_serial,
    _end_frame_id,
    add_beam_inertia,
    arm_model,
    make_beams,
    props,
    select_flexible,
)
from flexpin.errors import FrameNotFound, RobotError, StudyError
from flexpin.robot import ArmModel, link_segments
from flexpin.study import Study

__all__ = ["build_from_model", "link_inertia_in_joint"]


def link_inertia_in_joint(model: Any, link: str) -> Any:
    """The spatial inertia (``pin.Inertia``, joint frame) that ``link`` adds to its joint's body."""
    import pinocchio as pin

    fid = model.getFrameId(link, pin.BODY)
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

    chain, j = set(), model.frames[_end_frame_id(model, end_frame)].parentJoint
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


def build_from_model(study: Study, model: Any, visual_model: Any = None) -> ArmModel:
    """Build the arm of a study on a user's Pinocchio model (see :func:`flexpin.robot.build_arm`)."""
    import pinocchio as pin

    if not isinstance(model, pin.Model):
        raise RobotError(f"build_arm: model must be a pinocchio.Model, got {type(model).__name__}")
    if study.link_lengths_m or study.length_ratio is not None:
        raise StudyError(
            "geometry.link_lengths_m / length_ratio edit the URDF; they cannot apply to a given pin.Model",
            key="geometry",
        )
    where = f"pin.Model {model.name!r}"
    model, visual_model, frozen = _lock_off_chain(model, visual_model, study.end_frame)
    _check_serial(model, where)
    links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
    for name in list(study.link_overrides) + list(study.flexible or ()):
        if name not in links:
            raise FrameNotFound(name, links, what="link")
    joint_names = tuple(model.names[1:])
    for name in study.joint_stiffness_nm_rad:
        if name not in joint_names:
            raise FrameNotFound(name, joint_names, what="joint")
    if study.initial_q_rad is not None and len(study.initial_q_rad) != model.nq:
        raise StudyError(
            f"robot.initial_q_rad has {len(study.initial_q_rad)} values, the model has nq = {model.nq}",
            key="robot.initial_q_rad",
        )
    end_id = _end_frame_id(model, study.end_frame)
    segs = link_segments(model, None, end_id, study.link_overrides)
    _, flexible, rigid = select_flexible(study, segs)
    masses = {k: float(link_inertia_in_joint(model, k).mass) for k in flexible}
    beam_free = None
    if study.mass_mode == "section":  # the link's own inertia swapped for its beam's, as in build()
        beam_free = []
        for name in flexible:
            seg = segs[name]
            mat, sec, _ = props(study, name)
            L = float(np.linalg.norm(seg["end"] - seg["start"]))
            jid = seg["joint_id"]
            free = (model.inertias[jid] - link_inertia_in_joint(model, name)).toDynamicParameters()
            beam = (mat.density_kg_m3 * sec.area_m2, L, sec, seg["start"], _beam_frame(seg))
            add_beam_inertia(model, jid, free, beam)
            beam_free.append(free)
    model.gravity = pin.Motion(np.asarray(study.gravity_m_s2, dtype=float), np.zeros(3))
    beams = make_beams(study, model, segs, flexible, masses.__getitem__)
    return arm_model(
        study,
        model,
        "",
        end_id,
        joint_names,
        beams,
        frozen,
        rigid,
        visual_model,
        beam_free=None if beam_free is None else tuple(beam_free),
    )
