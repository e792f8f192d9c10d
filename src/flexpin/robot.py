"""Robot model: a serial arm from URDF (Pinocchio) with the beam of each flexible link and its mass model.

A flexible link's beam runs from its parent joint's origin to its child joint's origin (the last link:
to the end frame). Mass mode ``"section"`` rebuilds the link inertia as a uniform slender beam of
``mu = rho A``: mass ``mu L``, CoM at mid-segment, inertia about it
``diag(mu / A (Iy + Iz) L, mu L^3 / 12, mu L^3 / 12)`` in the beam frame. Mode ``"urdf"`` keeps the URDF
inertia, ``mu = m / L``, and the rest becomes ``remainder_inertia_in_joint``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin._arrays import readonly
from flexpin.errors import FrameNotFound, RobotError, StudyError
from flexpin.sections import Material, Section
from flexpin.study import Study

__all__ = ["LinkBeam", "ArmModel", "build_arm", "beam_inertia", "link_segments"]


def _ro(x: Any, shape: tuple[int, ...], name: str) -> NDArray[np.float64]:
    return readonly(x, shape, name)


@dataclass(frozen=True)
class LinkBeam:
    """The beam of one flexible link (joint-frame quantities; see docs/internals.md)."""

    name: str
    joint_id: int
    start_in_joint_m: NDArray[np.float64]
    end_in_joint_m: NDArray[np.float64]
    rotation_beam_in_joint: NDArray[np.float64]
    length_m: float
    material: Material
    section: Section
    elements: int
    mass_per_length_kg_m: float
    child_joint_id: int | None
    remainder_inertia_in_joint: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name, shape in [
            ("start_in_joint_m", (3,)),
            ("end_in_joint_m", (3,)),
            ("rotation_beam_in_joint", (3, 3)),
            ("remainder_inertia_in_joint", (6, 6)),
        ]:
            object.__setattr__(self, name, _ro(getattr(self, name), shape, f"LinkBeam.{name}"))

    def __repr__(self) -> str:
        return (
            f"LinkBeam({self.name!r}, joint={self.joint_id}, L={self.length_m:g} m, "
            f"mu={self.mass_per_length_kg_m:g} kg/m, {self.section.shape}, {self.elements} elements)"
        )


@dataclass(frozen=True)
class ArmModel:
    """A serial arm: Pinocchio model (inertias per the mass mode), beams root to tip, plane if planar.

    ``package_dirs``: where the URDF's ``package://`` meshes resolve; ``frozen_joints``: moving URDF
    joints off the root-to-end-frame chain, welded at zero (e.g. gripper fingers); ``rigid_links``:
    links of the chain whose beam segment has zero length (they stay rigid bodies); ``visual_model``:
    the ``pin.GeometryModel`` given with a user's model (``None``: load it from the URDF when needed);
    ``beam_free_inertias``: in mass mode "section", the dynamic parameters (10,) of each flexible body
    without its beam (the beams are added on the model; ``urdf_xml`` leaves their inertials out).
    """

    model: Any
    urdf_xml: str
    urdf_path: Path
    end_frame: str
    end_frame_id: int
    joint_names: tuple[str, ...]
    beams: tuple[LinkBeam, ...]
    gravity_m_s2: NDArray[np.float64]
    plane_normal: NDArray[np.float64] | None = field(default=None)
    package_dirs: tuple[Path, ...] = ()
    frozen_joints: tuple[str, ...] = ()
    rigid_links: tuple[str, ...] = ()
    visual_model: Any = field(default=None, repr=False, compare=False)
    beam_free_inertias: tuple[NDArray[np.float64], ...] | None = field(
        default=None, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        object.__setattr__(self, "gravity_m_s2", _ro(self.gravity_m_s2, (3,), "ArmModel.gravity_m_s2"))
        if self.plane_normal is not None:
            object.__setattr__(self, "plane_normal", _ro(self.plane_normal, (3,), "ArmModel.plane_normal"))

    def __repr__(self) -> str:
        return (
            f"ArmModel(joints={list(self.joint_names)}, end_frame={self.end_frame!r}, "
            f"beams={[b.name for b in self.beams]}, planar={self.plane_normal is not None})"
        )


def beam_inertia(
    mu: float, length_m: float, section: Section, start: NDArray[np.float64], rotation: NDArray[np.float64]
) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """Mass [kg], CoM (3,) and rotational inertia about the CoM (3, 3) of a uniform beam.

    ``I_c = R diag(mu / A (Iy + Iz) L, mu L^3 / 12, mu L^3 / 12) R^T``, CoM at ``start + L/2 x``.
    """
    m = mu * length_m
    diag = np.diag(
        [
            mu / section.area_m2 * (section.iy_m4 + section.iz_m4) * length_m,
            m * length_m**2 / 12,
            m * length_m**2 / 12,
        ]
    )
    return m, start + rotation[:, 0] * length_m / 2, rotation @ diag @ rotation.T


def _pin_model(xml: str, where: str) -> Any:
    import pinocchio as pin

    try:
        return pin.buildModelFromXML(xml)
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError on bad descriptions
        raise RobotError(f"Pinocchio cannot build {where!r}: {exc}".splitlines()[0]) from None


def link_segments(
    model: Any, urdf: Any, end_frame_id: int, overrides: Mapping[str, Any]
) -> dict[str, dict[str, Any]]:
    """Beam segment of every link that moves (a Pinocchio BODY frame on a moving joint), joint frame.

    The segment runs from the link frame's origin to its child joint's origin (a moving joint whose
    parent frame is the link), else to the end frame if it rides on the same joint, else it has zero
    length; ``from_frame`` / ``to_frame`` overrides replace either end by a frame of the same body.
    Only the Pinocchio model is read (``urdf`` is accepted for compatibility and ignored), so the
    same function serves arms built from a URDF and from a user's ``pin.Model``.

    Returns:
        link name -> {joint_id, child_joint (name or None), child_joint_id, start, end (joint frame),
        link_placement (pin.SE3 of the link in the joint frame), on_joint (the link is the body of a
        moving joint, not welded to one)}.
    """
    import pinocchio as pin

    del urdf
    out: dict[str, dict[str, Any]] = {}
    for fid, frame in enumerate(model.frames):
        if frame.type != pin.FrameType.BODY or frame.parentJoint == 0:
            continue  # only moving links; links fixed to the world are the clamped base
        jid = frame.parentJoint
        kids = [
            f.name
            for f in model.frames
            if f.type == pin.FrameType.JOINT and f.parentFrame == fid and model.getJointId(f.name) != jid
        ]
        if len(kids) > 1:
            raise RobotError(
                f"link {frame.name!r} has {len(kids)} moving child joints: flexpin needs a serial arm"
            )
        start = np.array(frame.placement.translation)
        child, child_id = (kids[0], int(model.getJointId(kids[0]))) if kids else (None, None)
        if child_id is not None:
            end = np.array(model.jointPlacements[child_id].translation)
        elif model.frames[end_frame_id].parentJoint == jid:
            end = np.array(model.frames[end_frame_id].placement.translation)
        else:
            end = start.copy()
        ov = overrides.get(frame.name)
        for key, attr in (("from_frame", "start"), ("to_frame", "end")):
            name = getattr(ov, key, None) if ov is not None else None
            if name is None:
                continue
            if not model.existFrame(name):
                raise FrameNotFound(name, [f.name for f in model.frames], key=f"links.{frame.name}.{key}")
            f = model.frames[model.getFrameId(name)]
            if f.parentJoint != jid:
                raise StudyError(
                    f"links.{frame.name}.{key}: frame {name!r} is not on the body of {frame.name!r}",
                    key=f"links.{frame.name}.{key}",
                )
            if attr == "start":
                start = np.array(f.placement.translation)
            else:
                end = np.array(f.placement.translation)  # the child joint (if any) stays attached
        out[frame.name] = {
            "joint_id": jid,
            "child_joint": child,
            "child_joint_id": child_id,
            "start": start,
            "end": end,
            "link_placement": frame.placement,
            "on_joint": model.frames[frame.parentFrame].type == pin.FrameType.JOINT,
        }
    return out


def build_arm(study: Study, model: Any = None, visual_model: Any = None) -> ArmModel:
    """Build the arm of a study: load the URDF, apply length edits and the mass mode, find the beams.

    With ``model`` (a ``pin.Model``, e.g. from ``pin.buildModelsFromUrdf`` or a ``RobotWrapper``'s
    ``.model``) the arm uses that model's kinematics and inertias instead of reading ``robot.urdf``
    (copied; joints off the chain to the end frame are locked at neutral; ``geometry`` edits refused).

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
    """
    if model is not None:
        from flexpin._model_build import build_from_model

        return build_from_model(study, model, visual_model)
    from flexpin._arm_build import build

    return build(study)
