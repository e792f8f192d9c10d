"""Joint coordinates at the edges, and the joint limits a study replaces.

Pinocchio stores a continuous (unbounded revolute) joint as ``(cos theta, sin theta)``: its ``nq`` is
2 while its ``nv`` is 1. flexpin's user-facing configurations (``robot.initial_q_rad``, the result's
``q_rad``, ``flexpin pose --q``) hold one angle per moving joint (``nv`` values) for every joint type;
:func:`q_from_angles` and :func:`angles_from_q` convert at those edges, the cos/sin pair stays inside.
For an arm of revolute and prismatic joints only (``nq == nv``) both are the identity.

``robot.joint_limits_rad`` (``{joint = [lower, upper]}``) replaces the model's position limits of the
named joints (a URDF that ships ``lower = upper = 0``, as the double pendulum does); the arm's notes say
which limits were replaced.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.errors import FrameNotFound, StudyError

__all__ = ["q_from_angles", "angles_from_q", "apply_joint_limits", "is_continuous"]


def is_continuous(joint: Any) -> bool:
    """Whether a Pinocchio joint model is a continuous (unbounded, cos/sin) revolute joint."""
    return bool(joint.nq == 2 and joint.nv == 1)


def q_from_angles(model: Any, angles: Sequence[float] | NDArray[np.float64]) -> NDArray[np.float64]:
    """The Pinocchio configuration (nq,) of one angle (or length) per moving joint (nv values).

    Raises:
        StudyError: ``angles`` does not hold ``nv`` values (key ``robot.initial_q_rad``).
    """
    a = np.asarray(angles, dtype=float).reshape(-1)
    if a.size != model.nv:
        extra = f" (nq = {model.nq} in Pinocchio's cos/sin form)" if model.nq != model.nv else ""
        raise StudyError(
            f"robot.initial_q_rad has {a.size} values, the arm has {model.nv} moving joints{extra}: give one "
            f"angle per joint ({', '.join(model.names[1:])})",
            key="robot.initial_q_rad",
        )
    if model.nq == model.nv:
        return a.copy()
    q = np.empty(model.nq)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        iq, iv = joint.idx_q, joint.idx_v
        if is_continuous(joint):
            q[iq], q[iq + 1] = np.cos(a[iv]), np.sin(a[iv])
        else:
            q[iq : iq + joint.nq] = a[iv : iv + joint.nv]
    return q


def angles_from_q(model: Any, Q: NDArray[np.float64]) -> NDArray[np.float64]:
    """One angle per moving joint, (N, nv), of Pinocchio configurations ``Q`` (N, nq) (or (nq,) -> (nv,)).

    A continuous joint's angle is ``atan2(sin, cos)`` in (-pi, pi], unwrapped along the N samples so a
    joint that turns on keeps a continuous angle.
    """
    Q = np.asarray(Q, dtype=float)
    if model.nq == model.nv:
        return Q.copy()
    single = Q.ndim == 1
    Qs = np.atleast_2d(Q)
    out = np.empty((len(Qs), model.nv))
    for j in range(1, model.njoints):
        joint = model.joints[j]
        iq, iv = joint.idx_q, joint.idx_v
        if is_continuous(joint):
            out[:, iv] = np.unwrap(np.arctan2(Qs[:, iq + 1], Qs[:, iq]))
        else:
            out[:, iv : iv + joint.nv] = Qs[:, iq : iq + joint.nq]
    return out[0] if single else out


def apply_joint_limits(model: Any, limits: Mapping[str, tuple[float, float]]) -> tuple[str, ...]:
    """Replace the position limits of the named joints of ``model`` (in place); the notes to report.

    Raises:
        FrameNotFound: A joint that is not a moving joint of the model (key ``robot.joint_limits_rad``).
        StudyError: A continuous joint (it has no position limit).
    """
    notes = []
    names = list(model.names[1:])
    for name, (lo, hi) in limits.items():
        key = f"robot.joint_limits_rad.{name}"
        if name not in names:
            raise FrameNotFound(name, names, what="joint", key=key)
        joint = model.joints[model.getJointId(name)]
        if is_continuous(joint):
            raise StudyError(f"{key}: joint {name!r} is continuous and has no position limit", key=key)
        i = joint.idx_q
        old = (float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i]))
        lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
        lower[i], upper[i] = lo, hi
        model.lowerPositionLimit, model.upperPositionLimit = lower, upper
        notes.append(
            f"robot.joint_limits_rad: joint {name!r} limited to [{lo:g}, {hi:g}] rad (the model had "
            f"[{old[0]:g}, {old[1]:g}])"
        )
    return tuple(notes)
