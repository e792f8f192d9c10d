"""Elastic response of the whole arm over one period of its motion.

Solves M(t) u'' + C(t) u' + K(t) u = f(t) on the :class:`~flexpin.elastic.whole_arm.ArmStructure` with the
study's method (``periodic`` steady state, ``quasistatic`` K u = f per sample, or ``transient`` from rest
over ``cycles`` periods, the last kept), with stiffness-proportional damping C = beta K(t), beta =
2 zeta / omega_1, omega_1 the first arm mode at the first sample that the loads excite. Also checks the
loads: the internal wrench of the quasi-static structure at the cut past each flexible link's root joint
must equal the wrench RNEA says the joint transmits (Pinocchio ``data.f``), whatever the stiffness.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin import fem
from flexpin.base.fourier import resample, spectral_tail
from flexpin.elastic.damping import corotational_damping
from flexpin.elastic.deflection import end_deflection
from flexpin.elastic.equilibrium import equilibrium_worst
from flexpin.elastic.geometric import check_buckling, with_geometric
from flexpin.elastic.whole_arm import ArmStructure
from flexpin.errors import SingularStiffness
from flexpin.fem.reduction import excited_modes
from flexpin.fem.series import CholeskyFactors

__all__ = ["ElasticResponse", "elastic_response", "resolves_in_time", "world_fields", "TIME_RESOLUTION_TAIL"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ElasticResponse:
    """What the FE stage hands on (at the structure's N samples).

    Attributes:
        translation_m: (N, n_nodes, 3) elastic translation of every node, world axes [m].
        rotation_rad: (N, n_nodes, 3) small elastic rotation of every node, world axes [rad].
        end_deflection_m: (N, 3) elastic displacement of the end frame [m].
        end_rotation_rad: (N, 3) small elastic rotation of the end frame, world axes [rad] (that of
            the node it hangs on: the end frame is rigidly attached to it).
        end_forces: (N, n_el, 2, dpn) forces the nodes exert on each element, element frame.
        stress_pa: (N, n_el) largest extreme-fibre stress of each element [Pa].
        peak_stress_pa: (n_el,) the largest stress of each element over the solver's steps [Pa]
            (between the N samples: from the trigonometric interpolant of the end forces).
        peak_translation_m: (n_nodes,) the largest elastic translation of each node over the solver's
            steps [m] (likewise).
        arm_frequencies_hz: Natural frequencies of the arm frozen at the first sample [Hz].
        damping_beta_s: The stiffness-proportional damping coefficient beta [s] (0 for the
            quasi-static method, where no damping acts).
        equilibrium_residual: Relative difference of the joint-cut wrenches from RNEA's.
        equilibrium_at: ``(sample, joint_id)`` where that difference is largest.
    """

    translation_m: FloatArray
    rotation_rad: FloatArray
    end_deflection_m: FloatArray
    end_rotation_rad: FloatArray
    end_forces: FloatArray = field(repr=False)
    stress_pa: FloatArray = field(repr=False)
    peak_stress_pa: FloatArray = field(repr=False)
    peak_translation_m: FloatArray = field(repr=False)
    arm_frequencies_hz: FloatArray
    damping_beta_s: float
    equilibrium_residual: float
    equilibrium_at: tuple[int, int] = (0, 0)


def world_fields(structure: ArmStructure, u_free: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Nodal translations and rotations in world axes from free-dof vectors (N, nf)."""
    full = fem.expand(structure.frame, structure.frame_dofs(u_free))  # (N, n, dpn) FE coordinates
    P = structure.world_to_fe
    if structure.planar:
        zeros = np.zeros(full.shape[:2])
        trans = np.stack([full[..., 0], full[..., 1], zeros], axis=-1)
        rot = np.stack([zeros, zeros, full[..., 2]], axis=-1)
    else:
        trans, rot = full[..., :3], full[..., 3:]
    return trans @ P, rot @ P  # FE -> world: v_world = P^T v_fe


#: The spectral tail (:func:`flexpin.base.fourier.spectral_tail`) below which samples resolve a structure
#: in time.
TIME_RESOLUTION_TAIL = 1e-4


def resolves_in_time(structure: ArmStructure, tail: float = TIME_RESOLUTION_TAIL) -> bool:
    """Whether the structure's N samples resolve its motion in time.

    They do when the matrices and loads between the samples follow from trigonometric interpolation to
    about ``tail`` of their size (:func:`flexpin.base.fourier.spectral_tail`). Checked on what the
    solvers see: K, M, the loads and the element axes and angular velocities (the co-rotational
    damping); smooth motions (a circle, a smooth line) pass at 32 samples per period, abrupt loads (the
    seed line's switching payload) do not.
    """
    stacks = (structure.K, structure.M, structure.F, structure.element_axes, structure.element_omega)
    return all(spectral_tail(A) <= tail for A in stacks)


def _dynamic_u(
    structure: ArmStructure,
    u_qs: FloatArray,
    factors: CholeskyFactors | None,
    beta: float,
    period_s: float,
    method: str,
    cycles: int,
    steps: int,
    reduced: bool,
    rest_load: FloatArray | None = None,
) -> FloatArray:
    """The displacements at the samples: the periodic orbit, or the transient's last period from rest.

    With ``rest_load`` (a move): marched once from rest in static equilibrium under that load, K and C
    cubic in time between the samples (they turn with the links: linear interpolation would leak a
    fast-turning slender link's axial stiffness into its bending), M and the loads linear. Reduced:
    solved on the Ritz basis, u recovered by the mode-acceleration method.
    """
    K, M, F = structure.K, structure.M, structure.F
    basis = fem.ritz_basis(K, M, F, static_u=u_qs, factors=factors) if reduced else None
    if basis is not None and basis.shape[1] == 0:  # no load acts: nothing moves
        return np.zeros_like(F)
    G = corotational_damping(structure, beta)
    if basis is None:  # what the solver marches: the full model, or its projection
        Kd, Md, Cd, Fd = K + G, M, beta * K, F
    else:  # G first, while the stack it was just written to is in the cache
        (Gr,) = fem.project(basis, G)
        Kr, Md, Fd = fem.project(basis, K, M, F)
        Kd, Cd = Kr + Gr, beta * Kr
    n = F.shape[0]
    sub, between = steps // n, "trigonometric"
    if rest_load is not None:  # the reduced system's own static equilibrium under the rest load
        K0 = K[0] if basis is None else Kr[0]
        f0 = rest_load if basis is None else rest_load @ basis
        u0 = np.linalg.solve(K0, f0)
        orbit = fem.transient_series(Md, Cd, Kd, Fd, period_s, 1, u0=u0, substeps=sub, interpolation="cubic")
    elif method == "periodic":
        orbit = fem.periodic_series(Md, Cd, Kd, Fd, period_s, sub, interpolation=between)
    else:
        orbit = fem.transient_series(Md, Cd, Kd, Fd, period_s, cycles, substeps=sub, interpolation=between)
        orbit = orbit.last(n)
    if basis is None:
        return orbit.u
    # C = beta K given as K and beta: no (N, nf, nf) beta K (600 MB at 32768 samples)
    return fem.mode_acceleration(K, M, K, F, basis, orbit, G, factors, damping_scale=beta)


def elastic_response(
    structure: ArmStructure,
    rigid: Any,
    period_s: float,
    method: str = "periodic",
    damping_ratio: float = 0.02,
    modes: int = 6,
    cycles: int = 20,
    geometric_stiffness: bool = False,
    reduced: bool = True,
    check_every: int = 1,
    steps: int | None = None,
    arm_modes: tuple[FloatArray, FloatArray] | None = None,
    rest_load: FloatArray | None = None,
) -> ElasticResponse:
    """Solve the arm's elastic motion and recover what the result needs.

    Args:
        structure: The whole arm at N samples of one period.
        rigid: The rigid motion at the same samples (for the equilibrium check).
        period_s: The period T [s].
        method: ``"periodic"``, ``"quasistatic"`` or ``"transient"``.
        damping_ratio: zeta of the first arm mode.
        modes: How many arm frequencies to report.
        cycles: Periods of the transient from rest (the last is kept).
        geometric_stiffness: Add the geometric stiffness of the quasi-static axial forces
            (centrifugal stiffening of fast-spinning links).
        reduced: Solve the dynamic methods on a basis of load-dependent Ritz vectors
            (:func:`flexpin.fem.ritz_basis`) and recover u by the mode-acceleration method
            (:func:`flexpin.fem.mode_acceleration`) instead of solving the full model.
        check_every: Check the equilibrium at every n-th sample (the output samples suffice).
        steps: Time steps per period of the dynamic methods, a multiple of the structure's N samples
            (default N): the Newmark step maps of the (reduced) system are interpolated
            trigonometrically between the samples (exact when :func:`resolves_in_time` holds); the
            response is kept at the N samples.
        arm_modes: ``fem.modes(K[0], M[0], min(modes, nf))`` of the structure solved (after the
            geometric stiffness), when the caller has it already.
        rest_load: (nf,) for a move from rest (``transient``): the load on the arm at rest before the
            motion starts (gravity, a payload force); the march starts at rest in static equilibrium
            under it and runs once over the N samples (not periodic: linear in time between them).

    Returns:
        The :class:`ElasticResponse`.
    """
    samples = structure.F.shape[0]
    fine = samples if steps is None else int(steps)
    if fine % samples:
        raise ValueError(f"elastic_response: steps = {fine} is not a multiple of the {samples} samples")
    if method not in ("quasistatic", "periodic", "transient"):  # validated by the study; a guard
        raise ValueError(f"unknown analysis method {method!r}")
    axial, linear = None, structure
    if geometric_stiffness:  # K + K_G, factored below (a failure there is diagnosed as buckling)
        structure, axial = with_geometric(structure)
    try:  # K u = f: the quasi-static response, the Ritz basis, the equilibrium check
        u_qs, factors = fem.factor_and_solve(structure.K, structure.F)
    except SingularStiffness:
        if axial is not None:
            check_buckling(structure, structure.K, axial)  # names the most compressed link
        raise
    # the check holds for the linear statics K u = f (geometric stiffness adds second-order forces
    # RNEA does not see): with K_G it solves K u = f again at the checked samples
    u_static = u_qs[::check_every] if axial is None else None
    K0, M0 = structure.K[0], structure.M[0]
    count = min(modes, K0.shape[0])
    if method == "quasistatic":  # no damping acts: the arm's frequencies alone, for the result
        freqs = fem.frequencies(K0, M0, count) if arm_modes is None else arm_modes[0]
        beta, u = 0.0, u_qs
    else:
        freqs, shapes = fem.modes(K0, M0, count) if arm_modes is None else arm_modes
        # the damping ratio holds for the first mode the loads excite (a planar arm analysed in 3D
        # keeps its out-of-plane modes at rest, and they do not set the damping)
        excited = excited_modes(shapes, structure.F)
        beta = 2.0 * damping_ratio / (2.0 * np.pi * float(freqs[excited[0] if excited.size else 0]))
        u = _dynamic_u(structure, u_qs, factors, beta, period_s, method, cycles, fine, reduced, rest_load)
    del factors  # N factors of nf^2 values: not kept through the recovery
    ends = fem.end_forces(
        structure.frame, structure.frame_dofs(u), structure.element_axes, structure.element_loads
    )
    static_ends = ends if method == "quasistatic" and check_every == 1 and axial is None else None
    stress = fem.stresses(structure.frame, ends)
    trans, rot = world_fields(structure, u)
    end = end_deflection(trans[:, structure.end_node], rot[:, structure.end_node], structure.end_offset_m)
    peak_stress, peak_trans = stress.max(axis=0), np.linalg.norm(trans, axis=-1).max(axis=0)
    if fine > len(u) and rest_load is None:  # the resolved response between the samples
        peak_stress = fem.stresses(structure.frame, resample(ends, fine)).max(axis=0)
        peak_trans = np.linalg.norm(resample(trans, fine), axis=-1).max(axis=0)
    residual, at_sample, at_joint = equilibrium_worst(linear, rigid, check_every, u_static, static_ends)
    return ElasticResponse(
        translation_m=trans,
        rotation_rad=rot,
        end_deflection_m=end,
        end_rotation_rad=rot[:, structure.end_node],
        end_forces=ends,
        stress_pa=stress,
        peak_stress_pa=peak_stress,
        peak_translation_m=peak_trans,
        arm_frequencies_hz=np.asarray(freqs, dtype=float),
        damping_beta_s=float(beta),
        equilibrium_residual=residual,
        equilibrium_at=(at_sample, at_joint),
    )
