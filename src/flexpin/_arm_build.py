"""The steps of :func:`flexpin.robot.build_arm`: resolve links, edit lengths and inertias, find beams."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin import _urdf_edit as ue
from flexpin._robot_checks import check_flexible_on_chain, check_topology
from flexpin.errors import FrameNotFound, RobotError, StudyError
from flexpin.robot import ArmModel, LinkBeam, _pin_model, beam_inertia, link_segments
from flexpin.study import Study

__all__ = ["build", "plane_normal", "props", "select_flexible", "make_beams", "resection", "add_beam_inertia"]


def _end_frame_id(model: Any, name: str) -> int:
    if not model.existFrame(name):
        raise FrameNotFound(
            name, [f.name for f in model.frames if f.name != "universe"], key="robot.end_frame"
        )
    return int(model.getFrameId(name))


def _check_serial(model: Any, where: str) -> None:
    for j in range(1, model.njoints):
        if model.joints[j].nv != 1:
            raise RobotError(
                f"{where}: joint {model.names[j]!r} has {model.joints[j].nv} degrees of freedom; "
                "flexpin handles 1-dof joints (revolute, prismatic, continuous)"
            )
        if model.parents[j] != j - 1:
            raise RobotError(
                f"{where}: joint {model.names[j]!r} branches the chain; flexpin needs a serial arm"
            )
    if model.njoints < 2:
        raise RobotError(f"{where}: the robot has no moving joint")


def plane_normal(model: Any) -> NDArray[np.float64] | None:
    """Common axis of all joints at the neutral configuration when they are revolute and parallel."""
    import pinocchio as pin

    data = model.createData()
    J = np.asarray(pin.computeJointJacobians(model, data, pin.neutral(model))).reshape(6, model.nv)
    axes = J[3:, :].T
    if np.any(np.linalg.norm(axes, axis=1) < 0.5):
        return None
    n = axes[0] / np.linalg.norm(axes[0])
    if all(np.linalg.norm(np.cross(n, a)) < 1e-9 * np.linalg.norm(a) for a in axes):
        return n
    return None


def _beam_frame(seg: dict[str, Any]) -> NDArray[np.float64]:
    d = seg["end"] - seg["start"]
    return ue.beam_rotation(d, np.array(seg["link_placement"].rotation))


def props(study: Study, name: str) -> tuple[Any, Any, int]:
    """Material, section and element count of a link, after its overrides."""
    ov = study.link_overrides.get(name)
    return (
        (ov.material if ov and ov.material else study.material),
        (ov.section if ov and ov.section else study.section),
        (ov.elements if ov and ov.elements else study.elements),
    )


def select_flexible(
    study: Study, segs: dict[str, dict[str, Any]]
) -> tuple[dict[str, float], list[str], tuple[str, ...]]:
    """Segment lengths, the flexible links root to tip, and the moving links with zero-length segments."""
    length = {k: float(np.linalg.norm(s["end"] - s["start"])) for k, s in segs.items()}
    on_joint = [k for k, seg in segs.items() if seg["on_joint"]]
    if study.flexible is None:
        flexible = [k for k in on_joint if length[k] > 1e-12]
    else:
        flexible = list(study.flexible)
        for k in flexible:
            if k not in segs or length[k] <= 1e-12:
                raise StudyError(
                    f"links.flexible: link {k!r} has no beam (zero-length segment from its joint to its "
                    f"child joint or to robot.end_frame {study.end_frame!r})",
                    "links.flexible",
                )
    flexible.sort(key=lambda k: segs[k]["joint_id"])
    if len({segs[k]["joint_id"] for k in flexible}) != len(flexible):
        raise StudyError("links.flexible: two flexible links ride on the same joint", key="links.flexible")
    return length, flexible, tuple(k for k in on_joint if length[k] <= 1e-12)


def _link_beam(
    model: Any,
    name: str,
    joint_id: int,
    start: NDArray[np.float64],
    end: NDArray[np.float64],
    R: NDArray[np.float64],
    beam: tuple[Any, Any, int, float],
    child_joint_id: int | None,
) -> LinkBeam:
    """The :class:`LinkBeam` (material, section, elements, mu [kg/m]) with the joint's remainder inertia."""
    import pinocchio as pin

    mat, sec, n_el, mu = beam
    L = float(np.linalg.norm(end - start))
    Y_beam = pin.Inertia(*beam_inertia(mu, L, sec, start, R)).matrix()
    remainder = model.inertias[joint_id].matrix() - Y_beam
    remainder[np.abs(remainder) < 1e-14 * max(1.0, np.abs(Y_beam).max())] = 0.0
    return LinkBeam(name, joint_id, start, end, R, L, mat, sec, n_el, mu, child_joint_id, remainder)


def add_beam_inertia(model: Any, joint_id: int, free: NDArray[np.float64], beam: tuple[Any, ...]) -> None:
    """Set the body inertia of ``joint_id`` to ``free`` plus the uniform beam ``(mu, L, section, start, R)``.

    ``free``: the dynamic parameters (10,) of what rides on the joint besides the beam. In place.

    Dynamic parameters are linear in the inertia, so a body is the same sum whichever section it had.
    """
    import pinocchio as pin

    params = free + pin.Inertia(*beam_inertia(*beam)).toDynamicParameters()
    model.inertias[joint_id] = pin.Inertia.FromDynamicParameters(params)


def resection(arm: ArmModel, study: Study) -> ArmModel:
    """``arm`` (built from a study with the same kinematics) with ``study``'s materials and sections.

    The beams are rebuilt; in mass mode "section" the flexible bodies get the new beams' inertias
    (:func:`add_beam_inertia`): the same arm as :func:`build`, bit for bit, without parsing the URDF.
    """
    section_mode = study.mass_mode == "section"
    if section_mode and arm.beam_free_inertias is None:
        raise ValueError("resection: the arm was built without its beam-free inertias")
    model = arm.model.copy() if section_mode else arm.model
    beams = []
    for k, b in enumerate(arm.beams):
        mat, sec, n_el = props(study, b.name)
        mu = b.mass_per_length_kg_m
        if section_mode:
            mu = mat.density_kg_m3 * sec.area_m2
            beam = (mu, b.length_m, sec, b.start_in_joint_m, b.rotation_beam_in_joint)
            add_beam_inertia(model, b.joint_id, arm.beam_free_inertias[k], beam)  # type: ignore[index]
        beams.append(
            _link_beam(
                model,
                b.name,
                b.joint_id,
                b.start_in_joint_m,
                b.end_in_joint_m,
                b.rotation_beam_in_joint,
                (mat, sec, n_el, mu),
                b.child_joint_id,
            )
        )
    return replace(arm, model=model, beams=tuple(beams))


def make_beams(
    study: Study,
    model: Any,
    segs: dict[str, dict[str, Any]],
    flexible: list[str],
    link_mass: Callable[[str], float],
) -> list[LinkBeam]:
    """The :class:`LinkBeam` of each flexible link of the final model (mass per the mass mode)."""
    beams = []
    for name in flexible:
        seg = segs[name]
        mat, sec, n_el = props(study, name)
        L = float(np.linalg.norm(seg["end"] - seg["start"]))
        R = _beam_frame(seg)
        if study.mass_mode == "section":
            mu = mat.density_kg_m3 * sec.area_m2
        else:
            m_link = link_mass(name)
            if m_link <= 0.0:
                raise StudyError(f"links.mass = 'urdf' but link {name!r} has no mass", "links.mass")
            mu = m_link / L
        beams.append(
            _link_beam(
                model,
                name,
                int(seg["joint_id"]),
                seg["start"],
                seg["end"],
                R,
                (mat, sec, n_el, mu),
                seg["child_joint_id"],
            )
        )
    return beams


def build(study: Study) -> ArmModel:
    """Build the :class:`ArmModel` of a study (see :func:`flexpin.robot.build_arm`)."""
    import pinocchio as pin

    where = str(study.urdf_path)
    urdf = ue.load_urdf(study.urdf_path)
    check_topology(urdf, where)
    check_flexible_on_chain(urdf, study.end_frame, study.flexible or ())
    frozen = ue.freeze_off_chain(urdf, study.end_frame)
    model0 = _pin_model(ue.to_xml(urdf), where)
    _check_serial(model0, where)
    end_id = _end_frame_id(model0, study.end_frame)
    link_names = [li.name for li in urdf.robot.links]
    named = {"links": study.link_overrides, "geometry.link_lengths_m": study.link_lengths_m}
    for key, names in (*named.items(), ("links.flexible", study.flexible or ())):
        for name in names:
            if name not in link_names:
                raise FrameNotFound(name, link_names, what="link", key=key)
    joint_names = tuple(model0.names[1:])
    for name in study.joint_stiffness_nm_rad:
        if name not in joint_names:
            raise FrameNotFound(name, joint_names, what="joint", key="joints.stiffness_nm_rad")
    segs = link_segments(model0, urdf, end_id, study.link_overrides)
    length, flexible, rigid = select_flexible(study, segs)

    targets = dict(study.link_lengths_m)
    if study.length_ratio is not None:
        if len(flexible) != 2:
            raise StudyError(
                f"geometry.length_ratio needs exactly two flexible links, got {flexible}",
                key="geometry.length_ratio",
            )
        total = length[flexible[0]] + length[flexible[-1]]
        r = study.length_ratio
        targets = {flexible[0]: total / (1 + r), flexible[-1]: total * r / (1 + r)}
    for name, new in targets.items():
        seg = segs[name]
        if length[name] <= 1e-12:
            raise StudyError(
                f"geometry.link_lengths_m.{name}: the link has no beam to resize",
                key=f"geometry.link_lengths_m.{name}",
            )
        ov = study.link_overrides.get(name)
        if ov is not None and (ov.from_frame or ov.to_frame):
            raise StudyError(
                f"geometry.link_lengths_m.{name} cannot be combined with from_frame/to_frame",
                key=f"geometry.link_lengths_m.{name}",
            )
        inv = seg["link_placement"].inverse()
        ue.set_beam_length(
            urdf,
            name,
            seg["child_joint"],
            study.end_frame,
            inv.act(seg["start"]),
            inv.act(seg["end"]),
            new,
            study.mass_mode,
        )

    if targets:
        model1 = _pin_model(ue.to_xml(urdf), where)
        segs = link_segments(model1, urdf, _end_frame_id(model1, study.end_frame), study.link_overrides)
    if study.mass_mode == "section":
        for name in flexible:  # the beams are added on the model (add_beam_inertia)
            ue.clear_inertial(urdf, name)
    xml = ue.to_xml(urdf)
    model = _pin_model(xml, where)
    model.gravity = pin.Motion(np.asarray(study.gravity_m_s2, dtype=float), np.zeros(3))
    end_id = _end_frame_id(model, study.end_frame)
    segs = link_segments(model, urdf, end_id, study.link_overrides)
    beam_free = None
    if study.mass_mode == "section":
        beam_free = tuple(model.inertias[segs[name]["joint_id"]].toDynamicParameters() for name in flexible)
    if study.initial_q_rad is not None and len(study.initial_q_rad) != model.nq:
        raise StudyError(
            f"robot.initial_q_rad has {len(study.initial_q_rad)} values, the model has nq = "
            f"{model.nq} ({', '.join(joint_names)})",
            key="robot.initial_q_rad",
        )

    def urdf_mass(name: str) -> float:
        lk = next(li for li in urdf.robot.links if li.name == name)
        return float(lk.inertial.mass) if lk.inertial is not None else 0.0

    if beam_free is not None:
        for name, free in zip(flexible, beam_free, strict=True):
            seg = segs[name]
            mat, sec, _ = props(study, name)
            L = float(np.linalg.norm(seg["end"] - seg["start"]))
            mu = mat.density_kg_m3 * sec.area_m2
            add_beam_inertia(model, int(seg["joint_id"]), free, (mu, L, sec, seg["start"], _beam_frame(seg)))
    beams = make_beams(study, model, segs, flexible, urdf_mass)
    return arm_model(study, model, xml, end_id, joint_names, beams, frozen, rigid, beam_free=beam_free)


def arm_model(
    study: Study,
    model: Any,
    xml: str,
    end_id: int,
    joint_names: tuple[str, ...],
    beams: Any,
    frozen: Any,
    rigid: Any,
    visual_model: Any = None,
    beam_free: Any = None,
) -> ArmModel:
    """The :class:`ArmModel` of a built Pinocchio model (shared by the URDF and the user-model paths)."""
    return ArmModel(
        model,
        xml,
        study.urdf_path,
        study.end_frame,
        end_id,
        joint_names,
        tuple(beams),
        np.asarray(study.gravity_m_s2, dtype=float),
        plane_normal(model),
        package_dirs=tuple(study.package_dirs),
        frozen_joints=frozen,
        rigid_links=rigid,
        visual_model=visual_model,
        beam_free_inertias=beam_free,
    )
