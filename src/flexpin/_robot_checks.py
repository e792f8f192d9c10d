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

__all__ = ["check_topology", "check_end_downstream", "FREE_BASE_TYPES"]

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


def check_end_downstream(model: Any, end_frame_id: int, flexible: Sequence[tuple[str, int]]) -> None:
    """Refuse an end frame that lies upstream of a flexible link.

    Args:
        model: The Pinocchio model.
        end_frame_id: Index of the study's end frame.
        flexible: (link name, Pinocchio joint id carrying it) of the flexible links.

    Raises:
        StudyError: The end frame's joint precedes a flexible link's joint (key ``robot.end_frame``).
    """
    frame = model.frames[end_frame_id]
    jid = int(frame.parentJoint)
    for name, link_joint in flexible:
        if link_joint > jid:
            raise StudyError(
                f"robot.end_frame {frame.name!r} (on joint {model.names[jid]!r}) is not downstream of the "
                f"flexible link {name!r} (on joint {model.names[link_joint]!r}): name a frame on or "
                "beyond the last flexible link, or drop that link from links.flexible",
                key="robot.end_frame",
            )
