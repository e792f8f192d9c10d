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

__all__ = [
    "ElasticResponse",
    "MoveNodes",
    "elastic_response",
    "move_response",
    "resolves_in_time",
    "world_fields",
    "TIME_RESOLUTION_TAIL",
]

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


def world_fields(
    structure: ArmStructure, u_free: FloatArray, k: slice = slice(None)
) -> tuple[FloatArray, FloatArray]:
    """Nodal translations and rotations in world axes from free-dof vectors (n, nf) at samples ``k``."""
    full = fem.expand(structure.frame, structure.frame_dofs(u_free, k))  # (n, nodes, dpn) FE coordinates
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
) -> FloatArray:
    """The displacements at the samples: the periodic orbit, or the transient's last period from rest.

    Reduced: solved on the Ritz basis, u recovered by the mode-acceleration method.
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
    if method == "periodic":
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

    Returns:
        The :class:`ElasticResponse`.
    """
    samples = structure.F.shape[0]
    fine = samples if steps is None else int(steps)
    if fine % samples:
        raise ValueError(f"elastic_response: steps = {fine} is not a multiple of the {samples} samples")
    if method not in ("quasistatic", "periodic", "transient"):  # validated by the study; a guard
        raise ValueError(f"unknown analysis method {method!r}")
    linear = structure
    structure, axial, u_qs, factors = _statics(structure, geometric_stiffness)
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
        beta = _damping_beta(freqs, shapes, structure.F, damping_ratio)
        u = _dynamic_u(structure, u_qs, factors, beta, period_s, method, cycles, fine, reduced)
    del factors  # N factors of nf^2 values: not kept through the recovery
    ends = fem.end_forces(
        structure.frame, structure.frame_dofs(u), structure.element_axes, structure.element_loads
    )
    static_ends = ends if method == "quasistatic" and check_every == 1 and axial is None else None
    residual, at_sample, at_joint = equilibrium_worst(linear, rigid, check_every, u_static, static_ends)
    return _fields(structure, u, ends, fine, freqs, beta, residual, (at_sample, at_joint))


def _statics(
    structure: ArmStructure,
    geometric_stiffness: bool,
    stiffened: tuple[ArmStructure, FloatArray] | None = None,
) -> tuple[ArmStructure, FloatArray | None, FloatArray, CholeskyFactors | None]:
    """The structure solved (with K + K_G when asked), its axial forces, K u = f and K's factors.

    K u = f gives the quasi-static response, the Ritz basis and the equilibrium check; a K + K_G that
    cannot be factored is diagnosed as buckling (the most compressed link named). ``stiffened``:
    :func:`with_geometric` of ``structure`` when the caller has it.
    """
    axial = None
    if geometric_stiffness:
        structure, axial = with_geometric(structure) if stiffened is None else stiffened
    try:
        u_qs, factors = fem.factor_and_solve(structure.K, structure.F)
    except SingularStiffness:
        if axial is not None:
            check_buckling(structure, structure.K, axial)
        raise
    return structure, axial, u_qs, factors


def _damping_beta(freqs: FloatArray, shapes: FloatArray, F: FloatArray, damping_ratio: float) -> float:
    """The damping coefficient beta = 2 zeta / omega of the first mode the loads F excite.

    A planar arm analysed in 3D keeps its out-of-plane modes at rest, and they do not set the damping.
    """
    excited = excited_modes(shapes, F)
    return 2.0 * damping_ratio / (2.0 * np.pi * float(freqs[excited[0] if excited.size else 0]))


def _fields(
    structure: ArmStructure,
    u: FloatArray,
    ends: FloatArray,
    fine: int,
    freqs: FloatArray,
    beta: float,
    residual: float,
    at: tuple[int, int],
) -> ElasticResponse:
    """The response's fields at the structure's samples from the free-dof displacements u (N, nf).

    ``fine`` > N: the peaks are those of the trigonometric interpolant at ``fine`` instants (a periodic
    response resolved between its samples).
    """
    stress = fem.stresses(structure.frame, ends)
    trans, rot = world_fields(structure, u)
    end = end_deflection(trans[:, structure.end_node], rot[:, structure.end_node], structure.end_offset_m)
    peak_stress, peak_trans = stress.max(axis=0), np.linalg.norm(trans, axis=-1).max(axis=0)
    if fine > len(u):  # the resolved response between the samples
        peak_stress = fem.stresses(structure.frame, resample(ends, fine)).max(axis=0)
        peak_trans = np.linalg.norm(resample(trans, fine), axis=-1).max(axis=0)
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
        equilibrium_at=at,
    )


@dataclass(frozen=True)
class MoveNodes:
    """The samples of a move at which its structure's matrices are built (its nodes in time).

    Attributes:
        nodes: (n_nodes,) increasing output-sample indices, 0 first and N - 1 last.
        built: How many of the first nodes the matrices are built at; the nodes after them lie in the
            final rest, whose matrices are those of node ``built - 1``.
        still_from: The index of the first node in the final rest (``None``: the motion does not end at
            rest over two nodes); from it on the matrices are constant.
    """

    nodes: NDArray[np.int64]
    built: int
    still_from: int | None = None

    def of_built(self) -> NDArray[np.int64]:
        """For each node, the built node whose matrices it has."""
        return np.minimum(np.arange(len(self.nodes)), self.built - 1)


def move_response(
    structure: ArmStructure,
    loads: ArmStructure,
    rigid_nodes: Any,
    nodes: MoveNodes,
    step_s: float,
    rest_load: FloatArray,
    damping_ratio: float = 0.02,
    modes: int = 6,
    geometric_stiffness: bool = False,
    substeps: int = 1,
    arm_modes: tuple[FloatArray, FloatArray] | None = None,
    stiffened: tuple[ArmStructure, FloatArray] | None = None,
) -> ElasticResponse:
    """The arm's response to a move from rest, at every output sample.

    The matrices come from ``structure``, built at the first ``nodes.built`` nodes (K, M, the
    co-rotational damping, the geometric stiffness); the loads and the element frames from ``loads``,
    built at every output sample. The march (:func:`flexpin.fem.march_from_rest`) starts at rest in
    static equilibrium under ``rest_load`` and runs on the Ritz basis of the nodes' quasi-static
    deflections, with the step maps interpolated between the nodes. u is recovered at every sample by
    the mode-acceleration method with the nodes' matrices interpolated in the same way:
    u_k = sum_j w_kj K_j^-1 (f_k - M_j Phi a_k - G_j Phi q_k) - beta Phi v_k (q, v, a the reduced
    coordinates and rates, G the co-rotational damping correction, w the Lagrange weights of sample k,
    :func:`flexpin.fem.lagrange_weights`; the stiffness-proportional damping force beta K Phi v needs no
    solve). With a node at every sample this is the mode-acceleration recovery of every sample.

    Args:
        structure: The arm at the built nodes (matrices and loads).
        loads: The arm at every output sample (``build_structure(..., matrices=False)``).
        rigid_nodes: The rigid motion at the built nodes (the equilibrium check).
        nodes: The nodes (:class:`MoveNodes`).
        step_s: The output sample interval [s].
        rest_load: (nf,) the load on the arm at rest before the motion (gravity, a payload force).
        damping_ratio: zeta of the first excited arm mode at the first pose.
        modes: How many arm frequencies to report.
        geometric_stiffness: Add the geometric stiffness of the quasi-static axial forces at each node.
        substeps: Newmark steps per output interval.
        arm_modes: ``fem.modes(K[0], M[0], ...)`` when the caller has them.
        stiffened: ``with_geometric(structure)`` when the caller has it (with ``geometric_stiffness``).

    Returns:
        The :class:`ElasticResponse` at every output sample; its equilibrium check ran at the built
        nodes (``equilibrium_at`` names an output sample).
    """
    linear = structure
    structure, axial, u_qs, factors = _statics(structure, geometric_stiffness, stiffened)
    K0, M0 = structure.K[0], structure.M[0]
    count = min(modes, K0.shape[0])
    freqs, shapes = fem.modes(K0, M0, count) if arm_modes is None else arm_modes
    beta = _damping_beta(freqs, shapes, loads.F, damping_ratio)
    u = _move_u(structure, loads.F, u_qs, factors, beta, nodes, step_s, rest_load, substeps)
    ends = fem.end_forces(loads.frame, loads.frame_dofs(u), loads.element_axes, loads.element_loads)
    residual, at_node, at_joint = equilibrium_worst(linear, rigid_nodes, 1, u_qs if axial is None else None)
    return _fields(loads, u, ends, len(u), freqs, beta, residual, (int(nodes.nodes[at_node]), at_joint))


def _move_u(
    structure: ArmStructure,
    F: FloatArray,
    u_qs: FloatArray,
    factors: CholeskyFactors | None,
    beta: float,
    nodes: MoveNodes,
    step_s: float,
    rest_load: FloatArray,
    substeps: int,
) -> FloatArray:
    """The free-dof displacements (N, nf) of a move at every output sample (see :func:`move_response`)."""
    K, M = structure.K, structure.M
    basis = fem.ritz_basis(K, M, structure.F, static_u=u_qs, factors=factors)
    if basis.shape[1] == 0:  # no load acts: nothing moves
        return np.zeros_like(F)
    G = corotational_damping(structure, beta)
    M_phi, G_phi = M @ basis, G @ basis  # at the built nodes
    Mr, Kr, Gr = (basis.T @ A for A in (M_phi, K @ basis, G_phi))
    pick = nodes.of_built()
    Kd, Cd, Md = (Kr + Gr)[pick], beta * Kr[pick], Mr[pick]
    u0 = np.linalg.solve(Kr[0], rest_load @ basis)  # the reduced system's static equilibrium at rest
    q = fem.march_from_rest(Md, Cd, Kd, F @ basis, step_s, u0, substeps, nodes.nodes, nodes.still_from)
    assert q.v is not None and q.a is not None  # a march gives the rates
    # the mode-acceleration recovery: each node's K^-1 (f - M Phi a - G Phi q) on the samples that lean on
    # it, weighted (K^-1 K Phi beta v = Phi beta v exactly)
    W = fem.lagrange_weights(nodes.nodes, np.arange(len(F)), nodes.still_from).tocsc()
    u = -beta * q.v @ basis.T
    for node in range(W.shape[1]):
        rows = W.indices[W.indptr[node] : W.indptr[node + 1]]
        if rows.size:
            j = int(pick[node])
            rhs = F[rows] - q.a[rows] @ M_phi[j].T - q.u[rows] @ G_phi[j].T
            u[rows] += W.data[W.indptr[node] : W.indptr[node + 1], None] * _solve_at(K, factors, j, rhs)
    return u


def _solve_at(K: FloatArray, factors: CholeskyFactors | None, j: int, f: FloatArray) -> FloatArray:
    """K_j^-1 f for the rows of f (m, nf): one solve with many right-hand sides."""
    if factors is None:
        return np.linalg.solve(K[j], f.T).T
    return factors.solve_many(f, j)
