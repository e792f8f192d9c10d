"""Elastic response of the whole arm over one period of its motion.

Solves M(t) u'' + C(t) u' + K(t) u = f(t) on the :class:`~flexpin.structure.ArmStructure` with the
study's method (``periodic`` steady state, ``quasistatic`` K u = f per sample, or ``transient`` from rest
over ``cycles`` periods, the last kept), with stiffness-proportional damping C = beta K(t), beta =
2 zeta / omega_1, omega_1 the first arm mode at the first sample that the loads excite. Also checks the
loads: the internal wrench of the quasi-static structure at the cut past each flexible link's root joint
must equal the wrench RNEA says the joint transmits (Pinocchio ``data.f``), whatever the stiffness.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack

from flexpin import fem
from flexpin._arrays import cross
from flexpin.deflection import end_deflection
from flexpin.errors import SingularStiffness
from flexpin.fem.reduction import excited_modes
from flexpin.structure import ArmStructure, joint_wrench_world

__all__ = [
    "ElasticResponse",
    "elastic_response",
    "corotational_damping",
    "cut_wrenches",
    "equilibrium_residual",
    "link_diagrams",
    "link_frequency_hz",
    "resonance_warnings",
    "resolves_in_time",
    "with_geometric_stiffness",
    "world_fields",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ElasticResponse:
    """What the FE stage hands on (at the structure's N samples).

    Attributes:
        translation_m: (N, n_nodes, 3) elastic translation of every node, world axes [m].
        rotation_rad: (N, n_nodes, 3) small elastic rotation of every node, world axes [rad].
        end_deflection_m: (N, 3) elastic displacement of the end frame [m].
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
    """

    translation_m: FloatArray
    rotation_rad: FloatArray
    end_deflection_m: FloatArray
    end_forces: FloatArray = field(repr=False)
    stress_pa: FloatArray = field(repr=False)
    peak_stress_pa: FloatArray = field(repr=False)
    peak_translation_m: FloatArray = field(repr=False)
    arm_frequencies_hz: FloatArray
    damping_beta_s: float
    equilibrium_residual: float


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


def _cut_wrenches_world(structure: ArmStructure, end_forces: FloatArray, k: slice) -> FloatArray:
    """(N, n_links, 6) wrench of the upstream structure on each link's subtree, about its root node."""
    planar = structure.planar
    out = []
    for b, (_, e) in enumerate(structure.cuts):
        f_loc = end_forces[:, e, 0]  # the node's force on the link's first element, element frame
        axes = structure.element_axes[k, e]
        if planar:
            force = np.einsum("nij,nj->ni", axes[:, :, :2], f_loc[:, :2])
            moment = np.zeros_like(force)
            moment[:, 2] = f_loc[:, 2]
            extra = structure.cut_loads[k, b]
            force[:, :2] -= extra[:, :2]
            moment[:, 2] -= extra[:, 2]
        else:
            force = np.einsum("nij,nj->ni", axes, f_loc[:, :3]) - structure.cut_loads[k, b, :3]
            moment = np.einsum("nij,nj->ni", axes, f_loc[:, 3:]) - structure.cut_loads[k, b, 3:]
        P = structure.world_to_fe
        out.append(np.concatenate([force @ P, moment @ P], axis=1))
    return np.stack(out, axis=1)


def cut_wrenches(
    structure: ArmStructure,
    rigid: Any,
    every: int = 1,
    u_static: FloatArray | None = None,
    end_forces: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Quasi-static internal wrench at the cut past each flexible link's root joint, and RNEA's.

    Both (N / every, n_links, 6), world axes, (force, moment about the link's root node); the first is
    the force the upstream structure exerts on the link's subtree under K u = f, the second Pinocchio's
    ``data.f`` of the link's joint transported to the same point. ``every``: use every n-th sample;
    ``u_static``: the solution of K u = f at those samples (N / every, nf) when already solved;
    ``end_forces``: its element end forces (:func:`flexpin.fem.end_forces`) when already recovered.
    """
    k = slice(None, None, every)
    ends = end_forces
    if ends is None:
        if u_static is None:
            u_static = fem.quasistatic_series(structure.K[k], structure.F[k]).u
        u = structure.frame_dofs(u_static, k)
        ends = fem.end_forces(structure.frame, u, structure.element_axes[k], structure.element_loads[k])
    cut = _cut_wrenches_world(structure, ends, k)
    ref = [
        joint_wrench_world(rigid, j, structure.node_positions_m[k, structure.links[b].nodes[0]], k)
        for b, (j, _) in enumerate(structure.cuts)
    ]
    return cut, np.stack(ref, axis=1)


def equilibrium_residual(
    structure: ArmStructure,
    rigid: Any,
    every: int = 1,
    u_static: FloatArray | None = None,
    end_forces: FloatArray | None = None,
) -> float:
    """Max relative difference between the quasi-static cut wrenches and RNEA's joint wrenches.

    Forces and moments are scaled separately by their largest magnitude over samples and joints; a
    planar structure is compared on what it carries (in-plane force, moment about the normal).
    ``every``, ``u_static``, ``end_forces``: as for :func:`cut_wrenches`.
    """
    cut, ref = cut_wrenches(structure, rigid, every, u_static, end_forces)
    if structure.planar:
        P = structure.world_to_fe
        ref = np.concatenate([ref[..., :3] @ P.T, ref[..., 3:] @ P.T], axis=-1)[..., [0, 1, 5]]
        cut = np.concatenate([cut[..., :3] @ P.T, cut[..., 3:] @ P.T], axis=-1)[..., [0, 1, 5]]
        groups = [slice(0, 2), slice(2, 3)]
    else:
        groups = [slice(0, 3), slice(3, 6)]
    worst = 0.0
    for g in groups:
        scale = max(float(np.max(np.linalg.norm(ref[..., g], axis=-1))), 1e-300)
        worst = max(worst, float(np.max(np.linalg.norm(cut[..., g] - ref[..., g], axis=-1))) / scale)
    return worst


def link_frequency_hz(structure: ArmStructure, link: int) -> float:
    """First natural frequency of one flexible link alone, clamped at its root [Hz].

    The link's elements form a chain along one straight axis, so its frequencies do not depend on
    where the link points: the element matrices of the frame (element frame) are assembled densely
    along the chain, the root node's dofs removed.
    """
    mesh = structure.links[link]
    frame = structure.frame
    k_el = np.asarray([frame.k_local[e] for e in mesh.elements])
    m_el = np.asarray([frame.m_local[e] for e in mesh.elements])
    return _clamped_chain_hz(frame.dpn, k_el.shape, k_el.tobytes(), m_el.tobytes())


@lru_cache(maxsize=64)
def _clamped_chain_hz(dpn: int, shape: tuple[int, ...], k_bytes: bytes, m_bytes: bytes) -> float:
    """First frequency [Hz] of a chain of element matrices (ne, ke, ke) clamped at its first node.

    Cached per the matrices: a sweep over speeds or paths asks for the same link again.
    """
    k_el, m_el = (np.frombuffer(b).reshape(shape) for b in (k_bytes, m_bytes))
    size = (shape[0] + 1) * dpn
    K, M = np.zeros((size, size)), np.zeros((size, size))
    for k in range(shape[0]):
        block = slice(k * dpn, (k + 2) * dpn)
        K[block, block] += k_el[k]
        M[block, block] += m_el[k]
    return float(fem.frequencies(K[dpn:, dpn:], M[dpn:, dpn:], 1)[0])


def resonance_warnings(structure: ArmStructure, period_s: float, arm_frequencies_hz: FloatArray) -> list[str]:
    """Harmonics of the load carrying > 1 % of the largest harmonic amplitude within 20 % of an arm mode."""
    spectrum = np.fft.rfft(structure.F, axis=0)
    amplitude = np.linalg.norm(spectrum, axis=1)[1:]
    if amplitude.size == 0 or amplitude.max() == 0.0:
        return []
    out = []
    for k in np.flatnonzero(amplitude > 0.01 * amplitude.max()):
        f_k = (k + 1) / period_s
        share = amplitude[k] / amplitude.max()
        for m, f_m in enumerate(arm_frequencies_hz):
            if abs(f_k - f_m) <= 0.2 * f_m:
                out.append(
                    f"resonance: harmonic {k + 1} of the motion ({f_k:.1f} Hz, {share:.0%} of the largest "
                    f"load harmonic) lies within {abs(f_k - f_m) / f_m:.0%} of arm mode {m + 1} "
                    f"({f_m:.1f} Hz); the response depends strongly on the damping"
                )
    return out


def link_diagrams(
    structure: ArmStructure, response: ElasticResponse, sample: int
) -> dict[str, dict[str, Any]]:
    """Internal forces along each flexible link at one sample, at both ends of every element.

    Section forces on the positive face (axial N > 0 in tension); in 3D the shear and bending moment
    are the magnitudes of their two components.

    Returns:
        Per link: ``s_m`` (distance from the link's root), ``axial_n``, ``shear_n``, ``moment_nm``,
        ``stress_pa`` (the element's largest extreme-fibre stress), arrays of length 2 n_el.
    """
    sec = fem.section_forces(response.end_forces[sample])  # (ne, 2, dpn)
    out: dict[str, dict[str, Any]] = {}
    for mesh in structure.links:
        f = sec[mesh.elements]  # (n_el, 2, dpn)
        if structure.planar:
            shear, moment = f[..., 1], f[..., 2]
        else:
            shear = np.hypot(f[..., 1], f[..., 2])
            moment = np.hypot(f[..., 4], f[..., 5])
        s = np.stack([mesh.s_m[:-1], mesh.s_m[1:]], axis=1)
        stress = np.repeat(response.stress_pa[sample, mesh.elements][:, None], 2, axis=1)
        out[mesh.name] = {
            "s_m": s.ravel(),
            "axial_n": f[..., 0].ravel(),
            "shear_n": shear.ravel(),
            "moment_nm": moment.ravel(),
            "stress_pa": stress.ravel(),
        }
    return out


def corotational_damping(structure: ArmStructure, beta: float) -> FloatArray:
    """The correction that makes stiffness-proportional damping act on strain rates only.

    An element's deformation rate is d/dt (T u) = T (u' - W u), W = blockdiag([omega]x) with omega the
    angular velocity of its link: a deflected link that merely rotates deforms at no rate. The damping
    force beta T^T K_loc d/dt(T u) = beta K u' + G u, G = -beta sum_e T^T K_loc W_loc T (W_loc: omega in
    the element frame). Without G, beta K u' would damp the rigid rotation of every deflection through
    the axial stiffness and create large spurious axial forces.

    Returns:
        (N, nf, nf) G, to be added to K(t) in the dynamic solvers (not in the quasi-static check).
    """
    if beta == 0.0:
        return np.zeros_like(structure.K)
    frame = structure.frame
    w_loc = np.einsum("neji,nej->nei", structure.element_axes, structure.element_omega)  # axes^T omega
    local = _times_rotation_rate(np.asarray(frame.k_local), w_loc, frame.planar)
    G = structure.frame_matrices(fem.transform_series(frame, local, structure.element_axes))
    G *= -beta
    return G


def _times_rotation_rate(k: FloatArray, w_loc: FloatArray, planar: bool) -> FloatArray:
    """The products k W_loc of element matrices k (ne, ke, ke) and element-frame rates (N, ne, 3).

    W_loc = blockdiag([omega]x) on the element's translation and rotation triples (planar: the in-plane
    rotation [[0, -w], [w, 0]] of each node's (ux, uy)). Column by column: row i of k [omega]x is
    k_i x omega on each triple, so no product with the mostly-zero W is formed.
    """
    n, ne = w_loc.shape[:2]
    if not planar:  # row i of k as (k_x, k_y, k_z) triples, each crossed with omega
        triples = k.reshape(1, ne, k.shape[1], -1, 3)
        return cross(triples, w_loc[:, :, None, None, :]).reshape(n, ne, *k.shape[1:])
    out = np.zeros((n, ne, *k.shape[1:]))
    w = w_loc[..., 2, None]
    for o in (0, 3):  # node i, node j: columns ux, uy
        out[..., o] = k[None, :, :, o + 1] * w
        out[..., o + 1] = -k[None, :, :, o] * w
    return out


def with_geometric_stiffness(structure: ArmStructure) -> ArmStructure:
    """The structure with K(t) + K_G(t), K_G from each element's quasi-static axial force N(t).

    N is the mean of the element's end section forces (tension positive); K_G is linear in N.

    Raises:
        SingularStiffness: K + K_G is not positive definite at some sample (a buckled arm).
    """
    with_kg, axial = _with_geometric(structure)
    _check_buckling(with_kg, with_kg.K, axial)
    return with_kg


def _with_geometric(structure: ArmStructure) -> tuple[ArmStructure, FloatArray]:
    """The structure with K + K_G (unchecked) and the elements' axial forces (N, ne) [N]."""
    frame = structure.frame
    u = structure.frame_dofs(fem.quasistatic_series(structure.K, structure.F).u)
    ends = fem.section_forces(fem.end_forces(frame, u, structure.element_axes, structure.element_loads))
    axial = 0.5 * (ends[:, :, 0, 0] + ends[:, :, 1, 0])  # (N, ne)
    unit = np.array([fem.geometric_stiffness_local(L, 1.0, frame.planar) for L in frame.lengths_m])
    K_G = structure.frame_matrices(
        fem.transform_series(frame, axial[:, :, None, None] * unit[None], structure.element_axes)
    )
    return replace(structure, K=structure.K + K_G), axial


def _check_buckling(structure: ArmStructure, K: FloatArray, axial_n: FloatArray) -> None:
    """Raise :class:`SingularStiffness` at the first sample where K + K_G is not positive definite.

    The message names the link with the largest compression there (``axial_n`` (N, ne) [N], tension
    positive): its axial force exceeds a buckling load of the arm.
    """
    for k in range(len(K)):  # LAPACK potrf per sample: a factor, or the first failing pivot
        c, info = lapack.dpotrf(K[k], lower=1)
        if info == 0 and fem.cholesky_pivots_ok(np.diagonal(c), K[k]):
            continue
        e = int(np.argmin(axial_n[k]))
        link = next((m.name for m in structure.links if e in m.elements), f"element {e}")
        raise SingularStiffness(
            f"sample {k}: with analysis.geometric_stiffness the stiffness is not positive definite: the "
            f"compressive axial forces exceed a buckling load of the arm ({link} carries "
            f"{-axial_n[k, e]:.3g} N of compression); slow the motion, stiffen the links or set "
            "analysis.geometric_stiffness = false"
        )


#: The spectral tail (:func:`flexpin.fem.spectral_tail`) below which samples resolve a structure in time.
TIME_RESOLUTION_TAIL = 1e-4


def resolves_in_time(structure: ArmStructure, tail: float = TIME_RESOLUTION_TAIL) -> bool:
    """Whether the structure's N samples resolve its motion in time.

    They do when the matrices and loads between the samples follow from trigonometric interpolation to
    about ``tail`` of their size (:func:`flexpin.fem.spectral_tail`). Checked on what the solvers see:
    K, M, the loads and the element axes and angular velocities (the co-rotational damping); smooth
    motions (a circle, a smooth line) pass at 32 samples per period, abrupt loads (the seed line's
    switching payload) do not.
    """
    stacks = (structure.K, structure.M, structure.F, structure.element_axes, structure.element_omega)
    return all(fem.spectral_tail(A) <= tail for A in stacks)


def _dynamic_u(
    structure: ArmStructure,
    u_qs: FloatArray,
    factors: fem.CholeskyFactors | None,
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
    axial = None
    if geometric_stiffness:  # K + K_G, factored below (a failure there is diagnosed as buckling)
        structure, axial = _with_geometric(structure)
    try:  # K u = f: the quasi-static response, the Ritz basis, the equilibrium check
        u_qs, factors = fem.factor_and_solve(structure.K, structure.F)
    except SingularStiffness:
        if axial is not None:
            _check_buckling(structure, structure.K, axial)  # names the most compressed link
        raise
    u_static = u_qs[::check_every]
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
        u = _dynamic_u(structure, u_qs, factors, beta, period_s, method, cycles, fine, reduced)
    del factors  # N factors of nf^2 values: not kept through the recovery
    ends = fem.end_forces(
        structure.frame, structure.frame_dofs(u), structure.element_axes, structure.element_loads
    )
    static_ends = ends if method == "quasistatic" and check_every == 1 else None  # for the check
    stress = fem.stresses(structure.frame, ends)
    trans, rot = world_fields(structure, u)
    end = end_deflection(trans[:, structure.end_node], rot[:, structure.end_node], structure.end_offset_m)
    peak_stress, peak_trans = stress.max(axis=0), np.linalg.norm(trans, axis=-1).max(axis=0)
    if fine > len(u):  # the resolved response between the samples
        peak_stress = fem.stresses(structure.frame, fem.resample(ends, fine)).max(axis=0)
        peak_trans = np.linalg.norm(fem.resample(trans, fine), axis=-1).max(axis=0)
    return ElasticResponse(
        translation_m=trans,
        rotation_rad=rot,
        end_deflection_m=end,
        end_forces=ends,
        stress_pa=stress,
        peak_stress_pa=peak_stress,
        peak_translation_m=peak_trans,
        arm_frequencies_hz=np.asarray(freqs, dtype=float),
        damping_beta_s=float(beta),
        equilibrium_residual=equilibrium_residual(structure, rigid, check_every, u_static, static_ends),
    )
