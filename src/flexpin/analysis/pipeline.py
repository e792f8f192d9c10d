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

import contextlib
import re
import time
from collections.abc import Callable, Hashable, Iterator
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from flexpin import fem
from flexpin.analysis.cache import AnalysisCache, content_key
from flexpin.analysis.limits import check_memory, planning_limit
from flexpin.analysis.moves import (
    check_samples,
    move_metrics,
    move_nodes,
    rest_joint_motion,
    rest_path,
    rigid_joints,
    stiffness_miss,
    uniform_nodes,
    with_motion,
)
from flexpin.analysis.result import Result, resolved_study
from flexpin.analysis.warnings import (
    add_safety_factors,
    large_deflection_warnings,
    limit_warnings,
    link_table,
    safety_warnings,
)
from flexpin.base.arrays import repeats_last_from
from flexpin.base.fourier import resample
from flexpin.elastic.deflection import deviation, end_deflection
from flexpin.elastic.geometric import with_geometric
from flexpin.elastic.links import link_frequency_hz, resonance_warnings
from flexpin.elastic.response import (
    MoveNodes,
    elastic_response,
    move_response,
    resolves_in_time,
    world_fields,
)
from flexpin.elastic.whole_arm import ArmStructure, build_structure
from flexpin.errors import (
    IKNotConverged,
    ModelError,
    ResourceError,
    Singular,
    SingularStiffness,
    StudyError,
    Unreachable,
    UsageError,
)
from flexpin.fem.reduction import excited_modes
from flexpin.motion.dynamics import RigidMotion, rigid_motion
from flexpin.motion.ik import JointMotion, conditioning_warning, solve_ik
from flexpin.motion.links import link_kinematics
from flexpin.motion.moves import (
    JointTrajectory,
    joint_motion,
    joint_task_path,
    move_task_path,
    table_end_rates,
    trajectory_spec,
)
from flexpin.motion.path import TaskPath, sample_path
from flexpin.robot.arm import build_arm, kinematic_arm
from flexpin.robot.beams import beam_specs, payload_body_inertia, section_arm
from flexpin.robot.joints import angles_from_q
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
    joints: JointMotion | None = None  # the IK at the output samples (its conditioning is reported)
    spatial: bool | None = None  # the model chosen (:func:`_choose_structure`); None: not yet
    model_reason: str = ""  # why a planar arm runs the spatial model
    #: The exact planar model (built on demand), when the modes alone chose the spatial one.
    planar_fallback: Callable[[], ArmStructure] | None = None
    #: Without a cache, what the run's own structure builds share (the FE topology, its assembly plans,
    #: the load maps): one analysis builds the arm at its first sample, its nodes and its rest.
    own: AnalysisCache = field(default_factory=AnalysisCache)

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

    @cached_property
    def memory_limit(self) -> tuple[int | None, str]:
        """The memory planning limit, read once per analysis."""
        return planning_limit()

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
    p = study.payload
    body = content_key((p.mass_kg, p.com_m, p.inertia_kg_m2)) if p.has_body else None
    return cache.get("arm", (kin.digest, specs, body), lambda: section_arm(kin, specs, study.payload))


def _check_arguments(what: str, study: Any, arm: Any = None, cache: Any = None) -> None:
    """Refuse arguments of the wrong type with a :class:`UsageError` that says what is expected."""
    if not isinstance(study, Study):
        hint = (
            " (load it first: flexpin.load_study(path))"
            if isinstance(study, str | bytes) or hasattr(study, "__fspath__")
            else ""
        )
        raise UsageError(f"{what}: study must be a flexpin Study{hint}, got {type(study).__name__}")
    import pinocchio as pin

    if arm is not None and not isinstance(arm, ArmModel | pin.Model):
        raise UsageError(
            f"{what}: arm must be a flexpin ArmModel (flexpin.build_arm(study, model=...)), a "
            f"pinocchio.Model or None, got {type(arm).__name__}"
        )
    if cache is not None and not isinstance(cache, AnalysisCache):
        raise UsageError(f"{what}: cache must be a flexpin AnalysisCache or None, got {type(cache).__name__}")


@contextlib.contextmanager
def _numerics() -> Iterator[None]:
    """Floating-point trouble of the analysis as a refusal naming its cause, never as printed warnings.

    Inside, numpy raises on overflow, division by zero and invalid operations (underflow to zero is
    harmless): with the study's numbers range-checked they do not occur, and where they still would
    (an extreme combination of in-range values) the analysis is refused with the operation named. A
    ``MemoryError`` (an allocation the estimate did not foresee) is refused the same way.
    """
    try:
        with np.errstate(over="raise", divide="raise", invalid="raise", under="ignore"):
            yield
    except FloatingPointError as exc:
        raise ModelError(
            f"the analysis left the range of float64 ({exc}): the study's values combine to numbers "
            "too large or too small (material, section, speed, payload; docs/study.md gives the ranges)"
        ) from None
    except MemoryError:
        raise ResourceError(
            "the analysis ran out of memory: reduce trajectory.samples, links.elements or "
            "analysis.cycles (or raise the memory limit)",
            key="trajectory.samples",
        ) from None


def _memory_check(run: _Run, *args: Any, **kwargs: Any) -> int:
    """:func:`flexpin.analysis.limits.check_memory` with the run's planning limit (read once)."""
    return check_memory(*args, limit=run.memory_limit, **kwargs)


def _start(study: Study, arm: ArmModel | None, cache: AnalysisCache | None) -> _Run:
    t0 = time.perf_counter()
    if arm is not None and not isinstance(arm, ArmModel):  # a pinocchio.Model: its arm
        arm = build_arm(study, model=arm)
    elif arm is not None:
        _check_payload_body(study, arm)
    run = _Run(study, arm if arm is not None else arm_of(study, cache), cache)
    run.timed("robot", t0)
    return run


def _check_payload_body(study: Study, arm: ArmModel) -> None:
    """Refuse a given arm whose payload body is not the study's (it would be silently ignored)."""
    body = payload_body_inertia(arm.model, arm.end_frame_id, study.payload)
    want = np.zeros((6, 6)) if body is None else body.matrix()
    have = np.asarray(arm.payload_inertia_in_joint)
    if np.abs(have - want).max() > 1e-12 * max(1.0, np.abs(want).max()):
        raise UsageError(
            f"arm: its payload body ({arm.payload_mass_kg:g} kg) is not the study's [payload] body "
            f"({study.payload.mass_kg:g} kg, com_m, inertia_kg_m2): build the arm from this study "
            "(flexpin.build_arm(study, model=...))"
        )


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
    if n <= n_out or n % n_out or study.trajectory.kind in ("seed_inp", "move"):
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
    traj = study.trajectory
    t0 = time.perf_counter()
    ik_key = _ik_key(run, n)
    if traj.in_joint_space:  # the joint motion is given: the path is its forward kinematics
        joints = run.reuse("ik", ik_key, lambda: joint_motion(arm, traj, n))
        path = run.reuse(
            "path", (ik_key, run.payload_key), lambda: joint_task_path(arm, traj, study.payload, joints)
        )
        run.timed("trajectory", t0)
        return _rigid_of(run, path, joints, n, ik_key)
    path = (
        move_task_path(traj, study.payload, n) if traj.kind == "move" else sample_path(traj, study.payload, n)
    )
    run.timed("trajectory", t0)
    t0 = time.perf_counter()
    joints = run.reuse("ik", ik_key, lambda: _held_still(_joint_motion(run, path, n), path))
    run.timed("kinematics", t0)
    return _rigid_of(run, path, joints, n, ik_key)


def _held_still(joints: JointMotion, path: TaskPath) -> JointMotion:
    """The joint motion with one IK solution for a final rest of the path (the samples of a move's hold).

    Newton at each of those identical points lands within an ulp of the same q, but not bitwise: the
    rest would not be recognised as one (every sample a node, a Ritz basis from the hold's samples).
    """
    rest = repeats_last_from(
        path.position_m,
        path.velocity_m_s,
        path.acceleration_m_s2,
        path.payload_force_n,
        path.payload_moment_nm,
    )
    if rest >= len(path.time_s) - 1:
        return joints
    held = replace(joints.take(np.minimum(np.arange(len(path.time_s)), rest)), time_s=joints.time_s)
    return held


def _rigid_of(
    run: _Run, path: TaskPath, joints: JointMotion, n: int, ik_key: Hashable
) -> tuple[TaskPath, RigidMotion]:
    """Link kinematics and RNEA along a joint motion (reused by the content of what they read)."""
    arm = run.arm
    if n == run.study.trajectory.samples and not run.study.trajectory.in_joint_space:
        run.joints = joints
    t0 = time.perf_counter()
    rest = repeats_last_from(joints.q, joints.v, joints.a, path.payload_force_n, path.payload_moment_nm)
    if rest < n - 1:  # a final rest (a move's hold): its samples are the same, computed once
        joints_head, path_head = joints.take(slice(0, rest + 1)), path.take(slice(0, rest + 1))
    else:
        joints_head, path_head = joints, path
    links = run.reuse("link kinematics", ik_key, lambda: link_kinematics(arm, joints_head))
    rnea_key = (arm.digest, ik_key, run.payload_key)
    rigid = run.reuse("rnea", rnea_key, lambda: rigid_motion(arm, path_head, joints_head, links))
    if rest < n - 1:
        rigid = replace(rigid.take(np.minimum(np.arange(n), rest)), time_s=path.time_s)
    run.timed("dynamics", t0)
    return path, rigid


def _structure(
    run: _Run, rigid: RigidMotion, spatial: bool | None = None, matrices: bool = True
) -> ArmStructure:
    t0 = time.perf_counter()
    a = run.study.analysis
    if spatial is None:
        spatial = a.spatial if run.spatial is None else run.spatial
    structure = build_structure(
        run.arm,
        rigid,
        dict(run.study.joint_stiffness_nm_rad),
        a.timoshenko,
        spatial,
        reuse=(run.own if run.cache is None else run.cache).get,
        matrices=matrices,
    )
    run.timed("structure", t0)
    return structure


#: Relative margin by which the spatial model's first mode must lie below the planar one's for a planar
#: arm to run the spatial model.
MODE_MARGIN = 1e-6


def _choose_structure(
    run: _Run, rigid: RigidMotion, matrices: bool = True, stack_samples: int | None = None
) -> ArmStructure:
    """The structure at the output samples in the model that holds: planar or spatial.

    A planar arm (parallel joint axes) runs the planar model only when its beams lie in the plane, its
    loads and inertia act in it (gravity is checked by :func:`build_structure`) and its out-of-plane
    modes are not the lower ones (the spatial model's first frequency at the first sample is not below
    the planar one's); otherwise the spatial model runs and ``run.model_reason`` says why. Sets
    ``run.spatial``. ``matrices``: assemble K and M at every sample (``False``: a move's loads alone,
    its matrices built at ``stack_samples`` nodes, which the memory check counts).
    """
    a = run.study.analysis
    samples = run.study.trajectory.samples if stack_samples is None else stack_samples
    if a.in_plane_only and run.arm.plane_normal is None:
        raise StudyError(
            "analysis.in_plane_only: the arm is not planar (its joint axes are not parallel)",
            key="analysis.in_plane_only",
        )
    if a.spatial or run.arm.plane_normal is None:
        run.spatial = True
        return _structure(run, rigid, True, matrices)
    if a.in_plane_only:
        planar = _structure(run, rigid, False, matrices)
        if planar.off_plane:
            raise StudyError(
                f"analysis.in_plane_only: the planar model does not hold ({planar.off_plane})",
                key="analysis.in_plane_only",
            )
        run.spatial = False
        run.model_reason = (
            "the planar model runs by analysis.in_plane_only: the in-plane response only, out-of-plane "
            "modes are not computed"
        )
        return planar
    # the modes decide on the first sample alone: both models there, then the chosen one at every sample
    first = _first_sample(rigid)
    planar0 = _structure(run, first, False)
    reason = planar0.off_plane
    if not reason:
        try:
            _memory_check(run, run.arm, samples, spatial=True)
        except ResourceError:  # the planar model is exact for the in-plane response: it runs
            planar = _structure(run, rigid, False, matrices)
            if planar.off_plane:
                raise
            run.spatial = False
            run.model_reason = (
                "the planar model runs: the spatial model, which would tell whether out-of-plane modes "
                "lie lower, does not fit in memory"
            )
            return planar
        spatial0 = _structure(run, first, True)
        f_planar = float(fem.frequencies(planar0.K[0], planar0.M[0], 1)[0])
        f_spatial = float(fem.frequencies(spatial0.K[0], spatial0.M[0], 1)[0])
        if f_spatial >= f_planar * (1.0 - MODE_MARGIN):
            planar = _structure(run, rigid, False, matrices)
            reason = planar.off_plane  # loads or inertia out of the plane at a later sample
            if not reason:
                run.spatial = False
                return planar
        else:
            run.planar_fallback = lambda: _structure(run, rigid, False, matrices)
            reason = (
                f"its first out-of-plane mode ({f_spatial:.4g} Hz) lies below its first in-plane mode "
                f"({f_planar:.4g} Hz)"
            )
    run.spatial, run.model_reason = True, f"the planar model does not hold: {reason}"
    return _structure(run, rigid, True, matrices)


def _first_sample(rigid: RigidMotion) -> RigidMotion:
    """The rigid motion at its first sample only (for one-sample structures)."""
    return rigid.take(slice(0, 1))


def _resolution(
    run: _Run, structure: ArmStructure, cycles: int
) -> tuple[ArmStructure, _Modes | None, int, float, bool]:
    """The arm modes, the solver steps, the first frequency and smoothness, after the memory checks.

    Raises:
        ResourceError: The analysis would not fit in memory.
    """
    study, n_out = run.study, run.study.trajectory.samples
    _memory_check(run, run.arm, n_out, spatial=not structure.planar, cycles=cycles)
    t0 = time.perf_counter()
    arm_modes = _arm_modes(study, structure)
    n_int, first_hz = _internal_steps(run, structure, arm_modes)
    run.timed("solve", t0)
    smooth = True
    if n_int != n_out:
        smooth = resolves_in_time(structure)
        cause, key = _steps_cause(study, n_int, first_hz)
        samples, what = (n_out, "trajectory.samples") if smooth else (n_int, key)
        _memory_check(
            run,
            run.arm,
            samples,
            what,
            not structure.planar,
            steps=n_int,
            cycles=cycles,
            steps_cause=cause,
            steps_key=key,
        )
    return structure, arm_modes, n_int, first_hz, smooth


def _arm_modes(study: Study, structure: ArmStructure) -> _Modes | None:
    """The arm's first modes at the first sample, for the solver resolution and the response.

    ``None`` with geometric stiffness (the response's modes are then those of K + K_G) and for the
    quasi-static method (the response needs the frequencies alone).
    """
    if study.analysis.geometric_stiffness or study.analysis.method == "quasistatic":
        return None
    K0, M0 = structure.K[0], structure.M[0]
    return fem.modes(K0, M0, min(study.analysis.modes, K0.shape[0]))


def _internal_steps(run: _Run, structure: ArmStructure, arm_modes: _Modes | None) -> tuple[int, float]:
    """The solver resolution and the first arm frequency [Hz] it follows (0 when given or quasi-static).

    The automatic resolution follows the first arm mode at the first sample.

    Raises:
        ModelError: The arm has no positive, finite first frequency (its masses and stiffnesses are
            out of proportion).
    """
    a = run.study.analysis
    if a.steps_per_period is not None or a.method == "quasistatic":
        return steps_per_period(run.study, 0.0), 0.0
    freqs = (arm_modes or fem.modes(structure.K[0], structure.M[0], 1))[0]
    first = float(freqs[0]) if len(freqs) else float("nan")
    if not np.isfinite(first) or first <= 0.0:
        raise ModelError(
            f"the arm's first natural frequency is {first:g} Hz: its masses and stiffnesses are out of "
            "proportion (material, section, the URDF's masses); a dynamic analysis needs a positive one"
        )
    return steps_per_period(run.study, first, lambda: _smooth(run)), first


def _steps_cause(study: Study, steps: int, first_hz: float) -> tuple[str, str]:
    """What sets the solver's steps per period, for a memory refusal: (the advice, the key)."""
    if study.analysis.steps_per_period is not None or first_hz <= 0.0:
        return f"reduce analysis.steps_per_period ({steps})", "analysis.steps_per_period"
    period = study.trajectory.period_s
    if study.trajectory.kind == "seed_inp":
        key, raise_it = "trajectory.file", "shorten the period of trajectory.file"
    else:
        key, raise_it = "trajectory.speed_cpm", f"raise trajectory.speed_cpm ({60.0 / period:g})"
    return (
        f"the automatic {steps} solver steps per period resolve the first arm mode ({first_hz:.4g} Hz) "
        f"over the period of {period:g} s: set analysis.method = 'quasistatic' or {raise_it}",
        key,
    )


def _smooth(run: _Run) -> bool:
    key = (run.path_key, run.payload_key)
    if run.study.trajectory.in_joint_space:  # the path is the forward kinematics of the joint motion
        return run.reuse("smooth loads", key, lambda: _joint_loads_smooth(run))
    return run.reuse("smooth loads", key, lambda: loads_are_smooth(run.study))


def _joint_loads_smooth(run: _Run, harmonics: int = 16, share: float = 1e-6) -> bool:
    """:func:`loads_are_smooth` for a periodic joint motion: its joint and end accelerations, the payload."""
    traj, n = run.study.trajectory, 4096
    joints = joint_motion(run.arm, traj, n)
    path = joint_task_path(run.arm, traj, run.study.payload, joints)
    signals = (joints.a, path.acceleration_m_s2, path.payload_force_n, path.payload_moment_nm)
    return _band_limited(signals, harmonics, share)


def _band_limited(signals: tuple[NDArray[np.float64], ...], harmonics: int, share: float) -> bool:
    """Whether each periodic signal (samples first) keeps its varying energy below the cut-off harmonic.

    At most ``share`` of the energy of its varying part may lie above the ``harmonics``-th harmonic.
    """
    for signal in signals:
        power = np.sum(np.abs(np.fft.rfft(signal, axis=0)[1:]) ** 2, axis=1)
        total = float(power.sum())
        if total > 0.0 and float(power[harmonics:].sum()) > share * total:
            return False
    return True


def loads_are_smooth(study: Study, harmonics: int = 16, share: float = 1e-6) -> bool:
    """Whether the path's acceleration and the payload are smooth in time (band-limited).

    Both are sampled finely over a period; they are smooth when the spectral energy above the
    ``harmonics``-th harmonic is below ``share`` of the energy of the varying part. A circle with a
    tangential payload is (one harmonic); the seed line's switching payload is not.
    """
    path = sample_path(study.trajectory, study.payload, 4096)
    return _band_limited(
        (path.acceleration_m_s2, path.payload_force_n, path.payload_moment_nm), harmonics, share
    )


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


def analyze(
    study: Study,
    arm: ArmModel | None = None,
    cache: AnalysisCache | None = None,
    motion: JointTrajectory | None = None,
) -> Result:
    """Run a study: rigid motion, the whole arm's elastic response, the deviation of the path.

    Args:
        study: The validated study (``trajectory.samples`` output samples per period; the solver's
            internal resolution follows :func:`steps_per_period`).
        arm: The arm, when already built (e.g. ``build_arm(study, model=...)`` on a user's
            ``pin.Model``), or a ``pin.Model`` to build it on (the study may then leave out
            ``robot.urdf``); by default built from the study.
        cache: Reuse of stage results across related analyses (a sweep's points); ``None``: nothing is
            reused and the call depends on its arguments only.
        motion: A joint motion that replaces the study's trajectory (:class:`JointTrajectory`: a move
            from rest, or one period of a cycle with ``periodic=True``).

    Returns:
        The result with every field of the result contract (a move from rest adds its own: the
        largest deflection during the move, the residual vibration, the settling time).

    Raises:
        FlexpinError: The study cannot be analysed (the message says why); ``UsageError`` for
            arguments of the wrong type; ``ResourceError`` when it would not fit in memory.
    """
    _check_arguments("analyze", study, arm, cache)
    if motion is not None and not isinstance(motion, JointTrajectory):
        raise UsageError(
            f"analyze: motion must be a flexpin JointTrajectory or None, got {type(motion).__name__}"
        )
    with _numerics():
        result = _analyze(study, arm, cache, motion)
    _check_finite_result(result)
    return result


def _check_finite_result(result: Result) -> None:
    """Refuse a result with a non-finite number anywhere (every field of the result file but the study).

    A safety factor of a link without stress is infinite by definition and allowed.

    Raises:
        ModelError: Naming the first field (and sample) with a NaN or infinity.
    """
    for name, value in result.to_json_dict().items():
        if name == "study":
            continue
        bad = _non_finite(value, name)
        if bad:
            hint = (
                " (a path that starts or stops at rest has no direction there: the deviation's normal is "
                "undefined)"
                if name.startswith("deviation") or name.endswith("deviation_m")
                else ""
            )
            raise ModelError(
                f"the analysis gave a non-finite number in {bad}{hint}: the result is refused (the study's "
                "values may combine to numbers outside float64: docs/study.md gives the ranges)"
            )


def _non_finite(value: Any, where: str) -> str:
    """The place (``field[sample]`` or ``field.key``) of the first non-finite number in ``value``, or ""."""
    if isinstance(value, dict):
        for key, item in value.items():
            if key == "safety_factor" and item == float("inf"):
                continue
            bad = _non_finite(item, f"{where}.{key}")
            if bad:
                return bad
        return ""
    if isinstance(value, str | bool) or value is None:
        return ""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return ""
    if np.all(np.isfinite(arr)):
        return ""
    first = np.argwhere(~np.isfinite(arr))[0]
    return f"{where}[{', '.join(str(int(i)) for i in first)}]" if arr.ndim else where


def _analyze(
    study: Study, arm: ArmModel | None, cache: AnalysisCache | None, motion: JointTrajectory | None = None
) -> Result:
    run = _start(study, arm, cache)
    if motion is not None:
        run.study = study = with_motion(study, trajectory_spec(motion, run.arm), motion)
    if study.trajectory.from_rest:
        return _analyze_move(run)
    a, n_out = study.analysis, study.trajectory.samples
    cycles = a.cycles if a.method == "transient" else 0
    _memory_check(run, run.arm, n_out, spatial=a.spatial, cycles=cycles)
    path, rigid = _rigid_stage(run, n_out)
    structure = _choose_structure(run, rigid)
    while True:  # the spatial model chosen by the modes alone falls back to the exact planar one
        try:
            structure, arm_modes, n_int, first_hz, smooth = _resolution(run, structure, cycles)
            break
        except ResourceError:
            if run.planar_fallback is None:
                raise
            structure = run.planar_fallback()
            if structure.off_plane:
                raise
            run.planar_fallback, run.spatial = None, False
            run.model_reason = (
                "the planar model runs: the spatial model, whose first (out-of-plane) mode lies lower, "
                "does not fit in memory"
            )
    if n_int != n_out and not smooth:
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
    return _result(run, path, rigid, structure, response, stride, n_int, arm_modes)


#: Newmark steps per period of the third arm mode of a move (the highest of the few modes that carry its
#: response; halving the step then changes the residual vibration by < 0.5 % on the seed arm).
MOVE_STEPS_PER_MODE = 96


#: The largest relative change of the quasi-static deflection that the stiffness interpolated between a
#: move's nodes may make at a checked sample (the seed arm's fast move: 7.4e-5 at nodes every 3rd
#: sample; its response then keeps every sample's deflection to 1e-5 of its largest).
MOVE_STIFFNESS_MISS = 1e-4

#: How many node intervals of a move have their middle sample checked (evenly over the motion).
MOVE_CHECKS = 24

#: With a node at every sample: the largest change of the quasi-static deflection that the stiffness
#: interpolated between two output samples may make before a move warns (the output step is too coarse
#: for how fast the links turn). The measure is conservative: the spin-up beam at 6 rad/s and 10 ms
#: output misses by 1.4e-2 while its tip lag's minimum holds to 0.3 % of the 1 ms reference (its
#: ringing after the spin-up, a few mm, to 30 %).
MOVE_BETWEEN_MISS = 1e-2

#: Beyond this change the output step is refused: the interpolated stiffness is then off by the
#: deflection's own size. The seed arm's fast move missed by 14 and 58 at 63 and 83 ms output, where its
#: march grew without bound (610 mm and 1e44 mm); the spin-up beam at 20 ms output misses by 0.22 and
#: its tip lag's minimum still holds to 0.2 % (warned).
MOVE_BETWEEN_REFUSED = 1.0


def _move_substeps(study: Study, frequencies_hz: NDArray[np.float64]) -> int:
    """Newmark steps per output step of a move: ``analysis.time_step_s``, else 96 per third-mode period."""
    step = study.trajectory.period_s / study.trajectory.samples
    given = study.analysis.time_step_s
    if given is not None:
        return max(1, int(np.ceil(step / given - 1e-9)))
    f = float(frequencies_hz[min(2, len(frequencies_hz) - 1)])
    return max(1, int(np.ceil(MOVE_STEPS_PER_MODE * f * step - 1e-9)))


def _analyze_move(run: _Run) -> Result:
    """A move from rest: marched once from static equilibrium at its first pose, output at every sample.

    Its loads are built at every output sample, its matrices at the nodes of :func:`move_nodes` (every
    sample for the quasi-static method, which solves K u = f at each).
    """
    study = run.study
    a, n = study.analysis, study.trajectory.samples
    if a.method != "transient":
        return _quasistatic_move(run)
    _memory_check(run, run.arm, 1, "trajectory.output_step_s", spatial=True, series=n)  # before the work
    path, rigid = _rigid_stage(run, n)
    loads = _choose_structure(run, rigid, matrices=False, stack_samples=1)  # matrices: checked below
    still = rigid.still_from()
    nodes, structure, stiffened = _move_structure(run, rigid, loads, still)
    between = _between_samples(run, rigid, structure if stiffened is None else stiffened[0], nodes, still)
    rigid_nodes = rigid.take(nodes.nodes[: nodes.built])
    t0 = time.perf_counter()
    arm_modes = _arm_modes(study, structure)
    freqs = (arm_modes or fem.modes(structure.K[0], structure.M[0], min(3, structure.K.shape[1])))[0]
    first_hz = float(freqs[0])
    if not np.isfinite(first_hz) or first_hz <= 0.0:
        raise ModelError(
            f"the arm's first natural frequency is {first_hz:g} Hz: a dynamic analysis needs a positive one"
        )
    substeps = _move_substeps(study, freqs)
    rest_rigid = rigid_motion(run.arm, rest_path(path, study.payload), rest_joint_motion(rigid_joints(rigid)))
    rest_load = _structure(run, rest_rigid, not structure.planar, matrices=False).F[0]
    run.timed("structure", t0)
    t0 = time.perf_counter()
    response = move_response(
        structure,
        loads,
        rigid_nodes,
        nodes,
        path.period_s / n,
        rest_load,
        a.damping_ratio,
        a.modes,
        a.geometric_stiffness,
        substeps,
        arm_modes,
        stiffened,
    )
    run.timed("solve", t0)
    result = _result(run, path, rigid, loads, response, 1, n * substeps, arm_modes, matrices=structure)
    sampled = _ringing_sampled(first_hz, path.period_s / n)
    more = tuple(w for w in (between, sampled, *_moving_at_ends(run, rigid)) if w)
    return replace(result, warnings=(*result.warnings, *more)) if more else result


def _between_samples(
    run: _Run, rigid: RigidMotion, solved: ArmStructure, nodes: MoveNodes, still: int
) -> str:
    """A warning when the stiffness the solver interpolates between two output samples does not hold.

    ``solved``: the nodes' structure with the stiffness the solver uses (K + K_G with
    ``analysis.geometric_stiffness``); ``still``: the first sample of the final rest.

    With a node at every sample the Newmark steps between two samples see step maps interpolated from
    the samples'. The arm is built at the middle instants of :data:`MOVE_CHECKS` sample intervals, half
    spread over the motion and half where the links turn fastest (a task-space move's joint motion
    there by IK from the neighbours' mean), and K interpolated there
    is checked as the nodes' spacing is (:func:`stiffness_miss`): beyond :data:`MOVE_BETWEEN_MISS` the
    output step is too coarse for how fast the links turn.

    Raises:
        StudyError: Beyond :data:`MOVE_BETWEEN_REFUSED` (the march then does not hold: on the seed arm
            it grows without bound), naming ``trajectory.output_step_s``.
    """
    if len(nodes.nodes) < 2 or nodes.nodes[1] != 1:  # spaced nodes are checked
        return ""
    study, traj, arm = run.study, run.study.trajectory, run.arm
    n = rigid.time_s.size
    intervals = np.arange(max(1, min(still, n - 1)))
    if intervals.size > MOVE_CHECKS:  # half spread over the move, half where the links turn fastest
        spread = intervals[np.linspace(0, intervals.size - 1, MOVE_CHECKS // 2).round().astype(int)]
        rate = np.linalg.norm(rigid.omega_world, axis=-1).max(axis=-1)
        turn = np.maximum(rate[intervals], rate[intervals + 1])
        turn[spread] = -1.0  # taken already
        fastest = intervals[np.argsort(-turn, kind="stable")[: MOVE_CHECKS - spread.size]]
        intervals = np.sort(np.concatenate([spread, fastest]))
    middle = 2 * intervals + 1  # among the samples and the middle instants between them
    dt = float(rigid.time_s[1] - rigid.time_s[0])
    if traj.in_joint_space:
        joints = joint_motion(arm, traj, 2 * n).take(middle)
        path = joint_task_path(arm, traj, study.payload, joints)
    else:
        import pinocchio as pin

        path = move_task_path(traj, study.payload, 2 * n).take(middle)
        guesses = np.array([pin.interpolate(arm.model, rigid.q[k], rigid.q[k + 1], 0.5) for k in intervals])
        try:
            joints = solve_ik(arm, path, study.ik, study.initial_q_rad, guesses=guesses)
        except (Singular, Unreachable, IKNotConverged) as exc:  # its sample: an index into `intervals`
            k, cause = int(intervals[exc.sample]), re.sub(r"^sample \d+: ", "", str(exc))
            raise StudyError(
                f"trajectory.output_step_s = {dt:g} s: between output samples {k} and {k + 1} (at "
                f"t = {float(path.time_s[exc.sample]):g} s) {cause}; the samples step over it: give a "
                "smaller output step to see where the path fails",
                key="trajectory.output_step_s",
            ) from None
    at = _structure(run, rigid_motion(arm, path, joints), not solved.planar)
    miss = _stiffness_miss(run, solved, nodes, at, intervals + 0.5)
    if miss <= MOVE_BETWEEN_MISS:
        return ""
    turn = float(np.linalg.norm(rigid.omega_world, axis=-1).max()) * dt
    text = (
        f"the links turn by up to {turn:.3g} rad between two output samples: the stiffness interpolated "
        f"between them (which the time steps between the samples see) changes the quasi-static "
        f"deflection by up to {miss:.2g} of its size"
    )
    if miss > MOVE_BETWEEN_REFUSED:
        raise StudyError(
            f"trajectory.output_step_s = {dt:g} s is too coarse for this move: {text}, and the march does "
            f"not hold beyond {MOVE_BETWEEN_REFUSED:g}; give a smaller output step",
            key="trajectory.output_step_s",
        )
    return f"{text}; a smaller trajectory.output_step_s (now {dt:g} s) resolves it"


def _move_structure(
    run: _Run, rigid: RigidMotion, loads: ArmStructure, still: int
) -> tuple[MoveNodes, ArmStructure, tuple[ArmStructure, NDArray[np.float64]] | None]:
    """A move's nodes and its structure there, the spacing narrowed until the stiffness between them holds.

    :func:`move_nodes` gives the first spacing (a small turn of the fastest link); the stiffness is then
    checked at the middle samples of up to :data:`MOVE_CHECKS` node intervals
    (:func:`stiffness_miss`): while the interpolated K changes the quasi-static deflection there by
    more than :data:`MOVE_STIFFNESS_MISS`, the spacing shrinks (at least by half, to where the miss,
    which goes with its 4th power, would hold).

    Returns the nodes, the structure at the built ones and, with ``analysis.geometric_stiffness``,
    :func:`with_geometric` of it (formed once: the checks and the solver use it).
    """
    nodes = move_nodes(rigid, still=still)
    while True:
        built = nodes.nodes[: nodes.built]
        _memory_check(
            run,
            run.arm,
            len(built),
            "trajectory.output_step_s",
            spatial=not loads.planar,
            series=len(rigid.time_s),
        )
        structure = _matrices_at(run, loads, built)
        stiffened = with_geometric(structure) if run.study.analysis.geometric_stiffness else None
        spacing = int(nodes.nodes[1] - nodes.nodes[0]) if len(nodes.nodes) > 1 else 1
        checks = check_samples(nodes, MOVE_CHECKS)
        if spacing == 1 or not checks.size:
            return nodes, structure, stiffened
        at = _matrices_at(run, loads, checks)
        miss = _stiffness_miss(run, structure if stiffened is None else stiffened[0], nodes, at, checks)
        if miss <= MOVE_STIFFNESS_MISS:
            return nodes, structure, stiffened
        # the interpolation error goes with the spacing to the 4th power: aim there, at least halve
        aim = int(spacing * (MOVE_STIFFNESS_MISS / miss) ** 0.25)
        nodes = uniform_nodes(rigid.time_s.size, max(1, min(spacing // 2, aim)), still)


def _matrices_at(run: _Run, loads: ArmStructure, samples: NDArray[np.int64]) -> ArmStructure:
    """The move's structure at some of its samples, its matrices assembled from the loads' build there."""
    t0 = time.perf_counter()
    structure = loads.at(samples)
    run.timed("structure", t0)
    return structure


def _stiffness_miss(
    run: _Run, solved: ArmStructure, nodes: MoveNodes, at: ArmStructure, instants: NDArray[Any]
) -> float:
    """:func:`stiffness_miss` of the stiffness the solver uses.

    With ``analysis.geometric_stiffness`` that is K + K_G: ``solved`` holds it at the nodes, and it is
    formed at ``at`` here (0 when K + K_G is singular at a checked instant: the analysis then names the
    buckling).
    """
    if run.study.analysis.geometric_stiffness:
        at = with_geometric(at)[0]
    try:
        return stiffness_miss(solved, nodes, at, instants)
    except (SingularStiffness, np.linalg.LinAlgError):
        return 0.0


def _quasistatic_move(run: _Run) -> Result:
    """A move by the quasi-static method: K u = f at every output sample."""
    study = run.study
    n = study.trajectory.samples
    _memory_check(run, run.arm, n, "trajectory.output_step_s", spatial=study.analysis.spatial, series=n)
    path, rigid = _rigid_stage(run, n)
    structure = _choose_structure(run, rigid)
    _memory_check(run, run.arm, n, "trajectory.output_step_s", spatial=not structure.planar, series=n)
    t0 = time.perf_counter()
    arm_modes = _arm_modes(study, structure)
    a = study.analysis
    response = elastic_response(
        structure,
        rigid,
        path.period_s,
        "quasistatic",
        a.damping_ratio,
        a.modes,
        geometric_stiffness=a.geometric_stiffness,
        arm_modes=arm_modes,
    )
    run.timed("solve", t0)
    return _result(run, path, rigid, structure, response, 1, n, arm_modes)


#: A move's first arm mode spans at least this many output steps, else it warns: the metrics are taken
#: at the samples, and the peak of a sine sampled m times a period can fall 1 - cos(pi / m) below
#: them (8: 7.6 %).
MOVE_STEPS_PER_PERIOD = 8


def _ringing_sampled(first_hz: float, step_s: float) -> str:
    """A warning when the output samples are too sparse for the first arm mode's ringing."""
    m = 1.0 / (first_hz * step_s)
    if m >= MOVE_STEPS_PER_PERIOD:
        return ""
    miss = f"by up to {1.0 - np.cos(np.pi / m):.0%}" if m >= 2.0 else "entirely"
    return (
        f"the first arm mode ({first_hz:.4g} Hz) rings with a period of {m:.3g} output steps: the largest "
        f"deflection and the residual vibration are taken at the samples and can miss its peaks {miss}; "
        f"a trajectory.output_step_s of at most {1.0 / (MOVE_STEPS_PER_PERIOD * first_hz):.2g} s "
        f"(now {step_s:g} s) samples it"
    )


#: A move's joint rate at its start (or a table's end) above this share of its peak rate is motion: the
#: analysis starts (or holds) it suddenly there. (A spline through a motion at rest at its ends, sampled
#: every 1 ms, has rates of about 2e-6 of the peak there: not motion.)
MOVING_RATE = 1e-3


def _moving_at_ends(run: _Run, rigid: RigidMotion) -> tuple[str, ...]:
    """Warnings when a move does not start at rest, or a joint table does not end at rest.

    A move is analysed from rest, undeformed at its first pose, and after the last row of a table the
    arm holds the last pose: motion at either end starts or stops suddenly there, and rings.
    """
    peak = float(np.abs(rigid.v).max())

    def moving(v: NDArray[np.float64]) -> str:  # the joint moving fastest at rates v, or ""
        if not peak or float(np.abs(v).max()) <= MOVING_RATE * peak:
            return ""
        j = int(np.argmax(np.abs(v)))
        return f"joint {run.arm.joint_names[j]!r} at {v[j]:.4g} rad/s"

    out = []
    start = moving(rigid.v[0])
    if start:
        out.append(
            f"the motion does not start at rest ({start} at t = 0): a move is analysed from rest, undeformed "
            "at its first pose, so it starts suddenly there and rings; begin the motion at rest, or give one "
            "period of a cycle (trajectory.periodic = true)"
        )
    traj = run.study.trajectory
    if traj.move is not None and traj.move.table is not None:  # a table's motion ends at its last row
        t_end, v_end = table_end_rates(run.arm, traj)
        end = moving(v_end) if t_end < rigid.time_s[-1] else ""  # held after it (no hold: no stop)
        if end:
            out.append(
                f"the motion does not end at rest ({end} at its last row, t = {t_end:g} s): the arm holds "
                "its last pose from there, so it stops suddenly and rings; end the motion at rest"
            )
    return tuple(out)


def _result(
    run: _Run,
    path: TaskPath,
    rigid: RigidMotion,
    structure: ArmStructure,
    response: Any,
    stride: int,
    steps: int,
    arm_modes: _Modes | None = None,
    matrices: ArmStructure | None = None,
) -> Result:
    """The result at the output samples, with the link table and the warnings.

    ``arm_modes``: the modes the response used at the first sample, when it had them (else solved here
    when the warnings need them). ``matrices``: the structure with K and M (a move's, at its nodes:
    the first of them the first sample, the last the last) when ``structure`` holds the loads alone.
    """
    matrices = structure if matrices is None else matrices
    t0 = time.perf_counter()
    out = slice(None, None, stride)
    traj = run.study.trajectory
    normal = traj.normal
    if traj.in_joint_space:  # no path plane given: the arm's plane, or world z
        normal = run.arm.plane_normal
    dev = deviation(
        rigid.end_position_m[out],
        response.end_deflection_m[out],
        path.deviation_direction[out],
        normal,
        magnitude=traj.in_joint_space,
    )
    move = _move_fields(run, matrices, response, path.time_s[out], dev.deflection_m) if traj.from_rest else {}
    alone = (run.arm.digest, run.study.analysis.timoshenko, structure.planar)
    frequencies = run.reuse("link frequencies", alone, lambda: _link_frequencies(structure))
    links = link_table(structure, response, frequencies)
    warnings = list(run.arm.notes) + _ik_warnings(run, path)
    warnings += _residual_check(run, matrices, rigid, response, path, stride)
    excited = None
    if run.arm.plane_normal is not None and not structure.planar:  # out-of-plane modes may rest
        count = len(response.arm_frequencies_hz)
        given = arm_modes is not None and arm_modes[1].shape[1] >= count
        shapes = arm_modes[1][:, :count] if given else fem.modes(matrices.K[0], matrices.M[0], count)[1]  # type: ignore[index]
        excited = [int(m) for m in excited_modes(shapes, structure.F)]
    if not traj.from_rest:  # a move has no period whose harmonics could meet a mode
        warnings += resonance_warnings(structure, path.period_s, response.arm_frequencies_hz, excited)
    warnings += large_deflection_warnings(links)
    warnings += _plausibility(run, structure, response, links, path, rigid, stride)
    run.timed("recovery", t0)
    names = run.arm.joint_names
    return Result(
        study=resolved_study(run.study, run.arm),
        time_s=path.time_s[out],
        joint_names=names,
        q_rad=angles_from_q(run.arm.model, rigid.q[out]),
        v_rad_s=rigid.v[out],
        a_rad_s2=rigid.a[out],
        tau_nm=rigid.tau[out],
        joint_wrench={name: rigid.wrench_in_joint[out, i + 1] for i, name in enumerate(names)},
        rigid_path_m=rigid.end_position_m[out],
        equilibrium_residual=max(rigid.equilibrium_residual, response.equilibrium_residual),
        timing_s=run.timing,
        max_abs_deflection_m=dev.max_abs_deflection_m,
        flexible_path_m=dev.flexible_path_m,
        deflection_m=dev.deflection_m,
        deflection_path_m=dev.deflection_path_m,
        end_rotation_rad=response.end_rotation_rad[out],
        deviation_m=dev.deviation_m,
        max_abs_deviation_m=dev.max_abs_deviation_m,
        rms_deviation_m=dev.rms_deviation_m,
        arm_frequencies_hz=response.arm_frequencies_hz,
        links=links,
        warnings=tuple(warnings),
        model="spatial" if run.spatial else "planar",
        model_reason=run.model_reason or None,
        **move,
        arm=run.arm,
        path=path,
        rigid=rigid,
        structure=structure,
        elastic=response,
        stride=stride,
        steps=steps,
    )


def _move_fields(
    run: _Run,
    structure: ArmStructure,
    response: Any,
    time_s: NDArray[np.float64],
    deflection: NDArray[np.float64],
) -> dict[str, Any]:
    """The result fields of a move: its metrics and the arm's frequencies at the last pose."""
    K, M, F = structure.K[-1], structure.M[-1], structure.F[-1]
    u_end = fem.static(K, F)
    trans, rot = world_fields(structure, u_end[None], slice(-1, None))
    static_end = end_deflection(
        trans[:, structure.end_node], rot[:, structure.end_node], structure.end_offset_m[-1:]
    )[0]
    move = run.study.trajectory.move
    assert move is not None
    metrics = move_metrics(
        time_s, deflection, static_end, move.move_end_s, run.study.analysis.settle_tolerance_m
    )
    count = min(run.study.analysis.modes, K.shape[0])
    return {
        "motion": "move",
        "move_end_s": metrics.move_end_s,
        "max_deflection_during_move_m": metrics.max_deflection_during_move_m,
        "residual_vibration_m": metrics.residual_vibration_m,
        "settling_time_s": metrics.settling_time_s,
        "static_end_deflection_m": metrics.static_end_deflection_m,
        "arm_frequencies_end_hz": fem.frequencies(K, M, count),
    }


#: The largest equilibrium residual accepted (relative; round-off is about 1e-12): above it the analysis
#: is refused unless ``analysis.allow_residual`` makes it a warning.
RESIDUAL_LIMIT = 1e-6


def _residual_check(
    run: _Run, structure: ArmStructure, rigid: RigidMotion, response: Any, path: TaskPath, stride: int
) -> list[str]:
    """Refuse (or, with ``analysis.allow_residual``, warn of) an equilibrium residual above the limit.

    The message names the sample, the joint and the likely cause.

    Raises:
        ModelError: The residual exceeds :data:`RESIDUAL_LIMIT` and ``analysis.allow_residual`` is false.
    """
    fe, free_body = float(response.equilibrium_residual), float(rigid.equilibrium_residual)
    if max(fe, free_body) <= RESIDUAL_LIMIT:
        return []
    if fe > RESIDUAL_LIMIT:
        k, joint = response.equilibrium_at
        name = run.arm.model.names[joint]
        where = f"at sample {k // stride} (t = {path.time_s[k]:.6g} s), the cut past joint {name!r}"
        K0 = structure.K[0]
        condition = float(np.linalg.cond(K0)) if K0.shape[0] <= 3000 else 0.0
        if condition * np.finfo(float).eps > 0.1 * RESIDUAL_LIMIT:
            cause = (
                f"the stiffness matrix is ill-conditioned (condition number {condition:.2g}: stiffnesses "
                "far apart, such as a joint stiffness far above or below the links' bending stiffness), "
                "so the solve loses the digits the check needs"
            )
        elif run.study.robot.mass_mode == "urdf":
            cause = (
                "links.mass = 'urdf': part of a link's URDF inertia cannot ride on its beam as a rigid body "
                "(try links.mass = 'section')"
            )
        else:
            cause = (
                "the beams' mass model differs from the link inertias of the Pinocchio model (a model "
                "built or changed in code: pass the arm that flexpin.build_arm returns)"
            )
        rigid_too = (
            f" (the rigid dynamics' own balance is off by {free_body:.3g} too)"
            if free_body > RESIDUAL_LIMIT
            else ""
        )
        text = (
            f"equilibrium residual {fe:.3g} > {RESIDUAL_LIMIT:g} {where}: the structure's loads do not "
            f"balance RNEA's joint wrench{rigid_too}; likely cause: {cause}"
        )
    else:
        text = (
            f"equilibrium residual {free_body:.3g} > {RESIDUAL_LIMIT:g} in the rigid dynamics (each body's "
            "d'Alembert balance against RNEA's joint wrenches); likely cause: the beams' mass model differs "
            "from the link inertias of the Pinocchio model, or a joint the serial-arm model does not follow "
            "(a mimic joint or a closed chain)"
        )
    if run.study.analysis.allow_residual:
        return [text + " (analysis.allow_residual = true)"]
    raise ModelError(text + "; analysis.allow_residual = true reports it as a warning instead")


def _plausibility(
    run: _Run,
    structure: ArmStructure,
    response: Any,
    links: dict[str, dict[str, float]],
    path: TaskPath,
    rigid: RigidMotion,
    stride: int,
) -> list[str]:
    """Safety factors in the link table, and warnings of low ones and of the URDF's joint limits."""
    out: list[str] = []
    beams = {b.name: b for b in run.arm.beams}
    strengths = [beams[m.name].material.yield_strength_pa for m in structure.links]
    minimum = run.study.analysis.min_safety_factor
    if any(s is not None for s in strengths):
        add_safety_factors(links, structure, response, strengths, path.time_s)
        out += safety_warnings(links, 1.0 if minimum is None else minimum)
    elif minimum is not None:
        raise StudyError(
            "analysis.min_safety_factor needs a yield strength: give material.yield_strength_pa",
            key="analysis.min_safety_factor",
        )
    if run.study.robot.check_limits:
        model, out_s = run.arm.model, slice(None, None, stride)
        out += limit_warnings(
            run.arm.joint_names,
            path.time_s[out_s],
            rigid.tau[out_s],
            rigid.v[out_s],
            np.asarray(model.effortLimit, dtype=float),
            np.asarray(model.velocityLimit, dtype=float),
        )
    return out


def _ik_warnings(run: _Run, path: TaskPath) -> list[str]:
    """The IK's warning of a poorly conditioned path (near a singularity), if any."""
    if run.joints is None:
        return []
    stride = max(1, path.time_s.size // run.joints.time_s.size)
    text = conditioning_warning(run.joints, path.position_m[::stride])
    return [text] if text else []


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

    Raises:
        FlexpinError: The study cannot be analysed; ``UsageError`` for arguments of the wrong type.
    """
    _check_arguments("analyze_rigid", study, arm, cache)
    with _numerics():
        return _analyze_rigid(study, arm, cache)


def _analyze_rigid(study: Study, arm: ArmModel | None, cache: AnalysisCache | None) -> Result:
    run = _start(study, arm, cache)
    path, rigid = _rigid_stage(run, study.trajectory.samples)
    names = run.arm.joint_names
    return Result(
        study=resolved_study(study, run.arm),
        time_s=path.time_s,
        joint_names=names,
        q_rad=angles_from_q(run.arm.model, rigid.q),
        v_rad_s=rigid.v,
        a_rad_s2=rigid.a,
        tau_nm=rigid.tau,
        joint_wrench={name: rigid.wrench_in_joint[:, i + 1] for i, name in enumerate(names)},
        rigid_path_m=rigid.end_position_m,
        equilibrium_residual=rigid.equilibrium_residual,
        timing_s=run.timing,
        warnings=(*run.arm.notes, *_ik_warnings(run, path)),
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

    Raises:
        FlexpinError: The study cannot be analysed; ``UsageError`` for arguments of the wrong type.
    """
    _check_arguments("natural_frequencies", study, arm)
    with _numerics():
        return _natural_frequencies(study, arm)


def _natural_frequencies(study: Study, arm: ArmModel | None) -> dict[str, Any]:
    run = _start(study, arm, None)
    _memory_check(run, run.arm, study.trajectory.samples, spatial=study.analysis.spatial)
    _, rigid = _rigid_stage(run, study.trajectory.samples)
    structure = _choose_structure(run, rigid)
    K, M = structure.K[0], structure.M[0]
    freqs, _ = fem.modes(K, M, min(study.analysis.modes, K.shape[0]))
    return {
        "schema": "flexpin.modes/1",
        "model": "spatial" if run.spatial else "planar",
        "arm_frequencies_hz": [float(f) for f in freqs],
        "links": {
            mesh.name: {"first_frequency_hz": link_frequency_hz(structure, k)}
            for k, mesh in enumerate(structure.links)
        },
    }
