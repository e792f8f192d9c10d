"""Robot descriptions flexpin cannot use, refused with a message before Pinocchio sees them.

flexpin analyses a serial open chain fixed to the world: every link has at most one parent joint
(a link with two is a closed kinematic loop), the root is clamped (no ``floating`` or ``planar``
joint), and the end frame lies on or beyond the last flexible link (the path it follows must be
carried by the beams whose bending is computed).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from flexpin.errors import RobotError, StudyError

__all__ = ["check_topology", "check_flexible_on_chain", "FREE_BASE_TYPES"]

#: URDF joint types that leave the base free (not supported: the base is clamped in the FE model).
FREE_BASE_TYPES = ("floating", "planar")


def check_topology(urdf: Any, where: str) -> None:
    """Refuse closed loops, free (floating/planar) joints and joints that name missing links.

    Args:
        urdf: A ``yourdfpy.URDF`` (only ``robot.links`` and ``robot.joints`` are read).
        where: The URDF file, for the message.

    Raises:
        RobotError: The description is not a serial open chain on a fixed base.
    """
    links = {li.name for li in urdf.robot.links}
    parents: dict[str, list[str]] = {}
    for j in urdf.robot.joints:
        for role in ("parent", "child"):
            name = getattr(j, role)
            if name not in links:
                raise RobotError(
                    f"{where}: joint {j.name!r} names {role} link {name!r}, which is not defined"
                )
        if j.type in FREE_BASE_TYPES:
            raise RobotError(
                f"{where}: joint {j.name!r} is {j.type!r}: a floating (free) base is not supported; "
                "flexpin clamps the base to the world (remove the joint or make it fixed)"
            )
        parents.setdefault(j.child, []).append(j.name)
    for child, joints in parents.items():
        if len(joints) > 1:
            raise RobotError(
                f"{where}: link {child!r} is the child of joints {', '.join(map(repr, joints))}: a closed "
                "kinematic loop is not supported; flexpin needs a serial open chain"
            )


def check_flexible_on_chain(urdf: Any, end_frame: str, flexible: Sequence[str]) -> None:
    """Refuse a flexible link that is not on the chain from the root to the end frame.

    Joints off that chain are welded (``_urdf_edit.freeze_off_chain``), so a flexible link beyond or
    beside the end frame would silently become a rigid appendage; say so instead.

    Args:
        urdf: A ``yourdfpy.URDF`` before the off-chain joints are frozen.
        end_frame: The study's end frame (a link or joint name; other names are checked later).
        flexible: The link names of ``links.flexible`` (unknown names are reported later).

    Raises:
        StudyError: A named flexible link is not upstream of the end frame (key ``robot.end_frame``).
    """
    by_child = {j.child: j for j in urdf.robot.joints}
    joints = {j.name: j for j in urdf.robot.joints}
    links = {li.name for li in urdf.robot.links}
    link = joints[end_frame].child if end_frame in joints else end_frame
    if link not in links:
        return
    chain = {link}
    while link in by_child:
        link = by_child[link].parent
        chain.add(link)
    for name in flexible:
        if name in links and name not in chain:
            raise StudyError(
                f"robot.end_frame {end_frame!r} is not downstream of the flexible link {name!r}: name a "
                "frame on or beyond the last flexible link, or drop that link from links.flexible",
                key="robot.end_frame",
            )
