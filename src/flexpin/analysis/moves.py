"""What a move from rest adds to the analysis: the study of a given motion, the rest state, the metrics.

A move starts at rest in static equilibrium at its first pose (under gravity and the payload force at
rest; undeformed without them) and is marched in time. Its vibration is measured about the static
deflection of the final pose (zero without gravity and payload force): the residual vibration is the
largest distance from it after the move ends, and the move has settled when that distance stays below
``analysis.settle_tolerance_m`` to the end of the hold.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.errors import UsageError
from flexpin.motion.ik import JointMotion
from flexpin.motion.moves import JointTrajectory
from flexpin.motion.path import TaskPath, payload_force
from flexpin.study.spec import Study, TrajectorySpec

__all__ = ["MoveMetrics", "move_metrics", "rest_joint_motion", "rest_path", "rigid_joints", "with_motion"]

FloatArray = NDArray[np.float64]


def with_motion(study: Study, spec: TrajectorySpec, motion: JointTrajectory) -> Study:
    """The study with its trajectory replaced by a given joint motion (recorded in the resolved study).

    Raises:
        UsageError: A move from rest with ``analysis.method = 'periodic'`` (a move is not a cycle).
    """
    if spec.from_rest and study.analysis.method == "periodic":
        raise UsageError(
            "analyze(motion=...): the study's analysis.method is 'periodic', but a JointTrajectory without "
            "periodic=True is a move from rest: load the study with analysis.method = 'transient' (or "
            "'quasistatic'), e.g. flexpin.with_overrides(study, {'analysis.method': 'transient'})"
        )
    raw = study.resolved()
    table: dict[str, Any] = {"kind": "joint_array", "periodic": motion.periodic, "samples": spec.samples}
    if not motion.periodic:
        table.update(hold_s=float(motion.hold_s), output_step_s=float(motion.output_step_s))
    raw["trajectory"] = table
    return replace(study, trajectory=spec, raw=raw)


def rigid_joints(rigid: Any) -> JointMotion:
    """The joint motion of a :class:`~flexpin.motion.dynamics.RigidMotion`."""
    return JointMotion(rigid.time_s, rigid.q, rigid.v, rigid.a, np.zeros(rigid.time_s.size, dtype=np.int64))


def rest_joint_motion(joints: JointMotion) -> JointMotion:
    """The first pose of a joint motion, at rest (zero rates and accelerations)."""
    q = joints.q[:1]
    zeros = np.zeros((1, joints.v.shape[1]))
    return JointMotion(joints.time_s[:1], q, zeros, zeros, np.zeros(1, dtype=np.int64))


def rest_path(path: TaskPath, payload: Any) -> TaskPath:
    """The first sample of a path, at rest: the payload force it exerts without motion."""
    first = path.take(slice(0, 1))
    zeros = np.zeros((1, 3))
    F, M = payload_force(payload, zeros, 1.0)
    return replace(first, velocity_m_s=zeros, acceleration_m_s2=zeros, payload_force_n=F, payload_moment_nm=M)


@dataclass(frozen=True)
class MoveMetrics:
    """The headline numbers of a move from rest (SI units).

    Attributes:
        move_end_s: When the last move ends [s].
        max_deflection_during_move_m: Largest |deflection| for t <= move end [m].
        residual_vibration_m: Largest distance of the deflection from the final static one after the
            move end [m] (0 without samples after it).
        settling_time_s: Time after the move end until that distance stays below the tolerance [s];
            ``None`` when it does not settle within the hold.
        static_end_deflection_m: (3,) the final pose's static deflection [m].
    """

    move_end_s: float
    max_deflection_during_move_m: float
    residual_vibration_m: float
    settling_time_s: float | None
    static_end_deflection_m: FloatArray


def move_metrics(
    time_s: FloatArray,
    deflection_m: FloatArray,
    static_end_m: FloatArray,
    move_end_s: float,
    tolerance_m: float,
) -> MoveMetrics:
    """The largest deflection during the move, the residual vibration and the settling time.

    Args:
        time_s: (N,) the output instants [s].
        deflection_m: (N, 3) the end point's elastic deflection [m].
        static_end_m: (3,) the static deflection at the final pose [m].
        move_end_s: When the move ends [s].
        tolerance_m: The settle band [m].
    """
    size = np.linalg.norm(deflection_m, axis=1)
    eps = 1e-9 * max(1.0, float(time_s[-1]))
    during = time_s <= move_end_s + eps
    after = ~during
    ring = np.linalg.norm(deflection_m[after] - static_end_m, axis=1)
    settle: float | None = None if not ring.size else 0.0
    if ring.size:
        above = np.flatnonzero(ring >= tolerance_m)
        if above.size and above[-1] == ring.size - 1:
            settle = None
        elif above.size:
            settle = float(time_s[after][above[-1] + 1] - move_end_s)
    return MoveMetrics(
        move_end_s=float(move_end_s),
        max_deflection_during_move_m=float(size[during].max()),
        residual_vibration_m=float(ring.max()) if ring.size else 0.0,
        settling_time_s=settle,
        static_end_deflection_m=np.asarray(static_end_m, dtype=float),
    )
