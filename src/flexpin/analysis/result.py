"""The result of an analysis: the fields of the result file contract, and what later stages draw from.

Arrays are read-only; ``internal`` fields (``arm``, ``path``, ``rigid``, ``structure``, ``elastic``: at
the structure's samples, every ``stride``-th of which is an output sample; ``steps``) are kept for plots
and animation but not written to the result file.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.base.arrays import readonly
from flexpin.elastic.response import ElasticResponse
from flexpin.elastic.whole_arm import ArmStructure
from flexpin.errors import UsageError
from flexpin.motion.dynamics import RigidMotion
from flexpin.motion.path import TaskPath
from flexpin.robot.model import ArmModel
from flexpin.study.spec import Study

__all__ = ["FlexibleParts", "Result", "SCHEMA", "resolved_study"]

SCHEMA = "flexpin.result/1"
#: Fields kept on the Result for later stages but not written to the result file.
_INTERNAL = ("arm", "path", "rigid", "structure", "elastic", "stride", "steps")


@dataclass(frozen=True)
class FlexibleParts:
    """The parts of a :class:`Result` that figures and the animation need, all present."""

    arm: ArmModel
    path: TaskPath
    structure: ArmStructure
    elastic: ElasticResponse
    flexible_path_m: NDArray[np.float64]
    deviation_m: NDArray[np.float64]


@dataclass(frozen=True)
class Result:
    """The result of a study: the fields of the result file contract (``docs/results.md``)."""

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
    #: The elastic model that ran: ``"planar"`` or ``"spatial"`` (``None``: rigid only).
    model: str | None = None
    #: Why a planar arm ran the spatial model (``None``: it did not, or it was asked to).
    model_reason: str | None = None
    arm: ArmModel | None = field(default=None, repr=False, compare=False)
    path: TaskPath | None = field(default=None, repr=False, compare=False)
    rigid: RigidMotion | None = field(default=None, repr=False, compare=False)
    structure: ArmStructure | None = field(default=None, repr=False, compare=False)
    elastic: ElasticResponse | None = field(default=None, repr=False, compare=False)
    stride: int = field(default=1, repr=False, compare=False)
    steps: int = field(default=0, repr=False, compare=False)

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
            arr = readonly(getattr(self, name))
            if arr.ndim != 2 or arr.shape[0] != n or (cols is not None and arr.shape[1] != cols):
                raise ValueError(f"Result.{name}: expected ({n}, {cols or 'nq'}), got {arr.shape}")
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "time_s", readonly(self.time_s))
        object.__setattr__(self, "joint_wrench", {k: readonly(v) for k, v in self.joint_wrench.items()})

    def flexible_parts(self, use: str) -> FlexibleParts:
        """The flexible parts; :class:`flexpin.errors.UsageError` naming ``use`` for a rigid-only result."""
        parts = (self.arm, self.path, self.structure, self.elastic, self.flexible_path_m, self.deviation_m)
        if any(p is None for p in parts):
            raise UsageError(f"{use}: the result is rigid-only (analyze_rigid); this needs its flexible part")
        return FlexibleParts(*parts)  # type: ignore[arg-type]  # checked just above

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
