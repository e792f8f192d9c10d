"""The beams of a kinematic arm for a material and section, and the body inertias they give.

Mass mode ``"section"``: the beam is uniform, ``mu = rho A``, and each flexible body's inertia becomes
what rides on its joint besides the beam plus the beam's own (dynamic parameters add, so the body is
the same sum whichever section it had before). Mode ``"urdf"``: the URDF inertia is kept, the beam
carries ``mu = m / L`` and the rest is the link's ``remainder_inertia_in_joint``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from flexpin.base.digest import content_digest
from flexpin.errors import StudyError
from flexpin.robot.model import ArmModel, KinematicArm, LinkBeam, beam_inertia
from flexpin.robot.segments import LinkSegment
from flexpin.study.sections import Material, Section
from flexpin.study.spec import PayloadSpec, Study

__all__ = ["BeamSpec", "beam_specs", "beam_share", "section_arm", "payload_body_inertia"]


@dataclass(frozen=True)
class BeamSpec:
    """Material, section and element count of one flexible link."""

    material: Material
    section: Section
    elements: int


def beam_specs(study: Study, links: Sequence[str]) -> tuple[BeamSpec, ...]:
    """The beam of each of ``links``: the study's material, section and element count, after overrides."""
    out = []
    for name in links:
        ov = study.link_overrides.get(name)
        out.append(
            BeamSpec(
                ov.material if ov and ov.material else study.material,
                ov.section if ov and ov.section else study.section,
                ov.elements if ov and ov.elements else study.elements,
            )
        )
    return tuple(out)


def section_arm(arm: KinematicArm, specs: Sequence[BeamSpec], payload: PayloadSpec | None = None) -> ArmModel:
    """The :class:`ArmModel` of a kinematic arm whose flexible links get the beams ``specs`` (in order).

    The kinematic arm is not changed (its model is copied before the beam inertias are added). A
    payload body (``payload.mass_kg > 0``) joins the inertia of the end frame's parent joint, placed by
    the end frame's placement (:func:`payload_body_inertia`); the beams' remainders leave it out.

    Raises:
        StudyError: Mass mode "urdf" and a flexible link without mass.
    """
    import pinocchio as pin

    if len(specs) != len(arm.segments):
        raise ValueError(f"section_arm: {len(specs)} beam specs for {len(arm.segments)} flexible links")
    model = arm.model.copy()
    beams = []
    shares: list[tuple[str, float]] = []
    for k, (seg, spec) in enumerate(zip(arm.segments, specs, strict=True)):
        L, R = seg.length_m, seg.rotation_beam_in_joint
        if arm.beam_free_inertias is not None:  # mass mode "section"
            mu = spec.material.density_kg_m3 * spec.section.area_m2
            beam = pin.Inertia(*beam_inertia(mu, L, spec.section, seg.start_in_joint_m, R))
            params = arm.beam_free_inertias[k] + beam.toDynamicParameters()
            model.inertias[seg.joint_id] = pin.Inertia.FromDynamicParameters(params)
        else:
            mass = arm.link_masses_kg[k] if arm.link_masses_kg is not None else 0.0
            if mass <= 0.0:
                raise StudyError(
                    f"links.mass = 'urdf' but link {seg.name!r} has no mass in {str(arm.urdf_path)!r} "
                    "(give it an <inertial>, or use links.mass = 'section')",
                    "links.mass",
                )
            mu = mass / L
            share = beam_share(model.inertias[seg.joint_id].matrix(), _line_matrix(mu, seg))
            if share < 1.0:
                mu *= share
                shares.append((seg.name, share))
        beams.append(_link_beam(model, seg, spec, mu))
    body = payload_body_inertia(model, arm.end_frame_id, payload)
    digest = content_digest(arm.digest, [repr(s) for s in specs])
    if body is not None:
        joint = int(model.frames[arm.end_frame_id].parentJoint)
        model.inertias[joint] = model.inertias[joint] + body
        digest = content_digest(digest, body.toDynamicParameters())
    return ArmModel(
        model=model,
        urdf_xml=arm.urdf_xml,
        urdf_path=arm.urdf_path,
        end_frame=arm.end_frame,
        end_frame_id=arm.end_frame_id,
        joint_names=arm.joint_names,
        beams=tuple(beams),
        gravity_m_s2=np.array(model.gravity.linear),
        plane_normal=arm.plane_normal,
        package_dirs=arm.package_dirs,
        frozen_joints=arm.frozen_joints,
        rigid_links=arm.rigid_links,
        visual_model=arm.visual_model,
        kinematic_digest=arm.kinematics_digest,
        digest=digest,
        notes=arm.notes + ((_share_note(shares),) if shares else ()),
        payload_inertia_in_joint=np.zeros((6, 6)) if body is None else body.matrix(),
    )


def payload_body_inertia(model: Any, end_frame_id: int, payload: PayloadSpec | None) -> Any:
    """The payload body as a ``pin.Inertia`` in the frame of the end frame's parent joint, or ``None``.

    ``I = X.act(Inertia(m, c, I_c))``, ``X`` the end frame's placement in its joint, ``c`` and ``I_c``
    the study's centre of mass and inertia about it in end-frame axes.
    """
    import pinocchio as pin

    if payload is None or not payload.has_body:
        return None
    local = pin.Inertia(
        float(payload.mass_kg),
        np.array(payload.com_m, dtype=float),
        np.array(payload.inertia_kg_m2, dtype=float),
    )
    return model.frames[end_frame_id].placement.act(local)


#: Shares of the beam's mass within this of 1 count as 1 (a URDF inertia that holds the uniform beam).
SHARE_TOLERANCE = 1e-9


def beam_share(body: NDArray[np.float64], line: NDArray[np.float64]) -> float:
    """The largest share s <= 1 of a line of mass that a body's inertia holds: body - s line >= 0.

    Mass mode "urdf" puts the link's URDF mass on its beam, uniform along the segment; when the URDF
    inertia is not that line of mass plus a physical rest (its centre of mass off the segment's middle,
    or less inertia across the segment than m L^2 / 12), the beam gets the share s of the mass and the
    rest, ``body - s line``, is a rigid body of positive semi-definite inertia: the arm with stiff links
    tends to the arm of rigid links. The beam's own torsional inertia (from its section) is left out
    of the share: a URDF often lists a token one, and the beam keeps it. s = 1 / lambda_max of
    ``line v = lambda body v``, clipped to [0, 1].

    Args:
        body: (6, 6) spatial inertia of the link's body (Pinocchio's layout), joint frame.
        line: (6, 6) spatial inertia of the link's whole mass spread uniformly along the segment
            (no torsional inertia), same frame.
    """
    body = 0.5 * (body + body.T)
    # shifted to definite: a body with zero inertias, or slightly indefinite within the URDF check's slack
    scale = max(float(np.trace(body)), float(np.trace(line)), 1e-300)
    shift = max(0.0, -float(np.linalg.eigvalsh(body)[0])) + 1e-12 * scale
    top = float(sla.eigh(0.5 * (line + line.T), body + shift * np.eye(6), eigvals_only=True)[-1])
    return 1.0 if top <= 1.0 + SHARE_TOLERANCE else 1.0 / top


def _line_matrix(mu: float, seg: LinkSegment) -> NDArray[np.float64]:
    """Spatial inertia (6, 6) of mass mu per length along the segment, without torsional inertia."""
    import pinocchio as pin

    L, R = seg.length_m, seg.rotation_beam_in_joint
    m = mu * L
    rotational = R @ np.diag([0.0, m * L**2 / 12, m * L**2 / 12]) @ R.T
    centre = seg.start_in_joint_m + R[:, 0] * L / 2
    return np.asarray(pin.Inertia(m, centre, rotational).matrix(), dtype=float)


def _beam_matrix(mu: float, seg: LinkSegment, spec: BeamSpec) -> NDArray[np.float64]:
    import pinocchio as pin

    inertia = beam_inertia(mu, seg.length_m, spec.section, seg.start_in_joint_m, seg.rotation_beam_in_joint)
    return np.asarray(pin.Inertia(*inertia).matrix(), dtype=float)


def _share_note(shares: Sequence[tuple[str, float]]) -> str:
    listed = ", ".join(f"{name!r} {100 * share:.3g} %" for name, share in shares)
    return (
        f"links.mass = 'urdf': the URDF inertia of {len(shares)} flexible link(s) does not hold a uniform "
        f"beam of the link's mass (its centre of mass off the segment's middle, or less inertia across it): "
        f"the beam carries a share of the mass ({listed}), the rest is a rigid body on the node nearest "
        "the centre of mass, so each link's total inertia stays the URDF's"
    )


def _link_beam(model: Any, seg: LinkSegment, spec: BeamSpec, mu: float) -> LinkBeam:
    """The :class:`LinkBeam` of a segment, with the part of its body's inertia the beam does not carry."""
    L, R = seg.length_m, seg.rotation_beam_in_joint
    Y_beam = _beam_matrix(mu, seg, spec)
    remainder = model.inertias[seg.joint_id].matrix() - Y_beam
    remainder[np.abs(remainder) < 1e-14 * max(1.0, np.abs(Y_beam).max())] = 0.0
    return LinkBeam(
        seg.name,
        seg.joint_id,
        seg.start_in_joint_m,
        seg.end_in_joint_m,
        R,
        L,
        spec.material,
        spec.section,
        spec.elements,
        mu,
        seg.child_joint_id,
        remainder,
    )
