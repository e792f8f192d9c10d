"""Where each link's beam lies: the segment from its joint's origin to its child joint (or the end frame).

Only the Pinocchio model is read, so the same code serves arms built from a URDF and from a user's
``pin.Model``. A link that moves is a Pinocchio ``BODY`` frame on a moving joint; its segment runs from
the link frame's origin to the origin of its child joint (a moving joint whose parent frame is the
link), else to the end frame if it rides on the same joint, else it has zero length (the link stays a
rigid body). A study's ``from_frame`` / ``to_frame`` replace either end by a frame of the same body.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.base.arrays import readonly
from flexpin.errors import FrameNotFound, RobotError, StudyError

__all__ = ["LinkSegment", "link_segments", "beam_rotation", "ZERO_LENGTH_M"]

#: Segments shorter than this [m] have no beam.
ZERO_LENGTH_M = 1e-12


@dataclass(frozen=True)
class LinkSegment:
    """The beam segment of one moving link, in the frame of its joint.

    Attributes:
        name: The link.
        joint_id: The Pinocchio joint whose body carries it.
        child_joint: The moving joint at the segment's end, or ``None`` (the end frame, or nothing).
        child_joint_id: Its Pinocchio index, or ``None``.
        start_in_joint_m: (3,) the segment's start [m].
        end_in_joint_m: (3,) its end [m].
        link_in_joint: (4, 4) the placement of the link frame in the joint frame.
        on_joint: Whether the link is the body of its joint (not welded to another link).
    """

    name: str
    joint_id: int
    child_joint: str | None
    child_joint_id: int | None
    start_in_joint_m: NDArray[np.float64]
    end_in_joint_m: NDArray[np.float64]
    link_in_joint: NDArray[np.float64]
    on_joint: bool

    def __post_init__(self) -> None:
        for name, shape in (("start_in_joint_m", (3,)), ("end_in_joint_m", (3,)), ("link_in_joint", (4, 4))):
            object.__setattr__(self, name, readonly(getattr(self, name), shape, f"LinkSegment.{name}"))

    @property
    def length_m(self) -> float:
        """The segment's length [m]."""
        return float(np.linalg.norm(self.end_in_joint_m - self.start_in_joint_m))

    @property
    def rotation_beam_in_joint(self) -> NDArray[np.float64]:
        """(3, 3) the beam frame in the joint frame: x along the segment, y and z from the link frame."""
        return beam_rotation(self.end_in_joint_m - self.start_in_joint_m, self.link_in_joint[:3, :3])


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


def link_segments(
    model: Any, end_frame_id: int, frames: Mapping[str, tuple[str | None, str | None]]
) -> dict[str, LinkSegment]:
    """The segment of every link that moves, by link name (see the module docstring).

    Args:
        model: The ``pin.Model``.
        end_frame_id: The end frame's index.
        frames: Per link, ``(from_frame, to_frame)`` replacing the segment's ends (``None``: kept).

    Raises:
        RobotError: A link has more than one moving child joint (not a serial arm).
        FrameNotFound: A ``from_frame`` / ``to_frame`` that is not in the model.
        StudyError: One that is not on the link's body.
    """
    import pinocchio as pin

    out: dict[str, LinkSegment] = {}
    all_frames = model.frames
    hanging = _joints_on_joint_bodies(model)
    for fid, frame in enumerate(all_frames):
        if frame.type != pin.FrameType.BODY or frame.parentJoint == 0:
            continue  # only moving links; links fixed to the world are the clamped base
        jid = frame.parentJoint
        kids = [
            f.name
            for f in all_frames
            if f.type == pin.FrameType.JOINT and f.parentFrame == fid and model.getJointId(f.name) != jid
        ]
        on_joint = all_frames[frame.parentFrame].type == pin.FrameType.JOINT
        if not kids and on_joint:
            kids = list(hanging.get(int(jid), ()))
        if len(kids) > 1:
            raise RobotError(
                f"link {frame.name!r} has {len(kids)} moving child joints: flexpin needs a serial arm"
            )
        start = np.array(frame.placement.translation)
        child, child_id = (kids[0], int(model.getJointId(kids[0]))) if kids else (None, None)
        if child_id is not None:
            end = np.array(model.jointPlacements[child_id].translation)
        elif all_frames[end_frame_id].parentJoint == jid:
            end = np.array(all_frames[end_frame_id].placement.translation)
        else:
            end = start.copy()
        start, end = _overridden_ends(
            model, frame.name, jid, frames.get(frame.name, (None, None)), start, end
        )
        out[frame.name] = LinkSegment(
            frame.name,
            int(jid),
            child,
            child_id,
            start,
            end,
            np.asarray(frame.placement.homogeneous),
            on_joint,
        )
    return out


def _joints_on_joint_bodies(model: Any) -> dict[int, tuple[str, ...]]:
    """Per joint, the child joints that hang on its body itself rather than on one of its link frames.

    A URDF model hangs every joint frame on a link's ``BODY`` frame (``frame.parentFrame``). A model
    built in code (``pin.buildSampleModelManipulator``, ``model.addJoint``) hangs it on the parent
    joint's frame: the joint topology (``model.parents``) then says where the child joint is, and the
    links that sit on the parent joint itself (their ``parentFrame`` is its joint frame) carry it.
    """
    import pinocchio as pin

    out: dict[int, list[str]] = {}
    for child in range(1, model.njoints):
        parent = int(model.parents[child])
        if parent == 0 or not model.existFrame(model.names[child], pin.JOINT):
            continue
        frame = model.frames[model.getFrameId(model.names[child], pin.JOINT)]
        holder = model.frames[frame.parentFrame]
        if holder.type != pin.FrameType.BODY or holder.parentJoint != parent:
            out.setdefault(parent, []).append(model.names[child])
    return {j: tuple(names) for j, names in out.items()}


def _overridden_ends(
    model: Any,
    link: str,
    joint_id: int,
    ends: tuple[str | None, str | None],
    start: NDArray[np.float64],
    end: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The segment's ends after ``links.<link>.from_frame`` / ``to_frame`` (frames on the link's body)."""
    import pinocchio as pin

    out = [start, end]
    for k, (key, name) in enumerate(zip(("from_frame", "to_frame"), ends, strict=True)):
        if name is None:
            continue
        where = f"links.{link}.{key}"
        ids = [i for i, f in enumerate(model.frames) if f.name == name]
        if not ids:
            raise FrameNotFound(name, [f.name for f in model.frames], key=where)
        bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
        f = model.frames[(bodies or ids)[0]]  # a link named as a joint: its body frame
        if f.parentJoint != joint_id:
            raise StudyError(f"{where}: frame {name!r} is not on the body of {link!r}", key=where)
        out[k] = np.array(f.placement.translation)  # a child joint (if any) stays attached
    return out[0], out[1]
