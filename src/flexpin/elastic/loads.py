"""What the rigid motion puts on the elastic structure: beam properties, element frames, d'Alembert loads.

Per element, the distributed load of the rigid motion is ``q(s) = mu (g - a(s))`` with
``a(s) = a_O + alpha x r + omega x (omega x r)`` linear along the element, as consistent nodal loads; a
spatial beam also carries the torsional inertia moment per length ``-(I_t alpha_e + omega_e x I_t omega)``
(``I_t = mu / A (Iy + Iz)``, about its axis). Rigid bodies riding on the structure load it with their
d'Alembert wrench and add their spatial inertia to the node they hang on.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin import fem
from flexpin.base.arrays import cross
from flexpin.motion.dynamics import RigidMotion
from flexpin.motion.rigidbody import point_acceleration, shift_inertia, spatial_inertia
from flexpin.robot.model import LinkBeam

__all__ = [
    "plane_basis",
    "element_frames",
    "beam_properties",
    "beam_loads",
    "psd_part",
    "subtree_inertia_world",
    "joint_wrench_world",
]

FloatArray = NDArray[np.float64]


def plane_basis(normal: FloatArray) -> FloatArray:
    """Rows: FE x, y, z in world axes, with FE z = the plane normal and FE x near world x."""
    z = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    if np.linalg.norm(x) < 1e-6:
        x = np.array([0.0, 1.0, 0.0]) - z[1] * z
    x /= np.linalg.norm(x)
    return np.vstack([x, cross(z, x), z])


def element_frames(P: FloatArray, axes_w: FloatArray, planar: bool) -> tuple[FloatArray, bool]:
    """A link's element frames (N, 3, 3) in FE coordinates, columns x, y, z, and the planar y-z swap.

    Planar: x is the beam axis in the plane, z the plane normal, y = z x x; the section's y and z swap
    when its beam y axis is nearer the plane normal than its z axis (in-plane bending about FE z).
    """
    if not planar:
        return P @ axes_w, False
    ex = axes_w[:, :, 0] @ P.T
    frame = np.zeros((len(ex), 3, 3))
    frame[:, :, 0] = ex
    frame[:, 0, 1], frame[:, 1, 1] = -ex[:, 1], ex[:, 0]  # z x x with z = (0, 0, 1)
    frame[:, 2, 2] = 1.0
    normal_w = P[2]
    swap = abs(axes_w[0, :, 1] @ normal_w) > abs(axes_w[0, :, 2] @ normal_w)
    return frame, bool(swap)


def beam_properties(beam: LinkBeam, planar_swap: bool = False) -> fem.BeamProperties:
    """FE properties of a link's beam; ``planar_swap`` exchanges y and z (in-plane bending about y)."""
    s, mat = beam.section, beam.material
    iy, iz, cy, cz, ky, kz = (
        s.iy_m4,
        s.iz_m4,
        s.extreme_y_m,
        s.extreme_z_m,
        s.shear_factor_y,
        s.shear_factor_z,
    )
    if planar_swap:
        iy, iz, cy, cz, ky, kz = iz, iy, cz, cy, kz, ky
    return fem.BeamProperties(
        youngs_modulus_pa=mat.youngs_modulus_pa,
        shear_modulus_pa=mat.shear_modulus_pa,
        density_kg_m3=mat.density_kg_m3,
        area_m2=s.area_m2,
        iy_m4=iy,
        iz_m4=iz,
        j_m4=s.j_m4,
        shear_factor_y=ky,
        shear_factor_z=kz,
        extreme_y_m=cy,
        extreme_z_m=cz,
        torsion_radius_m=s.torsion_radius_m,
        mass_per_length_kg_m=float(beam.mass_per_length_kg_m),
    )


def _to_frame(frame: FloatArray, P: FloatArray, v: FloatArray) -> FloatArray:
    """Components in element frames, frame^T P v, of world vectors v (N, n, 3); frame (N, 3, 3)."""
    return v @ (P.T @ frame)


def beam_loads(
    rigid: RigidMotion,
    beam: LinkBeam,
    prop: fem.BeamProperties,
    frame: FloatArray,
    P: FloatArray,
    node_world: FloatArray,
    g_world: FloatArray,
    maps: tuple[FloatArray, FloatArray],
) -> FloatArray:
    """Consistent element loads of a link's d'Alembert loads (distributed inertia, gravity, torsion).

    Args:
        rigid: The rigid motion (N samples).
        beam: The link's beam.
        prop: Its FE properties.
        frame: (N, 3, 3) its element frames (FE coordinates).
        P: (3, 3) world to FE rotation.
        node_world: (N, n_el + 1, 3) rigid positions of its nodes [m].
        g_world: Gravity [m/s^2].
        maps: :func:`flexpin.fem.linear_load_maps` of the link's element length (planar or not).

    Returns:
        (N, n_el, 2 dpn) element loads in element frames [N, N m].
    """
    i = beam.joint_id
    r = node_world - rigid.position_joint_m[:, i, None, :]
    acc = point_acceleration(
        rigid.acceleration_origin_world[:, i], rigid.omega_world[:, i], rigid.alpha_world[:, i], r
    )
    q_local = _to_frame(frame, P, prop.mu_kg_m * (g_world[None, None, :] - acc))
    Bq, Bm = maps
    planar = Bm.shape[1] == 2
    nq = 2 if planar else 3
    f_el = np.concatenate([q_local[:, :-1, :nq], q_local[:, 1:, :nq]], axis=2) @ Bq.T
    if not planar:  # torsional inertia: moment -(I_t alpha_e + omega_e x I_t omega) per length
        it = prop.polar_inertia_per_length_kg_m
        e = (rigid.rotation_joint_to_world[:, i] @ beam.rotation_beam_in_joint)[:, :, 0]
        w, al = rigid.omega_world[:, i], rigid.alpha_world[:, i]
        m_world = -it * (
            np.einsum("ni,ni->n", al, e)[:, None] * e + np.einsum("ni,ni->n", w, e)[:, None] * cross(w, e)
        )
        m_local = _to_frame(frame, P, m_world[:, None])[:, 0]
        f_el = f_el + (Bm @ np.concatenate([m_local, m_local], axis=1).T).T[:, None, :]
    return np.asarray(f_el)


def psd_part(inertia: FloatArray) -> FloatArray:
    """The positive semi-definite part of symmetric (..., 6, 6) matrices (negative eigenvalues cut).

    A URDF inertia minus the uniform beam's can be indefinite (a first moment with no mass of its own);
    its loads enter exactly, its mass matrix only where it is physical.
    """
    sym = 0.5 * (inertia + np.swapaxes(inertia, -1, -2))
    w, V = np.linalg.eigh(sym)
    return (V * np.clip(w, 0.0, None)[..., None, :]) @ np.swapaxes(V, -1, -2)


def subtree_inertia_world(
    model: Any, rigid: RigidMotion, root_joint: int, point_m: FloatArray, stop_joint: int | None = None
) -> FloatArray:
    """Composite spatial inertia (N, 6, 6) of the subtree of ``root_joint`` (locked), about ``point_m``.

    With ``stop_joint``: without the subtree of ``stop_joint`` (a rigid link between flexible ones).
    """
    ids = [
        j
        for j in range(1, model.njoints)
        if root_joint in model.supports[j] and (stop_joint is None or stop_joint not in model.supports[j])
    ]
    total = np.zeros((point_m.shape[0], 6, 6))
    for j in ids:
        Y = model.inertias[j]
        R = rigid.rotation_joint_to_world[:, j]
        com_world = rigid.position_joint_m[:, j] + R @ Y.lever
        inertia_world = R @ Y.inertia @ np.swapaxes(R, -1, -2)
        about_com = spatial_inertia(np.full(R.shape[0], Y.mass), np.zeros_like(com_world), inertia_world)
        total += shift_inertia(about_com, point_m - com_world)
    return total


def joint_wrench_world(
    rigid: RigidMotion, joint_id: int, point_m: FloatArray, k: slice = slice(None)
) -> FloatArray:
    """(N, 6) RNEA's wrench of joint ``joint_id`` (data.f) in world axes, about ``point_m`` (N, 3).

    ``k``: the samples (``point_m`` is given at those).
    """
    R = rigid.rotation_joint_to_world[k, joint_id]
    force = np.einsum("nij,nj->ni", R, rigid.wrench_in_joint[k, joint_id, :3])
    moment = np.einsum("nij,nj->ni", R, rigid.wrench_in_joint[k, joint_id, 3:])
    lever = rigid.position_joint_m[k, joint_id] - point_m
    return np.concatenate([force, moment + cross(lever, force)], axis=1)
