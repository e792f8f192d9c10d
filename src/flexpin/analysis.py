"""The whole analysis of a study: ``analyze(study) -> Result`` (the fields of the result file contract).

Stages: arm model, task path, IK, RNEA at the output samples; the whole-arm structure there gives the
first arm mode, which sets the solver's time resolution (:func:`steps_per_period`); the rigid stages
run again at that resolution, the structure is built and solved, and the result is reported at the
output samples. ``internal`` fields (``arm``, ``path``, ``rigid``, ``structure``, ``elastic``: at the
solver resolution, every ``stride``-th sample is an output sample) are kept for plots and animation
but not written to the result file.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin import fem
from flexpin.deflection import deviation
from flexpin.dynamics import RigidMotion, rigid_motion
from flexpin.elastic import ElasticResponse, elastic_response, link_frequency_hz, resonance_warnings
from flexpin.errors import StudyError
from flexpin.kinematics import solve_ik
from flexpin.robot import ArmModel, build_arm
from flexpin.structure import ArmStructure, build_structure
from flexpin.study import Study
from flexpin.trajectory import TaskPath, sample_path

__all__ = [
    "Result",
    "analyze",
    "analyze_rigid",
    "natural_frequencies",
    "steps_per_period",
    "SCHEMA",
    "resolved_study",
]

SCHEMA = "flexpin.result/1"
#: Fields kept on the Result for later stages but not written to the result file.
_INTERNAL = ("arm", "path", "rigid", "structure", "elastic", "stride")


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
    structure: ArmStructure | None = field(default=None, repr=False, compare=False)
    elastic: ElasticResponse | None = field(default=None, repr=False, compare=False)
    stride: int = field(default=1, repr=False, compare=False)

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


def _rigid_stage(
    study: Study, arm: ArmModel, n: int, timing: dict[str, float]
) -> tuple[TaskPath, RigidMotion]:
    """Task path, IK and RNEA at n samples per period (times added to ``timing``)."""
    t0 = time.perf_counter()
    path = sample_path(study.trajectory, study.payload, n)
    t1 = time.perf_counter()
    joints = solve_ik(arm, path, study.ik, study.initial_q_rad)
    t2 = time.perf_counter()
    rigid = rigid_motion(arm, path, joints)
    t3 = time.perf_counter()
    for key, dt in (("trajectory", t1 - t0), ("kinematics", t2 - t1), ("dynamics", t3 - t2)):
        timing[key] = timing.get(key, 0.0) + dt
    return path, rigid


def steps_per_period(study: Study, first_frequency_hz: float) -> int:
    """The solver's time resolution: a multiple of the output samples.

    ``analysis.steps_per_period`` when given (it must be a multiple of ``trajectory.samples``);
    ``quasistatic``: the output samples; otherwise the smallest ``samples * 2^k`` with at least 256 steps
    and at least 64 steps per period of the first arm mode.
    """
    n_out = study.trajectory.samples
    given = study.analysis.steps_per_period
    if given is not None:
        if given % n_out:
            raise StudyError(
                f"analysis.steps_per_period = {given} must be a multiple of trajectory.samples = {n_out}",
                key="analysis.steps_per_period",
            )
        return int(given)
    if study.analysis.method == "quasistatic":
        return n_out
    need = max(256.0, 64.0 * first_frequency_hz * study.trajectory.period_s)
    n = n_out
    while n < need:
        n *= 2
    return n


def _link_table(structure: ArmStructure, response: ElasticResponse) -> dict[str, dict[str, float]]:
    out = {}
    for k, mesh in enumerate(structure.links):
        tip = response.translation_m[:, mesh.nodes[-1]]
        mu = structure.frame.properties[mesh.elements[0]].mu_kg_m
        out[mesh.name] = {
            "length_m": mesh.length_m,
            "mass_kg": mu * mesh.length_m,
            "first_frequency_hz": link_frequency_hz(structure, k),
            "max_stress_pa": float(response.stress_pa[:, mesh.elements].max()),
            "max_tip_deflection_m": float(np.linalg.norm(tip, axis=1).max()),
        }
    return out


def analyze(study: Study) -> Result:
    """Run a study: rigid motion, the whole arm's elastic response, the deviation of the path.

    Args:
        study: The validated study (``trajectory.samples`` output samples per period; the solver's
            internal resolution follows :func:`steps_per_period`).

    Returns:
        The result with every field of the result contract.
    """
    timing: dict[str, float] = {}
    t0 = time.perf_counter()
    arm = build_arm(study)
    timing["robot"] = time.perf_counter() - t0
    n_out = study.trajectory.samples
    path, rigid = _rigid_stage(study, arm, n_out, timing)
    options = {
        "joint_stiffness_nm_rad": dict(study.joint_stiffness_nm_rad),
        "timoshenko": study.analysis.timoshenko,
    }
    t0 = time.perf_counter()
    structure = build_structure(arm, rigid, **options)
    n_int = steps_per_period(study, float(fem.modes(structure.K[0], structure.M[0], 1)[0][0]))
    timing["structure"] = time.perf_counter() - t0
    if n_int != n_out:
        path, rigid = _rigid_stage(study, arm, n_int, timing)
        t0 = time.perf_counter()
        structure = build_structure(arm, rigid, **options)
        timing["structure"] += time.perf_counter() - t0
    t0 = time.perf_counter()
    a = study.analysis
    response = elastic_response(
        structure,
        rigid,
        path.period_s,
        a.method,
        a.damping_ratio,
        a.modes,
        a.cycles,
        geometric_stiffness=a.geometric_stiffness,
    )
    timing["solve"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    out = slice(None, None, n_int // n_out)
    dev = deviation(rigid.end_position_m[out], response.end_deflection_m[out], path.deviation_direction[out])
    links = _link_table(structure, response)
    warnings = resonance_warnings(structure, path.period_s, response.arm_frequencies_hz)
    timing["recovery"] = time.perf_counter() - t0
    names = arm.joint_names
    return Result(
        study=resolved_study(study, arm),
        time_s=path.time_s[out],
        joint_names=names,
        q_rad=rigid.q[out],
        v_rad_s=rigid.v[out],
        a_rad_s2=rigid.a[out],
        tau_nm=rigid.tau[out],
        joint_wrench={name: rigid.wrench_in_joint[out, i + 1] for i, name in enumerate(names)},
        rigid_path_m=rigid.end_position_m[out],
        equilibrium_residual=max(rigid.equilibrium_residual, response.equilibrium_residual),
        timing_s=timing,
        flexible_path_m=dev.flexible_path_m,
        deflection_m=dev.deflection_m,
        deviation_m=dev.deviation_m,
        max_abs_deviation_m=dev.max_abs_deviation_m,
        rms_deviation_m=dev.rms_deviation_m,
        arm_frequencies_hz=response.arm_frequencies_hz,
        links=links,
        warnings=tuple(warnings),
        arm=arm,
        path=path,
        rigid=rigid,
        structure=structure,
        elastic=response,
        stride=n_int // n_out,
    )


def analyze_rigid(study: Study) -> Result:
    """The rigid stages only (arm, path, IK, RNEA) at the output samples; the flexible fields stay None.

    Args:
        study: The validated study.

    Returns:
        A result with the rigid fields of the contract (``check_result.py --rigid-only``).
    """
    timing: dict[str, float] = {}
    t0 = time.perf_counter()
    arm = build_arm(study)
    timing["robot"] = time.perf_counter() - t0
    path, rigid = _rigid_stage(study, arm, study.trajectory.samples, timing)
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


def natural_frequencies(study: Study) -> dict[str, Any]:
    """Natural frequencies of the arm frozen at the path's first sample, and of each link alone.

    Args:
        study: The validated study.

    Returns:
        ``{"arm_frequencies_hz": [...], "links": {name: {"first_frequency_hz": f}}}`` (ascending).
    """
    timing: dict[str, float] = {}
    arm = build_arm(study)
    _, rigid = _rigid_stage(study, arm, study.trajectory.samples, timing)
    structure = build_structure(arm, rigid, dict(study.joint_stiffness_nm_rad), study.analysis.timoshenko)
    K, M = structure.K[0], structure.M[0]
    freqs, _ = fem.modes(K, M, min(study.analysis.modes, K.shape[0]))
    return {
        "schema": "flexpin.modes/1",
        "arm_frequencies_hz": [float(f) for f in freqs],
        "links": {
            mesh.name: {"first_frequency_hz": link_frequency_hz(structure, k)}
            for k, mesh in enumerate(structure.links)
        },
    }
