"""The whole analysis of a study: ``analyze(study) -> Result`` (the fields of the result file contract).

This half runs the rigid stages (arm, task path, IK, RNEA); the flexible fields stay ``None`` until the
FE stages fill them, and :meth:`Result.to_json_dict` leaves ``None`` fields out.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.dynamics import RigidMotion, rigid_motion
from flexpin.kinematics import solve_ik
from flexpin.robot import ArmModel, build_arm
from flexpin.study import Study
from flexpin.trajectory import TaskPath, sample_path

__all__ = ["Result", "analyze", "SCHEMA", "resolved_study"]

SCHEMA = "flexpin.result/1"
#: Fields kept on the Result for later stages but not written to the result file.
_INTERNAL = ("arm", "path", "rigid")


def _ro(x: Any) -> NDArray[np.float64]:
    a = np.array(x, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Result:
    """The result of a study (design.md section 4); flexible fields are ``None`` until filled."""

    study: dict[str, Any]
    time_s: NDArray[np.float64]
    joint_names: tuple[str, ...]
    q_rad: NDArray[np.float64]
    v_rad_s: NDArray[np.float64]
    a_rad_s2: NDArray[np.float64]
    tau_nm: NDArray[np.float64]
    joint_wrench: dict[str, NDArray[np.float64]]
    rigid_path_m: NDArray[np.float64]
    equilibrium_residual: float
    timing_s: dict[str, float]
    schema: str = SCHEMA
    flexible_path_m: NDArray[np.float64] | None = None
    deflection_m: NDArray[np.float64] | None = None
    deviation_m: NDArray[np.float64] | None = None
    max_abs_deviation_m: float | None = None
    rms_deviation_m: float | None = None
    arm_frequencies_hz: NDArray[np.float64] | None = None
    links: dict[str, dict[str, float]] | None = None
    warnings: tuple[str, ...] = ()
    arm: ArmModel | None = field(default=None, repr=False, compare=False)
    path: TaskPath | None = field(default=None, repr=False, compare=False)
    rigid: RigidMotion | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = np.shape(self.time_s)[0]
        nv = len(self.joint_names)
        for name, cols in (
            ("q_rad", None),
            ("v_rad_s", nv),
            ("a_rad_s2", nv),
            ("tau_nm", nv),
            ("rigid_path_m", 3),
        ):
            arr = _ro(getattr(self, name))
            if arr.ndim != 2 or arr.shape[0] != n or (cols is not None and arr.shape[1] != cols):
                raise ValueError(f"Result.{name}: expected ({n}, {cols or 'nq'}), got {arr.shape}")
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "time_s", _ro(self.time_s))
        object.__setattr__(self, "joint_wrench", {k: _ro(v) for k, v in self.joint_wrench.items()})

    def to_json_dict(self) -> dict[str, Any]:
        """The result file's object: contract keys in a stable order, ``None`` fields left out."""
        out: dict[str, Any] = {"schema": self.schema}
        for f in fields(self):
            if f.name in _INTERNAL or f.name == "schema":
                continue
            value = getattr(self, f.name)
            if value is not None:
                out[f.name] = list(value) if isinstance(value, tuple) else value
        return out

    def __repr__(self) -> str:
        return (
            f"Result(samples={self.time_s.size}, joints={list(self.joint_names)}, "
            f"equilibrium_residual={self.equilibrium_residual:.2g})"
        )


def resolved_study(study: Study, arm: ArmModel) -> dict[str, Any]:
    """``study.raw`` with the robot-dependent defaults filled: flexible links and initial q."""
    import pinocchio as pin

    raw = study.resolved()
    raw["links"] = {
        "flexible": [b.name for b in arm.beams],
        **{k: v for k, v in raw["links"].items() if k != "flexible"},
    }
    if "initial_q_rad" not in raw["robot"]:
        raw["robot"]["initial_q_rad"] = [float(x) for x in pin.neutral(arm.model)]
    return raw


def analyze(study: Study, n_samples: int | None = None) -> Result:
    """Run the rigid stages of a study.

    Args:
        study: The validated study.
        n_samples: Samples per period (default: ``study.trajectory.samples``).

    Returns:
        The result with the rigid fields filled.
    """
    timing: dict[str, float] = {}
    t0 = time.perf_counter()
    arm = build_arm(study)
    timing["robot"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    path = sample_path(study.trajectory, study.payload, n_samples or study.trajectory.samples)
    timing["trajectory"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    joints = solve_ik(arm, path, study.ik, study.initial_q_rad)
    timing["kinematics"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    rigid = rigid_motion(arm, path, joints)
    timing["dynamics"] = time.perf_counter() - t0
    names = arm.joint_names
    return Result(
        study=resolved_study(study, arm),
        time_s=path.time_s,
        joint_names=names,
        q_rad=rigid.q,
        v_rad_s=rigid.v,
        a_rad_s2=rigid.a,
        tau_nm=rigid.tau,
        joint_wrench={name: rigid.wrench_in_joint[:, i + 1] for i, name in enumerate(names)},
        rigid_path_m=rigid.end_position_m,
        equilibrium_residual=rigid.equilibrium_residual,
        timing_s=timing,
        arm=arm,
        path=path,
        rigid=rigid,
    )
