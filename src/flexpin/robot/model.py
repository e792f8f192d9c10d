"""The arm: a serial Pinocchio model with the beam of each flexible link and its mass model.

A flexible link's beam runs from its parent joint's origin to its child joint's origin (the last link:
to the end frame). Mass mode ``"section"`` rebuilds the link inertia as a uniform slender beam of
``mu = rho A``: mass ``mu L``, CoM at mid-segment, inertia about it
``diag(mu / A (Iy + Iz) L, mu L^3 / 12, mu L^3 / 12)`` in the beam frame. Mode ``"urdf"`` keeps the URDF
inertia, ``mu = m / L``, and the rest becomes ``remainder_inertia_in_joint``.

The arm is built in two steps (:mod:`flexpin.robot.arm`): the :class:`KinematicArm` (the model, its
chain and the segments of the flexible links, all a section leaves alone) and the :class:`ArmModel`
(the beams of a material and section, and the inertias they give).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.base.arrays import readonly
from flexpin.robot.segments import LinkSegment
from flexpin.study.sections import Material, Section

__all__ = ["LinkBeam", "KinematicArm", "ArmModel", "beam_inertia"]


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
            object.__setattr__(self, name, readonly(getattr(self, name), shape, f"LinkBeam.{name}"))

    def __repr__(self) -> str:
        return (
            f"LinkBeam({self.name!r}, joint={self.joint_id}, L={self.length_m:g} m, "
            f"mu={self.mass_per_length_kg_m:g} kg/m, {self.section.shape}, {self.elements} elements)"
        )


@dataclass(frozen=True)
class KinematicArm:
    """The arm before its beams get a section: the model, its chain and the flexible links' segments.

    Attributes:
        model: The Pinocchio model (gravity set). In mass mode "section" the flexible bodies lack
            their beams' inertia (``beam_free_inertias`` is what is left); in mode "urdf" it keeps the
            URDF inertias.
        urdf_xml: The edited robot description (lengths changed, flexible inertials cleared in mode
            "section"), for the visuals; ``""`` for an arm built on a user's ``pin.Model``.
        urdf_path: The robot description file (``None``: a user's ``pin.Model`` without one).
        end_frame, end_frame_id: The frame that follows the path.
        joint_names: The moving joints, root to tip.
        segments: The flexible links' segments, root to tip.
        mass_mode: ``"section"`` or ``"urdf"``.
        beam_free_inertias: Mode "section": the dynamic parameters (10,) of each flexible body without
            its beam. ``None`` in mode "urdf".
        link_masses_kg: Mode "urdf": each flexible link's own mass (its beam carries ``m / L``).
        plane_normal: The common joint axis of a planar arm, else ``None``.
        package_dirs: Where ``package://`` meshes resolve.
        frozen_joints: Moving joints off the chain to the end frame, welded at zero.
        rigid_links: Moving links whose segment has zero length (rigid bodies).
        visual_model: The visual ``pin.GeometryModel`` given with a user's model, else ``None``.
        digest: The content of the model (inertias too), end frame, mass mode and segments.
        kinematics_digest: The content of the kinematics alone (what the IK reads).
        notes: What the robot stage decided for the user and says in the result's warnings (a name
            shared by a link and a joint, joint limits replaced by ``robot.joint_limits_rad``).
    """

    model: Any
    urdf_xml: str
    urdf_path: Path | None
    end_frame: str
    end_frame_id: int
    joint_names: tuple[str, ...]
    segments: tuple[LinkSegment, ...]
    mass_mode: str
    beam_free_inertias: tuple[NDArray[np.float64], ...] | None
    link_masses_kg: tuple[float, ...] | None
    plane_normal: NDArray[np.float64] | None
    package_dirs: tuple[Path, ...] = ()
    frozen_joints: tuple[str, ...] = ()
    rigid_links: tuple[str, ...] = ()
    visual_model: Any = field(default=None, repr=False, compare=False)
    digest: str = ""
    kinematics_digest: str = ""
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class ArmModel:
    """A serial arm: Pinocchio model (inertias per the mass mode), beams root to tip, plane if planar.

    ``package_dirs``: where the URDF's ``package://`` meshes resolve; ``frozen_joints``: moving URDF
    joints off the root-to-end-frame chain, welded at zero (e.g. gripper fingers); ``rigid_links``:
    links of the chain whose beam segment has zero length (they stay rigid bodies); ``visual_model``:
    the ``pin.GeometryModel`` given with a user's model (``None``: load it from the URDF when needed);
    ``kinematic_digest`` and ``digest``: the content of the kinematics, and of the whole arm (they key
    the reuse of the rigid stages across sweep points); ``notes``: what the robot stage decided for the
    user (see :class:`KinematicArm`), repeated in the result's warnings; ``payload_inertia_in_joint``:
    (6, 6) Pinocchio spatial inertia of the payload body in the frame of the end frame's parent joint
    (zeros: no body). It is part of ``model.inertias`` of that joint (so RNEA carries it) but not of
    the beam's ``remainder_inertia_in_joint``: the elastic model hangs it on the end node.
    """

    model: Any
    urdf_xml: str
    urdf_path: Path | None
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
    kinematic_digest: str = ""
    digest: str = ""
    notes: tuple[str, ...] = ()
    payload_inertia_in_joint: NDArray[np.float64] = field(default_factory=lambda: np.zeros((6, 6)))

    def __post_init__(self) -> None:
        object.__setattr__(self, "gravity_m_s2", readonly(self.gravity_m_s2, (3,), "ArmModel.gravity_m_s2"))
        object.__setattr__(
            self,
            "payload_inertia_in_joint",
            readonly(self.payload_inertia_in_joint, (6, 6), "ArmModel.payload_inertia_in_joint"),
        )
        if self.plane_normal is not None:
            object.__setattr__(
                self, "plane_normal", readonly(self.plane_normal, (3,), "ArmModel.plane_normal")
            )

    @property
    def payload_joint(self) -> int:
        """The joint the end frame (and the payload body) rides on."""
        return int(self.model.frames[self.end_frame_id].parentJoint)

    @property
    def payload_mass_kg(self) -> float:
        """The payload body's mass [kg] (0: none)."""
        return float(self.payload_inertia_in_joint[0, 0])

    def __repr__(self) -> str:
        body = f", payload_body={self.payload_mass_kg:g} kg" if self.payload_mass_kg > 0.0 else ""
        return (
            f"ArmModel(joints={list(self.joint_names)}, end_frame={self.end_frame!r}, "
            f"beams={[b.name for b in self.beams]}, planar={self.plane_normal is not None}{body})"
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
