"""Joint wrenches of a result as Pinocchio ``pin.Force`` objects.

``Result.joint_wrench[joint]`` holds, per sample, ``(fx, fy, fz, mx, my, mz)``: Pinocchio's ``data.f[i]``,
the wrench the parent exerts on the subtree of joint i, in the joint frame. ``pin.Force(v)`` keeps that
(linear, angular) order, so ``f.linear`` [N] and ``f.angular`` [N m] read back the same numbers.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from flexpin.errors import FrameNotFound, UsageError

__all__ = ["joint_wrench_force", "joint_wrench_forces"]


def _table(result: Any) -> Mapping[str, Any]:
    if isinstance(result, Mapping):
        return result.get("joint_wrench", result)  # a result-file dict, or the joint_wrench table itself
    return result.joint_wrench


def joint_wrench_forces(result: Any, joint: str) -> list[Any]:
    """The wrench through ``joint`` at every sample, as ``pin.Force`` (joint frame).

    Args:
        result: A :class:`flexpin.Result`, a result-file dict, or a ``{joint: (N, 6)}`` mapping.
        joint: Joint name.

    Returns:
        N ``pin.Force`` objects.

    Raises:
        FrameNotFound: No such joint in the result.
    """
    import pinocchio as pin

    table = _table(result)
    if joint not in table:
        raise FrameNotFound(joint, list(table), what="joint")
    rows = np.asarray(table[joint], dtype=float)
    return [pin.Force(np.array(r)) for r in rows]


def joint_wrench_force(result: Any, joint: str, sample: int = 0) -> Any:
    """The wrench through ``joint`` at one sample, as a ``pin.Force`` (joint frame, [N] and [N m]).

    Raises:
        FrameNotFound: No such joint. UsageError: ``sample`` out of range.
    """
    forces = joint_wrench_forces(result, joint)
    if not -len(forces) <= sample < len(forces):
        raise UsageError(f"joint_wrench_force: sample {sample} is outside 0..{len(forces) - 1}", key="sample")
    return forces[sample]
