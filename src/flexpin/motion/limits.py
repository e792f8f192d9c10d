"""Joint position limits of the model (URDF ``<limit>``): which joints are checked, and the check.

Continuous joints (cos, sin) have no limit; revolute joints whose range spans a full turn or more
(URDF +-2 pi, the seed arm, a spinning arm) are not checked: every orientation is in range up to a
whole turn.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.errors import Unreachable

__all__ = ["limited_joints", "beyond_limits", "check_limits", "LIMIT_TOLERANCE_RAD"]

#: A joint may pass its limit by this much (round-off of the IK) [rad or m].
LIMIT_TOLERANCE_RAD = 1e-9


def limited_joints(model: Any) -> list[tuple[int, int, float, float]]:
    """(joint, q index, lower, upper) of every joint whose position limits are checked."""
    out = []
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nq != 1:  # a joint without one angle or length
            continue
        i = joint.idx_q
        lo, hi = float(lower[i]), float(upper[i])
        if joint.shortname().startswith("JointModelR") and hi - lo >= 2 * np.pi - 1e-3:
            continue
        out.append((j, i, lo, hi))
    return out


def beyond_limits(model: Any, Q: NDArray[np.float64]) -> NDArray[np.bool_]:
    """(n,) whether each configuration of ``Q`` (n, nq) leaves a checked limit."""
    bad = np.zeros(len(Q), bool)
    for _, i, lo, hi in limited_joints(model):
        bad |= (Q[:, i] < lo - LIMIT_TOLERANCE_RAD) | (Q[:, i] > hi + LIMIT_TOLERANCE_RAD)
    return bad


def check_limits(model: Any, q: NDArray[np.float64], k: int, x: NDArray[np.float64]) -> None:
    """Raise :class:`Unreachable` naming the joint, sample and limit if ``q`` leaves a checked limit.

    Args:
        model: The ``pin.Model``.
        q: The configuration at sample ``k``.
        k: The sample.
        x: The path point there [m] (for the message).
    """
    for j, i, lo, hi in limited_joints(model):
        if not (lo - LIMIT_TOLERANCE_RAD <= q[i] <= hi + LIMIT_TOLERANCE_RAD):
            pt = ", ".join(f"{c:.6g}" for c in x)
            raise Unreachable(
                f"sample {k}: the path point ({pt}) m needs joint {model.names[j]!r} at "
                f"{q[i]:.6g} rad, beyond its limit [{lo:.6g}, {hi:.6g}] rad; move the path or change "
                "robot.initial_q_rad (the posture the arm keeps)",
                k,
                x,
            )
