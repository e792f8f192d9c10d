"""yourdfpy edits of a robot description: beam-length changes and uniform-beam inertias.

The user's file is never written: the description is loaded, edited in memory and written to an XML
string that Pinocchio builds the model from.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.errors import RobotError, StudyError

__all__ = [
    "load_urdf",
    "set_beam_length",
    "clear_inertial",
    "beam_rotation",
    "stretched_inertia",
    "to_xml",
    "freeze_off_chain",
]


def load_urdf(path: Path) -> Any:
    """Load a URDF with yourdfpy (no meshes, no scene graph).

    Raises:
        RobotError: The file is missing or not a valid URDF.
    """
    import yourdfpy

    if not path.is_file():
        raise RobotError(f"URDF file {str(path)!r} does not exist")
    import logging
    import xml.etree.ElementTree as ET

    try:
        ET.parse(path)  # the XML parser's message names line and column
    except ET.ParseError as exc:
        raise RobotError(f"malformed URDF {str(path)!r}: XML error: {exc}") from None
    except OSError as exc:
        raise RobotError(f"URDF file {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    log = logging.getLogger("yourdfpy")
    level = log.level
    log.setLevel(logging.CRITICAL)  # its parse errors become our one-line RobotError, not log noise
    try:
        urdf = yourdfpy.URDF.load(
            str(path), build_scene_graph=False, load_meshes=False, build_collision_scene_graph=False
        )
    except Exception as exc:  # yourdfpy/lxml raise many types on malformed files
        raise RobotError(
            f"malformed URDF {str(path)!r}: {type(exc).__name__}: {exc}".splitlines()[0]
        ) from None
    finally:
        log.setLevel(level)
    if urdf.robot is None or not urdf.robot.links:
        raise RobotError(f"malformed URDF {str(path)!r}: no links")
    return urdf


def beam_rotation(axis: NDArray[np.float64], frame: NDArray[np.float64]) -> NDArray[np.float64]:
    """Beam frame: x along ``axis``; y, z completed from the columns of ``frame`` (Gram-Schmidt).

    Args:
        axis: (3,) segment direction.
        frame: (3, 3) columns of the link frame, in the same coordinates as ``axis``.

    Returns:
        (3, 3) rotation whose columns are the beam x, y, z.
    """
    x = axis / np.linalg.norm(axis)
    y0 = frame[:, 1] - np.dot(frame[:, 1], x) * x
    if np.linalg.norm(y0) > 1e-6:
        y = y0 / np.linalg.norm(y0)
        return np.column_stack([x, y, np.cross(x, y)])
    z0 = frame[:, 2] - np.dot(frame[:, 2], x) * x
    z = z0 / np.linalg.norm(z0)
    return np.column_stack([x, np.cross(z, x), z])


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
