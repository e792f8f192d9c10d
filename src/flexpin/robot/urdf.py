"""yourdfpy edits of a robot description: beam-length changes and uniform-beam inertias.

The user's file is never written: the description is loaded, edited in memory and written to an XML
string that Pinocchio builds the model from.
"""

from __future__ import annotations

import io
import logging
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.errors import RobotError, StudyError

__all__ = [
    "load_urdf",
    "build_model",
    "set_beam_length",
    "clear_inertial",
    "stretched_inertia",
    "to_xml",
    "freeze_off_chain",
]


def load_urdf(data: bytes, where: Path) -> Any:
    """Load the bytes of a URDF with yourdfpy (no meshes, no scene graph).

    Args:
        data: The description's bytes.
        where: Its file, for the messages (mesh paths are not resolved here).

    Raises:
        RobotError: The bytes are not a valid URDF (the XML parser's message names line and column).
    """
    import yourdfpy

    try:
        ET.fromstring(data)
    except ET.ParseError as exc:
        raise RobotError(f"malformed URDF {str(where)!r}: XML error: {exc}") from None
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
    return urdf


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
    link = names[end_frame].child if end_frame in names else end_frame
    if link not in {li.name for li in urdf.robot.links}:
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


def build_model(xml: str, where: str) -> Any:
    """The Pinocchio model of a URDF text (``where`` names it in the message of a bad description)."""
    import pinocchio as pin

    try:
        return pin.buildModelFromXML(xml)
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError on bad descriptions
        raise RobotError(f"Pinocchio cannot build {where!r}: {exc}".splitlines()[0]) from None
