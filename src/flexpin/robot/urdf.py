"""yourdfpy edits of a robot description: checks, beam-length changes and uniform-beam inertias.

The user's file is never written: the description is loaded, checked (its size, every number finite
and in range, the inertias physical, no mimic joint on the chain), edited in memory and written to an
XML string that Pinocchio builds the model from. urdfdom's messages on the C++ side's standard error
are captured around that build: its first ``Error:`` line becomes the :class:`RobotError`, nothing is
printed.
"""

from __future__ import annotations

import contextlib
import io
import logging
import math
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.errors import RobotError, StudyError, short_text

__all__ = [
    "load_urdf",
    "check_elements",
    "check_numbers",
    "JOINT_TYPES",
    "check_inertias",
    "check_chain",
    "build_model",
    "MAX_LINKS",
    "MAX_CHAIN_JOINTS",
    "MASS_LIMIT_KG",
    "INERTIA_LIMIT_KG_M2",
    "LENGTH_LIMIT_M",
    "TRIANGLE_SLACK",
    "captured_stderr",
    "set_beam_length",
    "clear_inertial",
    "stretched_inertia",
    "to_xml",
    "freeze_off_chain",
]


#: The most links (and joints) a description may have: Pinocchio's URDF reader recurses per link (a
#: 5000-link chain crashes it).
MAX_LINKS = 1000
#: The most moving joints on the chain to the end frame: Pinocchio's data grows like 62 nv^3 bytes
#: (68 MB at 100, 4 GB at 400).
MAX_CHAIN_JOINTS = 100
#: Bounds of a link's mass [kg] and principal moments [kg m^2], and of a joint origin's offset [m].
MASS_LIMIT_KG, INERTIA_LIMIT_KG_M2, LENGTH_LIMIT_M = 1e6, 1e6, 1e3
#: Relative slack of the positive semi-definite check (URDF values are rounded to a few digits).
_INERTIA_SLACK = 1e-6
#: Relative slack of the triangle inequality I1 + I2 >= I3 (of I3): hand-written rod inertias (a tiny
#: I1, I2 = I3) often break it by a few percent, harmlessly; a larger breach is no body at all.
TRIANGLE_SLACK = 0.1


def load_urdf(data: bytes, where: Path) -> Any:
    """Load the bytes of a URDF with yourdfpy (no meshes, no scene graph).

    Args:
        data: The description's bytes.
        where: Its file, for the messages (mesh paths are not resolved here).

    Raises:
        RobotError: The bytes are not a valid URDF (the XML parser's message names line and column),
            have no ``<robot>`` root, or more than ``MAX_LINKS`` links or joints.
    """
    import yourdfpy

    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise RobotError(f"malformed URDF {str(where)!r}: XML error: {exc}") from None
    except RecursionError:
        raise RobotError(f"malformed URDF {str(where)!r}: its elements nest too deeply") from None
    if root.tag != "robot":
        raise RobotError(
            f"malformed URDF {str(where)!r}: the file has no <robot> element (its root is "
            f"{short_text('<' + str(root.tag) + '>')})"
        )
    for tag in ("link", "joint"):
        count = sum(1 for _ in root.iter(tag))
        if count > MAX_LINKS:
            raise RobotError(
                f"{where}: the description has {count} {tag}s; flexpin reads at most {MAX_LINKS}"
            )
    check_elements(root, str(where))
    log = logging.getLogger("yourdfpy")
    level = log.level
    log.setLevel(logging.CRITICAL)  # its parse errors become our one-line RobotError, not log noise
    try:
        urdf = yourdfpy.URDF.load(
            io.BytesIO(data),
            build_scene_graph=False,
            load_meshes=False,
            build_collision_scene_graph=False,
            filename_handler=yourdfpy.filename_handler_null,  # mesh names stay as written (viz resolves them)
        )
    except Exception as exc:  # yourdfpy/lxml raise many types on malformed files
        raise RobotError(
            f"malformed URDF {str(where)!r}: {type(exc).__name__}: {exc}".splitlines()[0]
        ) from None
    finally:
        log.setLevel(level)
    if urdf.robot is None or not urdf.robot.links:
        raise RobotError(f"malformed URDF {str(where)!r}: no links")
    check_numbers(urdf, str(where))
    return urdf


#: The joint types of the URDF specification.
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")

#: Attributes of a link's or joint's elements that hold three numbers, and those that hold one.
VECTOR_ATTRIBUTES = {"origin": ("xyz", "rpy"), "axis": ("xyz",), "box": ("size",)}
NUMBER_ATTRIBUTES = {
    "mass": ("value",),
    "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
    "limit": ("lower", "upper", "effort", "velocity"),
    "dynamics": ("damping", "friction"),
    "mimic": ("multiplier", "offset"),
    "cylinder": ("radius", "length"),
    "sphere": ("radius",),
}


def check_elements(root: ET.Element, where: str) -> None:
    """Refuse what the URDF parser would let through or fail on without naming it.

    The robot has a name and links; every link and joint has a name of its own; every joint has a type
    of the specification and one parent and one child link; the number attributes of their elements
    (origins, axes, limits, masses, inertias, shapes) are numbers (a non-finite one is refused later,
    by :func:`check_numbers`).

    Raises:
        RobotError: Naming the file, the link or joint, the element and the attribute.
    """
    bad = f"malformed URDF {where!r}"
    if not root.get("name"):
        raise RobotError(f"{bad}: its <robot> element has no name")
    if root.find("link") is None:
        raise RobotError(f"{bad}: no links")
    for tag in ("link", "joint"):
        seen: set[str] = set()
        for i, element in enumerate(root.findall(tag)):
            name = element.get("name")
            if not name:
                raise RobotError(f"{bad}: {tag} number {i + 1} has no name")
            if name in seen:
                raise RobotError(f"{bad}: two {tag}s are named {short_text(name)}")
            seen.add(name)
    for joint in root.findall("joint"):
        name = short_text(str(joint.get("name")))
        kind = joint.get("type")
        if kind not in JOINT_TYPES:
            found = "no type" if kind is None else f"the type {short_text(kind)}"
            types = ", ".join(JOINT_TYPES)
            raise RobotError(f"{bad}: joint {name} has {found}; a joint's type is one of {types}")
        for role in ("parent", "child"):
            found_links = [e.get("link") for e in joint.findall(role)]
            if len(found_links) != 1:
                raise RobotError(f"{bad}: joint {name} has {len(found_links)} <{role}> elements, not one")
            if not found_links[0]:
                raise RobotError(f"{bad}: joint {name}: its <{role}> names no link")
    for owner in (*root.findall("link"), *root.findall("joint")):
        what = f"{owner.tag} {short_text(str(owner.get('name')))}"
        for element in owner.iter():
            for attribute in VECTOR_ATTRIBUTES.get(element.tag, ()):
                _check_number_text(element.get(attribute), 3, f"{bad}: {what}: <{element.tag} {attribute}>")
            for attribute in NUMBER_ATTRIBUTES.get(element.tag, ()):
                _check_number_text(element.get(attribute), 1, f"{bad}: {what}: <{element.tag} {attribute}>")


def _check_number_text(text: str | None, count: int, what: str) -> None:
    """An attribute's text is ``count`` numbers (absent: the parser's default)."""
    if text is None:
        return
    words = text.split()
    try:
        [float(w) for w in words]
    except ValueError:
        raise RobotError(f"{what} is {short_text(text)}: expected {_numbers(count)}") from None
    if len(words) != count:
        raise RobotError(f"{what} is {short_text(text)}: expected {_numbers(count)}, not {len(words)}")


def _numbers(count: int) -> str:
    return "a number" if count == 1 else f"{count} numbers"


def _finite(values: Any) -> bool:
    return bool(np.all(np.isfinite(np.asarray(values, dtype=float))))


def check_numbers(urdf: Any, where: str) -> None:
    """Refuse a non-finite or out-of-range number anywhere in the description.

    Every link's mass, inertia and inertial origin, every joint's origin, axis, limits and mimic law
    are finite; masses lie within MASS_LIMIT_KG, inertia entries within INERTIA_LIMIT_KG_M2 and
    origins within LENGTH_LIMIT_M (urdfdom would print an error and silently zero a NaN inertia).

    Raises:
        RobotError: Naming the file, the link or joint, and the value.
    """
    for link in urdf.robot.links:
        inertial = link.inertial
        if inertial is None:
            continue
        name = f"{where}: link {link.name!r}"
        mass = inertial.mass if inertial.mass is not None else 0.0
        if not math.isfinite(float(mass)):
            raise RobotError(f"{name} has a mass of {mass!r}: a mass must be a finite number of kg")
        if abs(float(mass)) > MASS_LIMIT_KG:
            raise RobotError(f"{name} has a mass of {float(mass):g} kg, beyond {MASS_LIMIT_KG:g} kg")
        if inertial.inertia is not None:
            inertia = np.asarray(inertial.inertia, dtype=float)
            if not _finite(inertia):
                raise RobotError(f"{name} has a non-finite inertia {_matrix_text(inertia)}")
            if np.abs(inertia).max(initial=0.0) > INERTIA_LIMIT_KG_M2:
                raise RobotError(
                    f"{name} has an inertia entry beyond {INERTIA_LIMIT_KG_M2:g} kg m^2: "
                    f"{_matrix_text(inertia)}"
                )
        _check_origin(inertial.origin, f"{name}: its inertial origin")
    for joint in urdf.robot.joints:
        name = f"{where}: joint {joint.name!r}"
        _check_origin(joint.origin, f"{name}: its origin")
        if joint.axis is not None:
            axis = np.asarray(joint.axis, dtype=float)
            if not _finite(axis) or float(np.linalg.norm(axis)) == 0.0 and joint.type != "fixed":
                raise RobotError(
                    f"{name} has the axis {axis.tolist()}: an axis must be a finite, non-zero vector"
                )
        limit = joint.limit
        if limit is not None:
            for field in ("lower", "upper", "effort", "velocity"):
                value = getattr(limit, field, None)
                if value is not None and math.isnan(float(value)):
                    raise RobotError(f"{name} has a limit {field} of nan")
        mimic = joint.mimic
        if mimic is not None:
            for field in ("multiplier", "offset"):
                value = getattr(mimic, field, None)
                if value is not None and not math.isfinite(float(value)):
                    raise RobotError(f"{name} has a mimic {field} of {value!r}")


def _check_origin(origin: Any, what: str) -> None:
    """An origin (4x4) finite and within ``LENGTH_LIMIT_M``."""
    if origin is None:
        return
    T = np.asarray(origin, dtype=float)
    if not _finite(T):
        raise RobotError(f"{what} is not finite: xyz {T[:3, 3].tolist()}")
    if float(np.abs(T[:3, 3]).max()) > LENGTH_LIMIT_M:
        raise RobotError(f"{what} lies {float(np.abs(T[:3, 3]).max()):g} m out, beyond {LENGTH_LIMIT_M:g} m")


def _matrix_text(inertia: NDArray[np.float64]) -> str:
    """ixx, iyy, izz, ixy, ixz, iyz of a 3x3 inertia, for a message."""
    names = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
    values = (inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2])
    return "(" + ", ".join(f"{n}={v:g}" for n, v in zip(names, values, strict=True)) + ")"


def check_inertias(urdf: Any, where: str, links: Iterable[str], mode: str) -> None:
    """Refuse a link whose URDF inertia is used and is not physical.

    A used inertial has a mass >= 0 (negative: refused; zero with a non-zero inertia too) and a
    rotational inertia that is symmetric and positive semi-definite (within a relative slack of 1e-6)
    and satisfies the triangle inequality of its principal moments, I1 + I2 >= I3, within
    ``TRIANGLE_SLACK`` (10 %) of I3.

    Args:
        urdf: The ``yourdfpy.URDF``.
        where: The file, for the messages.
        links: The names of the links whose inertials the model uses.
        mode: The study's ``links.mass``, for the messages.

    Raises:
        RobotError: Naming the file, the link and the offending values.
    """
    used = set(links)
    for link in urdf.robot.links:
        if link.name not in used or link.inertial is None:
            continue
        name = f"{where}: link {link.name!r}"
        mass = float(link.inertial.mass or 0.0)
        inertia = (
            np.zeros((3, 3))
            if link.inertial.inertia is None
            else np.asarray(link.inertial.inertia, dtype=float)
        )
        if mass < 0.0:
            raise RobotError(
                f"{name} has a negative mass ({mass:g} kg); its inertia is used (links.mass = {mode!r}), "
                "a mass must be >= 0"
            )
        scale = float(np.abs(inertia).max(initial=0.0))
        if scale == 0.0:
            continue
        if float(np.abs(inertia - inertia.T).max()) > _INERTIA_SLACK * scale:
            raise RobotError(f"{name} has a non-symmetric inertia {_matrix_text(inertia)}")
        moments = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
        if mass == 0.0 or moments[0] < -_INERTIA_SLACK * scale:
            what = "no mass" if mass == 0.0 else "principal moments " + ", ".join(f"{m:.4g}" for m in moments)
            raise RobotError(
                f"{name} has an inertia {_matrix_text(inertia)} that is not positive semi-definite ({what}); "
                f"its inertia is used (links.mass = {mode!r}): fix the <inertia> of the link"
            )
        if moments[0] + moments[1] < (1.0 - TRIANGLE_SLACK) * moments[2]:
            raise RobotError(
                f"{name} has principal moments {moments[0]:.4g}, {moments[1]:.4g}, {moments[2]:.4g} kg m^2 "
                "that violate the triangle inequality (I1 + I2 >= I3 within 10 %: no body has them); its "
                f"inertia is used (links.mass = {mode!r}): fix the <inertia> of the link"
            )


def check_chain(urdf: Any, where: str, end_frame: str) -> None:
    """Refuse a mimic joint left on the chain, or more than ``MAX_CHAIN_JOINTS`` moving joints.

    Call after :func:`freeze_off_chain`: the joints still moving are the chain's. A mimic joint
    follows another (q = multiplier q_other + offset); flexpin would treat it as independent and its
    IK would break that law, so it is refused (mimic joints off the chain are welded with the rest).
    When ``end_frame`` is neither a link nor a joint of the description nothing was welded, and only
    the count is checked (the unknown frame is reported once the model is built).

    Raises:
        RobotError: Naming the joint and the joint it mimics.
    """
    moving = [j for j in urdf.robot.joints if j.type != "fixed"]
    known = end_frame in {li.name for li in urdf.robot.links} | {j.name for j in urdf.robot.joints}
    for joint in moving if known else ():
        if joint.mimic is not None:
            raise RobotError(
                f"{where}: joint {joint.name!r} mimics joint {joint.mimic.joint!r} and lies on the chain "
                "to robot.end_frame: flexpin does not follow the mimic law (it would move the joint "
                "independently); make the joint fixed or remove its <mimic>"
            )
    if len(moving) > MAX_CHAIN_JOINTS:
        raise RobotError(
            f"{where}: the chain to robot.end_frame has {len(moving)} moving joints; flexpin handles at "
            f"most {MAX_CHAIN_JOINTS} (the rigid-body data grows with the cube of their number)"
        )


def _joint_with_child_frame(urdf: Any, link: str, frame: str) -> Any:
    for joint in urdf.robot.joints:
        if joint.parent == link and (joint.name == frame or joint.child == frame):
            return joint
    return None


def set_beam_length(
    urdf: Any,
    link: str,
    child_joint: str | None,
    end_frame: str,
    start_in_link: NDArray[np.float64],
    end_in_link: NDArray[np.float64],
    length_m: float,
    mass_mode: str,
) -> None:
    """Move the beam end of ``link`` along its axis to ``length_m`` (in place).

    The downstream joint (or, for the last link, the fixed joint of the end frame) moves to
    ``start + length e``. Mode ``urdf`` keeps the mass and stretches the inertial along ``e``
    (CoM and second moments, ``Sigma' = S Sigma S``, ``S = 1 + (k - 1) e e^T``); mode ``section``
    rebuilds it later anyway.
    """
    old = float(np.linalg.norm(end_in_link - start_in_link))
    e = (end_in_link - start_in_link) / old
    if child_joint is not None:
        joint = next(j for j in urdf.robot.joints if j.name == child_joint)
    else:
        joint = _joint_with_child_frame(urdf, link, end_frame)
        if joint is None:
            raise StudyError(
                f"geometry.link_lengths_m.{link}: the end frame {end_frame!r} "
                f"is not a fixed child of {link!r}",
                key=f"geometry.link_lengths_m.{link}",
            )
    origin = np.array(joint.origin if joint.origin is not None else np.eye(4), dtype=float)
    origin[:3, 3] = origin[:3, 3] + (length_m - old) * e
    joint.origin = origin
    lk = next(li for li in urdf.robot.links if li.name == link)
    if mass_mode == "urdf" and lk.inertial is not None:
        k = length_m / old
        stretched_inertia(lk.inertial, start_in_link, e, k)


def stretched_inertia(inertial: Any, start: NDArray[np.float64], e: NDArray[np.float64], k: float) -> None:
    """Stretch an inertial by ``k`` along ``e`` from ``start``, keeping the mass (in place)."""
    origin = np.array(inertial.origin if inertial.origin is not None else np.eye(4), dtype=float)
    R, c = origin[:3, :3], origin[:3, 3]
    Ic = R @ np.asarray(inertial.inertia, dtype=float) @ R.T
    S = np.eye(3) + (k - 1.0) * np.outer(e, e)
    sigma = np.trace(Ic) / 2 * np.eye(3) - Ic
    sigma = S @ sigma @ S
    new = np.eye(4)
    new[:3, 3] = start + S @ (c - start)
    inertial.origin = new
    inertial.inertia = np.trace(sigma) * np.eye(3) - sigma


def clear_inertial(urdf: Any, link: str) -> None:
    """Remove the inertial of ``link`` (in place): Pinocchio then gives its body no inertia."""
    next(li for li in urdf.robot.links if li.name == link).inertial = None


def to_xml(urdf: Any) -> str:
    """Write the edited description as a URDF XML string."""
    xml = urdf.write_xml_string()
    return xml.decode() if isinstance(xml, bytes) else str(xml)


def freeze_off_chain(urdf: Any, end_frame: str) -> tuple[str, ...]:
    """Make every moving joint that is not between the root and ``end_frame`` fixed (in place).

    Grippers and other branches beyond or beside the chain (the Panda's two finger joints) are welded
    at their zero position, so the arm is serial. ``end_frame`` is a link or a joint name; if it is
    neither (a frame Pinocchio makes up), nothing is changed.

    Returns:
        The names of the joints made fixed, in URDF order.
    """
    by_child = {j.child: j for j in urdf.robot.joints}
    names = {j.name: j for j in urdf.robot.joints}
    links = {li.name for li in urdf.robot.links}
    link = end_frame if end_frame in links or end_frame not in names else names[end_frame].child
    if link not in links:  # a name shared by a link and a joint is the link (its body frame)
        return ()
    chain: set[str] = set()
    while link in by_child:
        chain.add(by_child[link].name)
        link = by_child[link].parent
    frozen = []
    for joint in urdf.robot.joints:
        if joint.type != "fixed" and joint.name not in chain:
            joint.type, joint.mimic, joint.limit, joint.axis = "fixed", None, None, None
            frozen.append(joint.name)
    return tuple(frozen)


@contextlib.contextmanager
def captured_stderr() -> Iterator[list[str]]:
    """Capture what C++ code writes to file descriptor 2 inside the block (the lines, once it ends).

    urdfdom prints multi-line ``Error: ... at line N in /project/urdfdom/...`` reports there; they are
    kept for the error message instead of reaching the terminal. Python's own ``sys.stderr`` is
    flushed first, so nothing of it is captured by mistake.
    """
    lines: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):  # no descriptor 2 (an embedded interpreter)
        yield lines
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            lines.extend(tmp.read(1 << 16).decode("utf-8", "replace").splitlines())


def _first_error(lines: list[str]) -> str | None:
    """The first ``Error:`` report of urdfdom, on one line."""
    for k, line in enumerate(lines):
        if line.strip().startswith("Error:"):
            text = line.strip()[len("Error:") :].strip()
            if not text and k + 1 < len(lines):
                text = lines[k + 1].strip()
            return " ".join(text.split())
    return None


def build_model(xml: str, where: str) -> Any:
    """The Pinocchio model of a URDF text (``where`` names it in the message of a bad description).

    Raises:
        RobotError: Pinocchio refuses the description, or urdfdom reports an error while reading it
            (its first ``Error:`` line is the message; nothing is printed).
    """
    import pinocchio as pin

    failure: Exception | None = None
    with captured_stderr() as lines:
        try:
            model = pin.buildModelFromXML(xml)
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError on bad descriptions
            failure = exc
    report = _first_error(lines)
    if failure is None and report is None:
        return model
    if report is None:
        text = str(failure).strip()
        report = text.splitlines()[0] if text else type(failure).__name__
    cause = report if len(report) <= 300 else report[:297] + "..."
    raise RobotError(f"Pinocchio cannot build {where!r}: {cause}") from None
