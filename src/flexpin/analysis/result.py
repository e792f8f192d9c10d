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

from flexpin.analysis.table import seed_table
from flexpin.base.arrays import readonly
from flexpin.elastic.response import ElasticResponse
from flexpin.elastic.whole_arm import ArmStructure
from flexpin.errors import UsageError
from flexpin.motion.dynamics import RigidMotion
from flexpin.motion.path import TaskPath
from flexpin.robot.joints import angles_from_q
from flexpin.robot.model import ArmModel
from flexpin.study.spec import Study

__all__ = ["FlexibleParts", "Result", "SCHEMA", "resolved_study"]

SCHEMA = "flexpin.result/1"
#: Fields kept on the Result for later stages but not written to the result file.
_INTERNAL = ("arm", "path", "rigid", "structure", "elastic", "stride", "steps")
#: A move's metrics that are written as null when unknown (no sample after the move, or no settling).
_MOVE_NULLABLE = ("settling_time_s", "residual_vibration_m")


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
    max_abs_deflection_m: float | None = None
    flexible_path_m: NDArray[np.float64] | None = None
    deflection_m: NDArray[np.float64] | None = None
    deflection_path_m: NDArray[np.float64] | None = None
    end_rotation_rad: NDArray[np.float64] | None = None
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
    #: ``"periodic"`` (a cycle, its steady state) or ``"move"`` (a motion from rest, marched in time).
    motion: str = "periodic"
    #: A move: when the (last) move ends [s].
    move_end_s: float | None = None
    #: A move: the largest |deflection| while it moves [m].
    max_deflection_during_move_m: float | None = None
    #: A move: the largest distance of the deflection from the final static one after it ends [m].
    residual_vibration_m: float | None = None
    #: A move: the time after its end until the vibration stays in the settle band [s] (``None``: not
    #: within the hold; written as null).
    settling_time_s: float | None = None
    #: A move: the static deflection of the end point at the final pose [m] (the vibration's rest).
    static_end_deflection_m: NDArray[np.float64] | None = None
    #: A move: the arm's natural frequencies at the last pose [Hz].
    arm_frequencies_end_hz: NDArray[np.float64] | None = None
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

    def table(self) -> dict[str, NDArray[np.float64]]:
        """The seed program's output table (``M2L.OUT``), column name with unit -> one value per sample.

        See :func:`flexpin.analysis.table.seed_table`: per link its angle, angular rate and acceleration
        and its centre of mass's acceleration; per joint the motor torque and the joint force in world
        components and along and across the link. :class:`flexpin.errors.UsageError` for a non-planar
        arm or a result without its rigid motion.
        """
        if self.arm is None or self.rigid is None:
            raise UsageError("Result.table: the result has no arm and rigid motion (read from a file?)")
        return seed_table(self.arm, self.rigid, self.stride)

    def to_json_dict(self) -> dict[str, Any]:
        """The result file's object: contract keys in a stable order, ``None`` fields left out.

        A move's settling time and residual vibration are written as null when unknown.
        """
        out: dict[str, Any] = {"schema": self.schema}
        for f in fields(self):
            if f.name in _INTERNAL or f.name == "schema":
                continue
            value = getattr(self, f.name)
            if value is not None or (f.name in _MOVE_NULLABLE and self.motion == "move"):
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
        raw["robot"]["initial_q_rad"] = [float(x) for x in angles_from_q(arm.model, pin.neutral(arm.model))]
    return raw
