"""The whole analysis of a study: ``analyze(study) -> Result`` (the fields of the result file contract).

Stages: arm model, task path, IK, RNEA and the whole-arm structure at the output samples; its first
arm mode sets the solver's time resolution (``steps`` per period, :func:`steps_per_period`). When the
output samples resolve the structure in time (smooth motions,
:func:`flexpin.elastic.response.resolves_in_time`) the solver interpolates the reduced system's Newmark
step maps between them; otherwise (abrupt loads) the rigid stages run again at every solver step and the
structure is built there. The result is reported at the output samples.

``analyze`` is a pure function of its arguments. An :class:`~flexpin.analysis.cache.AnalysisCache`
passed as ``cache`` lets related analyses (a sweep's points) reuse the stages whose inputs have the same
content: the arm, the IK, the link kinematics, RNEA, the structure's topology.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from flexpin import fem
from flexpin.analysis.cache import AnalysisCache, content_key
from flexpin.analysis.limits import check_memory
from flexpin.analysis.result import Result, resolved_study
from flexpin.analysis.warnings import large_deflection_warnings, link_table
from flexpin.base.fourier import resample
from flexpin.elastic.deflection import deviation
from flexpin.elastic.links import link_frequency_hz, resonance_warnings
from flexpin.elastic.response import elastic_response, resolves_in_time
from flexpin.elastic.whole_arm import ArmStructure, build_structure
from flexpin.errors import StudyError
from flexpin.motion.dynamics import RigidMotion, rigid_motion
from flexpin.motion.ik import JointMotion, solve_ik
from flexpin.motion.links import link_kinematics
from flexpin.motion.path import TaskPath, sample_path
from flexpin.robot.arm import build_arm, kinematic_arm
from flexpin.robot.beams import beam_specs, section_arm
from flexpin.robot.model import ArmModel
from flexpin.study.spec import Study

__all__ = [
    "analyze",
    "analyze_rigid",
    "natural_frequencies",
    "steps_per_period",
    "loads_are_smooth",
    "arm_of",
]

T = TypeVar("T")
_Modes = tuple[NDArray[np.float64], NDArray[np.float64]]  # frequencies [Hz], shapes (nf, m)


@dataclass
class _Run:
    """One analysis in progress: the study, the arm, the reuse (if any), the stage times."""

    study: Study
    arm: ArmModel
    cache: AnalysisCache | None
    timing: dict[str, float] = field(default_factory=dict)

    def reuse(self, stage: str, key: Hashable, make: Callable[[], T]) -> T:
        return make() if self.cache is None else self.cache.get(stage, key, make)

    @cached_property
    def path_key(self) -> Hashable:
        """The content of the path, the IK options and the initial configuration (what the IK reads)."""
        s = self.study
        return content_key((s.trajectory, s.ik, s.initial_q_rad))

    @cached_property
    def payload_key(self) -> Hashable:
        return content_key(self.study.payload)

    def timed(self, stage: str, start: float) -> None:
        self.timing[stage] = self.timing.get(stage, 0.0) + time.perf_counter() - start


def arm_of(study: Study, cache: AnalysisCache | None = None) -> ArmModel:
    """The study's arm; with ``cache``, the kinematic arm and its beams are reused by content.

    A sweep over sections or materials thus re-sections the same kinematic arm instead of parsing the
    URDF again (the same arm, bit for bit: :func:`flexpin.robot.build_arm` takes the same two steps).
    """
    if cache is None:
        return build_arm(study)
    kin = cache.get("kinematic arm", study.robot.digest, lambda: kinematic_arm(study))
    specs = beam_specs(study, [s.name for s in kin.segments])
    return cache.get("arm", (kin.digest, specs), lambda: section_arm(kin, specs))


def _start(study: Study, arm: ArmModel | None, cache: AnalysisCache | None) -> _Run:
    t0 = time.perf_counter()
    run = _Run(study, arm if arm is not None else arm_of(study, cache), cache)
    run.timed("robot", t0)
    return run


def _ik_key(run: _Run, n: int) -> Hashable:
    """The content of what the IK at n samples reads: kinematics, path, options, initial q."""
    return (run.arm.kinematic_digest, run.path_key, n)


def _joint_motion(run: _Run, path: TaskPath, n: int) -> JointMotion:
    """IK at n samples: the study's Newton at the output samples, then (finer grids) polishing.

    A finer internal grid starts Newton at every sample from the trigonometric interpolation of the
    output-sample solution q(t) (periodic and smooth), which it then only polishes to the same residual;
    the study's minimum iteration count applies to the output samples.
    """
    study, arm = run.study, run.arm
    n_out = study.trajectory.samples
    if n <= n_out or n % n_out or study.trajectory.kind == "seed_inp":
        return solve_ik(arm, path, study.ik, study.initial_q_rad)
    coarse_path = sample_path(study.trajectory, study.payload, n_out)
    coarse = run.reuse(
        "ik", _ik_key(run, n_out), lambda: solve_ik(arm, coarse_path, study.ik, study.initial_q_rad)
    )
    q = coarse.q
    # a joint may wind by whole turns over a period (a spinning arm): interpolate q minus that trend
    step = (q[1] - q[0] + q[-1] - q[-2]) / 2
    turns = 2 * np.pi * np.round((q[-1] - q[0] + step) / (2 * np.pi))
    trend_coarse = np.outer(np.arange(n_out) / n_out, turns)
    trend_fine = np.outer(np.arange(n) / n, turns)
    guesses = resample(q - trend_coarse, n) + trend_fine
    return solve_ik(arm, path, study.ik, study.initial_q_rad, guesses=guesses)


def _rigid_stage(run: _Run, n: int) -> tuple[TaskPath, RigidMotion]:
    """Task path, IK and RNEA at n samples per period (times added to the run's timing)."""
    study, arm = run.study, run.arm
    t0 = time.perf_counter()
    path = sample_path(study.trajectory, study.payload, n)
    run.timed("trajectory", t0)
    t0 = time.perf_counter()
    ik_key = _ik_key(run, n)
    joints = run.reuse("ik", ik_key, lambda: _joint_motion(run, path, n))
    run.timed("kinematics", t0)
    t0 = time.perf_counter()
    links = run.reuse("link kinematics", ik_key, lambda: link_kinematics(arm, joints))
    rnea_key = (arm.digest, ik_key, run.payload_key)
    rigid = run.reuse("rnea", rnea_key, lambda: rigid_motion(arm, path, joints, links))
    run.timed("dynamics", t0)
    return path, rigid


def _structure(run: _Run, rigid: RigidMotion) -> ArmStructure:
    t0 = time.perf_counter()
    a = run.study.analysis
    structure = build_structure(
        run.arm,
        rigid,
        dict(run.study.joint_stiffness_nm_rad),
        a.timoshenko,
        a.spatial,
        reuse=None if run.cache is None else run.cache.get,
    )
    run.timed("structure", t0)
    return structure


def _arm_modes(study: Study, structure: ArmStructure) -> _Modes | None:
    """The arm's first modes at the first sample, for the solver resolution and the response.

    ``None`` with geometric stiffness (the response's modes are then those of K + K_G) and for the
    quasi-static method (the response needs the frequencies alone).
    """
    if study.analysis.geometric_stiffness or study.analysis.method == "quasistatic":
        return None
    K0, M0 = structure.K[0], structure.M[0]
    return fem.modes(K0, M0, min(study.analysis.modes, K0.shape[0]))


def _internal_steps(run: _Run, structure: ArmStructure, arm_modes: _Modes | None) -> int:
    """The solver resolution; the automatic one follows the first arm mode at the first sample."""
    a = run.study.analysis
    if a.steps_per_period is not None or a.method == "quasistatic":
        return steps_per_period(run.study, 0.0)
    freqs = (arm_modes or fem.modes(structure.K[0], structure.M[0], 1))[0]
    return steps_per_period(run.study, float(freqs[0]), lambda: _smooth(run))


def _smooth(run: _Run) -> bool:
    key = (run.path_key, run.payload_key)
    return run.reuse("smooth loads", key, lambda: loads_are_smooth(run.study))


def loads_are_smooth(study: Study, harmonics: int = 16, share: float = 1e-6) -> bool:
    """Whether the path's acceleration and the payload are smooth in time (band-limited).

    Both are sampled finely over a period; they are smooth when the spectral energy above the
    ``harmonics``-th harmonic is below ``share`` of the energy of the varying part. A circle with a
    tangential payload is (one harmonic); the seed line's switching payload is not.
    """
    path = sample_path(study.trajectory, study.payload, 4096)
    for signal in (path.acceleration_m_s2, path.payload_force_n, path.payload_moment_nm):
        power = np.sum(np.abs(np.fft.rfft(signal, axis=0)[1:]) ** 2, axis=1)
        total = float(power.sum())
        if total > 0.0 and float(power[harmonics:].sum()) > share * total:
            return False
    return True


def steps_per_period(
    study: Study, first_frequency_hz: float, smooth: Callable[[], bool] | None = None
) -> int:
    """The solver's time resolution: a multiple of the output samples.

    ``analysis.steps_per_period`` when given (it must be a multiple of ``trajectory.samples``);
    ``quasistatic``: the output samples; otherwise the smallest ``samples * 2^k`` with at least 256 steps
    and at least 32 steps per period of the first arm mode, 64 when the loads change abruptly (a
    switching payload rings the mode, see :func:`loads_are_smooth`; ``smooth`` answers that when given).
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
    is_smooth = smooth() if smooth is not None else loads_are_smooth(study)
    need = max(256.0, (32.0 if is_smooth else 64.0) * first_frequency_hz * study.trajectory.period_s)
    n = n_out
    while n < need:
        n *= 2
    return n


def analyze(study: Study, arm: ArmModel | None = None, cache: AnalysisCache | None = None) -> Result:
    """Run a study: rigid motion, the whole arm's elastic response, the deviation of the path.

    Args:
        study: The validated study (``trajectory.samples`` output samples per period; the solver's
            internal resolution follows :func:`steps_per_period`).
        arm: The arm, when already built (e.g. ``build_arm(study, model=...)`` on a user's
            ``pin.Model``); by default built from the study.
        cache: Reuse of stage results across related analyses (a sweep's points); ``None``: nothing is
            reused and the call depends on its arguments only.

    Returns:
        The result with every field of the result contract.
    """
    run = _start(study, arm, cache)
    a, n_out = study.analysis, study.trajectory.samples
    check_memory(run.arm, n_out, spatial=a.spatial)
    path, rigid = _rigid_stage(run, n_out)
    structure = _structure(run, rigid)
    t0 = time.perf_counter()
    arm_modes = _arm_modes(study, structure)
    n_int = _internal_steps(run, structure, arm_modes)
    run.timed("solve", t0)
    if n_int != n_out:
        check_memory(run.arm, n_int, "analysis.steps_per_period", spatial=a.spatial)
        if not resolves_in_time(structure):
            # abrupt loads: the rigid motion and the structure at every solver step; smooth ones are
            # interpolated between the output samples by the solver
            path, rigid = _rigid_stage(run, n_int)
            structure = _structure(run, rigid)
            arm_modes = _arm_modes(study, structure)
    stride = path.time_s.size // n_out
    t0 = time.perf_counter()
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
    run.timed("solve", t0)
    return _result(run, path, rigid, structure, response, stride, n_int)


def _result(
    run: _Run,
    path: TaskPath,
    rigid: RigidMotion,
    structure: ArmStructure,
    response: Any,
    stride: int,
    steps: int,
) -> Result:
    """The result at the output samples, with the link table and the warnings."""
    t0 = time.perf_counter()
    out = slice(None, None, stride)
    dev = deviation(rigid.end_position_m[out], response.end_deflection_m[out], path.deviation_direction[out])
    alone = (run.arm.digest, run.study.analysis.timoshenko, structure.planar)
    frequencies = run.reuse("link frequencies", alone, lambda: _link_frequencies(structure))
    links = link_table(structure, response, frequencies)
    warnings = resonance_warnings(structure, path.period_s, response.arm_frequencies_hz)
    warnings += large_deflection_warnings(links)
    run.timed("recovery", t0)
    names = run.arm.joint_names
    return Result(
        study=resolved_study(run.study, run.arm),
        time_s=path.time_s[out],
        joint_names=names,
        q_rad=rigid.q[out],
        v_rad_s=rigid.v[out],
        a_rad_s2=rigid.a[out],
        tau_nm=rigid.tau[out],
        joint_wrench={name: rigid.wrench_in_joint[out, i + 1] for i, name in enumerate(names)},
        rigid_path_m=rigid.end_position_m[out],
        equilibrium_residual=max(rigid.equilibrium_residual, response.equilibrium_residual),
        timing_s=run.timing,
        flexible_path_m=dev.flexible_path_m,
        deflection_m=dev.deflection_m,
        deviation_m=dev.deviation_m,
        max_abs_deviation_m=dev.max_abs_deviation_m,
        rms_deviation_m=dev.rms_deviation_m,
        arm_frequencies_hz=response.arm_frequencies_hz,
        links=links,
        warnings=tuple(warnings),
        arm=run.arm,
        path=path,
        rigid=rigid,
        structure=structure,
        elastic=response,
        stride=stride,
        steps=steps,
    )


def _link_frequencies(structure: ArmStructure) -> list[float]:
    """Each flexible link's first frequency alone, clamped at its root [Hz]."""
    return [link_frequency_hz(structure, k) for k in range(len(structure.links))]


def analyze_rigid(study: Study, arm: ArmModel | None = None, cache: AnalysisCache | None = None) -> Result:
    """The rigid stages only (arm, path, IK, RNEA) at the output samples; the flexible fields stay None.

    Args:
        study: The validated study.
        arm: The arm, when already built.
        cache: Reuse across related analyses, as for :func:`analyze`.

    Returns:
        A result with the rigid fields of the contract.
    """
    run = _start(study, arm, cache)
    path, rigid = _rigid_stage(run, study.trajectory.samples)
    names = run.arm.joint_names
    return Result(
        study=resolved_study(study, run.arm),
        time_s=path.time_s,
        joint_names=names,
        q_rad=rigid.q,
        v_rad_s=rigid.v,
        a_rad_s2=rigid.a,
        tau_nm=rigid.tau,
        joint_wrench={name: rigid.wrench_in_joint[:, i + 1] for i, name in enumerate(names)},
        rigid_path_m=rigid.end_position_m,
        equilibrium_residual=rigid.equilibrium_residual,
        timing_s=run.timing,
        arm=run.arm,
        path=path,
        rigid=rigid,
    )


def natural_frequencies(study: Study, arm: ArmModel | None = None) -> dict[str, Any]:
    """Natural frequencies of the arm frozen at the path's first sample, and of each link alone.

    Args:
        study: The validated study.
        arm: The arm, when already built.

    Returns:
        ``{"schema": "flexpin.modes/1", "arm_frequencies_hz": [...], "links": {name:
        {"first_frequency_hz": f}}}`` (ascending).
    """
    run = _start(study, arm, None)
    check_memory(run.arm, study.trajectory.samples, spatial=study.analysis.spatial)
    _, rigid = _rigid_stage(run, study.trajectory.samples)
    structure = _structure(run, rigid)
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
