"""The whole analysis of a study: ``analyze(study) -> Result`` (the fields of the result file contract).

Stages: arm model, task path, IK, RNEA and the whole-arm structure at the output samples; its first
arm mode sets the solver's time resolution (``steps`` per period, :func:`steps_per_period`). When the
output samples resolve the structure in time (smooth motions, :func:`flexpin.elastic.resolves_in_time`)
the solver interpolates the reduced system's Newmark step maps between them; otherwise (abrupt loads)
the rigid stages run again at every solver step and the structure is built there. The result is
reported at the output samples. ``internal`` fields (``arm``, ``path``, ``rigid``, ``structure``,
``elastic``: at the structure's samples, every ``stride``-th of which is an output sample; ``steps``)
are kept for plots and animation but not written to the result file.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields
from typing import Any, TypedDict, cast

import numpy as np
from numpy.typing import NDArray

from flexpin import fem
from flexpin._limits import check_memory
from flexpin.deflection import deviation
from flexpin.dynamics import RigidMotion, link_kinematics, rigid_motion
from flexpin.elastic import (
    ElasticResponse,
    elastic_response,
    link_frequency_hz,
    resolves_in_time,
    resonance_warnings,
)
from flexpin.errors import StudyError
from flexpin.kinematics import JointMotion, solve_ik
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
_INTERNAL = ("arm", "path", "rigid", "structure", "elastic", "stride", "steps")


class _StructureOptions(TypedDict):
    """The keyword arguments :func:`analyze` passes on to :func:`build_structure`."""

    joint_stiffness_nm_rad: dict[str, float]
    timoshenko: bool
    spatial: bool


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


class _Cache:
    """A small least-recently-used store of stage results, per process."""

    def __init__(self, size: int = 8) -> None:
        self.size, self.items = size, {}  # type: ignore[var-annotated]

    def get(self, key: str) -> Any:
        value = self.items.pop(key, None)
        if value is not None:
            self.items[key] = value
        return value

    def put(self, key: str, value: Any) -> Any:
        self.items[key] = value
        while len(self.items) > self.size:
            self.items.pop(next(iter(self.items)))
        return value


_IK_CACHE, _RIGID_CACHE, _ARM_CACHE, _KINEMATIC_ARM_CACHE = _Cache(), _Cache(), _Cache(), _Cache()
_LINK_CACHE, _SMOOTH_CACHE = _Cache(), _Cache()

#: The study tables the arm model depends on (with the URDF file's bytes).
_ARM_TABLES = ("robot", "material", "section", "links", "geometry", "joints")


def _arm_keys(study: Study, urdf: bytes) -> tuple[str, str]:
    """Keys of the whole arm and of its kinematics (all but the materials, sections, element counts)."""
    import hashlib
    import json

    parts = {t: study.raw.get(t) for t in _ARM_TABLES}
    links = {k: v for k, v in (parts["links"] or {}).items() if k != "elements"}
    kinematic = {**parts, "material": None, "section": None, "links": links}
    keys = []
    for what in (parts, kinematic):
        h = hashlib.sha256(urdf)
        h.update(json.dumps([str(study.urdf_path), what], sort_keys=True, default=str).encode())
        keys.append(h.hexdigest())
    return keys[0], keys[1]


def _arm(study: Study) -> ArmModel:
    """The study's arm, rebuilt only when its tables or the URDF file's bytes change.

    Sweeps over the path, the speed or the analysis options reuse it; a sweep over sections or
    materials re-sections the arm of the same kinematics (:func:`flexpin._arm_build.resection`) instead
    of parsing the URDF again. An arm is never modified once built.
    """
    from flexpin._arm_build import resection

    try:
        urdf = study.urdf_path.read_bytes()
    except OSError:
        return build_arm(study)  # build_arm reports the unreadable file
    key, kinematic = _arm_keys(study, urdf)
    arm = _ARM_CACHE.get(key)
    if arm is None:
        same_kinematics = _KINEMATIC_ARM_CACHE.get(kinematic)
        arm = build_arm(study) if same_kinematics is None else resection(same_kinematics, study)
        _ARM_CACHE.put(key, arm)
        _KINEMATIC_ARM_CACHE.put(kinematic, arm)
    return arm


def _stage_keys(study: Study, arm: ArmModel, n: int) -> tuple[str, str]:
    """What the rigid stage depends on: the kinematics (IK), and with the inertias too (RNEA).

    Both cover the kinematic model, path, IK options, initial q, end frame, limits and n; the RNEA key
    adds the inertias, gravity, beams and payload. Sweep points that change neither (a stiffness-only
    change in mass mode "urdf", or, for the IK, any change of section or material) reuse the stage's
    result. RNEA sees the Pinocchio inertias only; how a link's inertia splits into beam and remainder
    (which the section sets in mode "urdf") enters just the free-body check, which holds to round-off
    for any split.
    """
    import hashlib
    import json

    model = arm.model
    h = hashlib.sha256()
    placements, inertias, joints = model.jointPlacements, model.inertias, model.joints
    for j in range(model.njoints):  # by index: iterating Pinocchio's vectors costs 3x more
        h.update(np.asarray(placements[j].homogeneous).tobytes())
    h.update(np.asarray(model.frames[arm.end_frame_id].placement.homogeneous).tobytes())
    h.update(str([joints[j].shortname() for j in range(model.njoints)]).encode())
    raw = study.raw
    parts = {
        "n": n,
        "trajectory": raw["trajectory"],
        "ik": raw["ik"],
        "q0": study.initial_q_rad,
        "end": arm.end_frame,
        "lower": np.asarray(model.lowerPositionLimit).tolist(),
        "upper": np.asarray(model.upperPositionLimit).tolist(),
    }
    h.update(json.dumps(parts, sort_keys=True, default=str).encode())
    kinematic = h.hexdigest()
    for j in range(model.njoints):
        h.update(np.asarray(inertias[j].matrix()).tobytes())
    h.update(np.asarray(model.gravity.vector).tobytes())
    h.update(repr([(b.name, b.joint_id, b.length_m) for b in arm.beams]).encode())
    h.update(json.dumps(raw["payload"], sort_keys=True, default=str).encode())
    return kinematic, h.hexdigest()


def _joint_motion(study: Study, arm: ArmModel, path: TaskPath, n: int) -> JointMotion:
    """IK at n samples: the study's Newton at the output samples, then (finer grids) polishing.

    A finer internal grid starts Newton at every sample from the trigonometric interpolation of the
    output-sample solution q(t) (periodic and smooth), which it then only polishes to the same residual;
    the study's minimum iteration count applies to the output samples.
    """
    n_out = study.trajectory.samples
    if n <= n_out or n % n_out or study.trajectory.kind == "seed_inp":
        return solve_ik(arm, path, study.ik, study.initial_q_rad)
    coarse_path = sample_path(study.trajectory, study.payload, n_out)
    key = _stage_keys(study, arm, n_out)[0]
    coarse = _IK_CACHE.get(key) or _IK_CACHE.put(
        key, solve_ik(arm, coarse_path, study.ik, study.initial_q_rad)
    )
    q = coarse.q
    # a joint may wind by whole turns over a period (a spinning arm): interpolate q minus that trend
    step = (q[1] - q[0] + q[-1] - q[-2]) / 2
    turns = 2 * np.pi * np.round((q[-1] - q[0] + step) / (2 * np.pi))
    trend_coarse = np.outer(np.arange(n_out) / n_out, turns)
    trend_fine = np.outer(np.arange(n) / n, turns)
    guesses = fem.resample(q - trend_coarse, n) + trend_fine
    return solve_ik(arm, path, study.ik, study.initial_q_rad, guesses=guesses)


def _rigid_stage(
    study: Study, arm: ArmModel, n: int, timing: dict[str, float]
) -> tuple[TaskPath, RigidMotion]:
    """Task path, IK and RNEA at n samples per period (times added to ``timing``)."""
    t0 = time.perf_counter()
    path = sample_path(study.trajectory, study.payload, n)
    t1 = time.perf_counter()
    kinematic, inertial = _stage_keys(study, arm, n)
    joints = _IK_CACHE.get(kinematic)
    if joints is None:
        joints = _IK_CACHE.put(kinematic, _joint_motion(study, arm, path, n))
    t2 = time.perf_counter()
    rigid = _RIGID_CACHE.get(inertial)
    if rigid is None:  # the link kinematics hold while only the inertias change
        links = _LINK_CACHE.get(kinematic) or _LINK_CACHE.put(kinematic, link_kinematics(arm, joints))
        rigid = _RIGID_CACHE.put(inertial, rigid_motion(arm, path, joints, links))
    t3 = time.perf_counter()
    for key, dt in (("trajectory", t1 - t0), ("kinematics", t2 - t1), ("dynamics", t3 - t2)):
        timing[key] = timing.get(key, 0.0) + dt
    return path, rigid


_Modes = tuple[NDArray[np.float64], NDArray[np.float64]]  # frequencies [Hz], shapes (nf, m)


def _arm_modes(study: Study, structure: ArmStructure) -> _Modes | None:
    """The arm's first modes at the first sample, for the solver resolution and the response.

    ``None`` with geometric stiffness (the response's modes are then those of K + K_G) and for the
    quasi-static method (the response needs the frequencies alone).
    """
    if study.analysis.geometric_stiffness or study.analysis.method == "quasistatic":
        return None
    K0, M0 = structure.K[0], structure.M[0]
    return fem.modes(K0, M0, min(study.analysis.modes, K0.shape[0]))


def _internal_steps(
    study: Study,
    structure: ArmStructure,
    arm_modes: _Modes | None = None,
) -> int:
    """The solver resolution; the automatic one follows the first arm mode at the first sample."""
    a = study.analysis
    if a.steps_per_period is not None or a.method == "quasistatic":
        return steps_per_period(study, 0.0)
    freqs = (arm_modes or fem.modes(structure.K[0], structure.M[0], 1))[0]
    return steps_per_period(study, float(freqs[0]))


def loads_are_smooth(study: Study, harmonics: int = 16, share: float = 1e-6) -> bool:
    """Whether the path's acceleration and the payload are smooth in time (band-limited).

    Both are sampled finely over a period; they are smooth when the spectral energy above the
    ``harmonics``-th harmonic is below ``share`` of the energy of the varying part. A circle with a
    tangential payload is (one harmonic); the seed line's switching payload is not. The answer is kept
    per path and payload (a sweep over sections asks once).
    """
    import json

    key = json.dumps([study.raw["trajectory"], study.raw["payload"], harmonics, share], default=str)
    smooth = _SMOOTH_CACHE.get(key)
    if smooth is None:
        smooth = _SMOOTH_CACHE.put(key, _band_limited(study, harmonics, share))
    return bool(smooth)


def _band_limited(study: Study, harmonics: int, share: float) -> bool:
    path = sample_path(study.trajectory, study.payload, 4096)
    for signal in (path.acceleration_m_s2, path.payload_force_n, path.payload_moment_nm):
        power = np.sum(np.abs(np.fft.rfft(signal, axis=0)[1:]) ** 2, axis=1)
        total = float(power.sum())
        if total > 0.0 and float(power[harmonics:].sum()) > share * total:
            return False
    return True


def steps_per_period(study: Study, first_frequency_hz: float) -> int:
    """The solver's time resolution: a multiple of the output samples.

    ``analysis.steps_per_period`` when given (it must be a multiple of ``trajectory.samples``);
    ``quasistatic``: the output samples; otherwise the smallest ``samples * 2^k`` with at least 256 steps
    and at least 32 steps per period of the first arm mode, 64 when the loads change abruptly (a
    switching payload rings the mode, see :func:`loads_are_smooth`).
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
    per_mode = 32.0 if loads_are_smooth(study) else 64.0
    need = max(256.0, per_mode * first_frequency_hz * study.trajectory.period_s)
    n = n_out
    while n < need:
        n *= 2
    return n


def _link_table(structure: ArmStructure, response: ElasticResponse) -> dict[str, dict[str, float]]:
    out = {}
    for k, mesh in enumerate(structure.links):
        tip = float(response.peak_translation_m[mesh.nodes[-1]])
        props = cast(tuple[fem.BeamProperties, ...], structure.frame.properties)  # a tuple once built
        mu = props[mesh.elements[0]].mu_kg_m
        out[mesh.name] = {
            "length_m": mesh.length_m,
            "mass_kg": mu * mesh.length_m,
            "first_frequency_hz": link_frequency_hz(structure, k),
            "max_stress_pa": float(response.peak_stress_pa[mesh.elements].max()),
            "max_tip_deflection_m": tip,
        }
    return out


#: Elastic tip translation, as a share of the link's length, beyond which the linear (small-deflection)
#: analysis is flagged.
LARGE_DEFLECTION_SHARE = 0.1


def large_deflection_warnings(links: dict[str, dict[str, float]]) -> list[str]:
    """A warning per link whose tip moves elastically more than ``LARGE_DEFLECTION_SHARE`` of its length.

    The analysis is linear (small deflections and rotations about the rigid motion); beyond a tenth of
    a link's length its numbers are not to be trusted, however smooth they look.
    """
    out = []
    for name, row in links.items():
        tip, length = row["max_tip_deflection_m"], row["length_m"]
        if tip > LARGE_DEFLECTION_SHARE * length:
            out.append(
                f"large deflection: the tip of {name} moves {tip * 1e3:.4g} mm elastically, "
                f"{100 * tip / length:.0f} % of its {length:.4g} m length; the linear (small-deflection) "
                "analysis does not hold there: stiffen the links or slow the motion"
            )
    return out


def analyze(study: Study, arm: ArmModel | None = None) -> Result:
    """Run a study: rigid motion, the whole arm's elastic response, the deviation of the path.

    Args:
        study: The validated study (``trajectory.samples`` output samples per period; the solver's
            internal resolution follows :func:`steps_per_period`).
        arm: The arm, when already built (e.g. ``build_arm(study, model=...)`` on a user's
            ``pin.Model``); by default built from the study's URDF.

    Returns:
        The result with every field of the result contract.
    """
    timing: dict[str, float] = {}
    t0 = time.perf_counter()
    arm = _arm(study) if arm is None else arm
    timing["robot"] = time.perf_counter() - t0
    n_out = study.trajectory.samples
    check_memory(arm, n_out, spatial=study.analysis.spatial)
    options: _StructureOptions = {
        "joint_stiffness_nm_rad": dict(study.joint_stiffness_nm_rad),
        "timoshenko": study.analysis.timoshenko,
        "spatial": study.analysis.spatial,
    }
    path, rigid = _rigid_stage(study, arm, n_out, timing)
    t0 = time.perf_counter()
    structure = build_structure(arm, rigid, **options)
    timing["structure"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    arm_modes = _arm_modes(study, structure)
    n_int = _internal_steps(study, structure, arm_modes)
    timing["solve"] = time.perf_counter() - t0
    if n_int != n_out:
        check_memory(arm, n_int, "analysis.steps_per_period", spatial=study.analysis.spatial)
    if n_int != n_out and not resolves_in_time(structure):
        # abrupt loads: the rigid motion and the structure at every solver step; smooth ones are
        # interpolated between the output samples by the solver
        path, rigid = _rigid_stage(study, arm, n_int, timing)
        t0 = time.perf_counter()
        structure = build_structure(arm, rigid, **options)
        timing["structure"] += time.perf_counter() - t0
        arm_modes = _arm_modes(study, structure)
    stride = path.time_s.size // n_out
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
        check_every=stride,
        steps=n_int,
        arm_modes=arm_modes,
    )
    timing["solve"] += time.perf_counter() - t0
    t0 = time.perf_counter()
    out = slice(None, None, stride)
    dev = deviation(rigid.end_position_m[out], response.end_deflection_m[out], path.deviation_direction[out])
    links = _link_table(structure, response)
    warnings = resonance_warnings(structure, path.period_s, response.arm_frequencies_hz)
    warnings += large_deflection_warnings(links)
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
        stride=stride,
        steps=n_int,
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
    arm = _arm(study)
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
    check_memory(arm, study.trajectory.samples, spatial=study.analysis.spatial)
    _, rigid = _rigid_stage(study, arm, study.trajectory.samples, timing)
    structure = build_structure(
        arm, rigid, dict(study.joint_stiffness_nm_rad), study.analysis.timoshenko, study.analysis.spatial
    )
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
