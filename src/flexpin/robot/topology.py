"""What flexpin can analyse: a serial open chain fixed to the world; descriptions outside it are refused.

Every link has at most one parent joint (a link with two is a closed kinematic loop), the root is
clamped (no ``floating`` or ``planar`` joint), every moving joint has one degree of freedom, and the end
frame lies on or beyond the last flexible link (the path it follows must be carried by the beams whose
bending is computed). The URDF checks run before Pinocchio sees the description; the model checks on
the Pinocchio model (from a URDF or a user's).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.errors import FrameNotFound, RobotError, StudyError
from flexpin.robot.segments import ZERO_LENGTH_M, LinkSegment

__all__ = [
    "check_topology",
    "check_flexible_on_chain",
    "check_serial",
    "end_frame_id",
    "resolve_frame",
    "plane_normal",
    "select_flexible",
    "FREE_BASE_TYPES",
]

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

    Joints off that chain are welded (:func:`flexpin.robot.urdf.freeze_off_chain`), so a flexible link
    beyond or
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
    link = end_frame if end_frame in links or end_frame not in joints else joints[end_frame].child
    if link not in links:  # a name shared by a link and a joint is the link (its body frame)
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


def check_serial(model: Any, where: str) -> None:
    """Refuse a Pinocchio model that is not a chain of 1-dof joints (or has no moving joint)."""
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


def resolve_frame(model: Any, name: str, key: str = "robot.end_frame") -> tuple[int, str | None]:
    """The index of the frame ``name``, and a note when the name is ambiguous.

    A URDF may give a link and a joint the same name (the Unitree Z1's ``gripperStator``): Pinocchio
    then has two frames of that name. The link's body frame is taken (it is where the link's child
    joint and any tool hang; a fixed joint's frame and its child link's body frame coincide) and the
    note says so.

    Raises:
        FrameNotFound: No frame has that name (naming ``key``).
    """
    import pinocchio as pin

    ids = [i for i, f in enumerate(model.frames) if f.name == name]
    if not ids:
        raise FrameNotFound(name, [f.name for f in model.frames if f.name != "universe"], key=key)
    if len(ids) == 1:
        return ids[0], None
    bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
    chosen = bodies[0] if bodies else ids[0]
    kinds = ", ".join(str(model.frames[i].type).split(".")[-1] for i in ids)
    note = (
        f"{key} {name!r} names {len(ids)} frames of the model ({kinds}); flexpin uses the "
        f"{str(model.frames[chosen].type).split('.')[-1]} frame (the link's own frame)"
    )
    return chosen, note


def end_frame_id(model: Any, name: str) -> int:
    """The index of the end frame ``name`` (key ``robot.end_frame`` when it is unknown).

    A name shared by a link and a joint resolves to the link's body frame (:func:`resolve_frame`).
    """
    return resolve_frame(model, name)[0]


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


def select_flexible(
    flexible: Sequence[str] | None, end_frame: str, segments: Mapping[str, LinkSegment]
) -> tuple[list[str], tuple[str, ...]]:
    """The flexible links root to tip, and the moving links with zero-length segments.

    Args:
        flexible: The study's ``links.flexible``, or ``None`` (every link on a joint with a beam).
        end_frame: The study's end frame (for the message).
        segments: Every moving link's segment.

    Raises:
        StudyError: A named link has no beam, or two flexible links ride on one joint.
    """
    on_joint = [k for k, seg in segments.items() if seg.on_joint]
    if flexible is None:  # per joint, the last link with a beam (a model built in code: its arm link)
        last = {segments[k].joint_id: k for k in on_joint if segments[k].length_m > ZERO_LENGTH_M}
        chosen = list(last.values())
    else:
        chosen = list(flexible)
        for k in chosen:
            if k not in segments or segments[k].length_m <= ZERO_LENGTH_M:
                raise StudyError(
                    f"links.flexible: link {k!r} has no beam (zero-length segment from its joint to its "
                    f"child joint or to robot.end_frame {end_frame!r})",
                    "links.flexible",
                )
    chosen.sort(key=lambda k: segments[k].joint_id)
    if len({segments[k].joint_id for k in chosen}) != len(chosen):
        raise StudyError("links.flexible: two flexible links ride on the same joint", key="links.flexible")
    return chosen, tuple(k for k in on_joint if segments[k].length_m <= ZERO_LENGTH_M)
