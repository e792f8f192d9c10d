"""Recovery: nodal fields, element end forces, section forces and extreme-fibre stresses.

End forces are what the nodes exert on each element, in the element frame: F_e = k_e T_e u_e - f_e
(f_e the element's own equivalent nodal loads). Section forces use the positive-face convention
(S_i = -F_i at node i, S_j = F_j at node j). Extreme-fibre stress at an end:
sigma = |N|/A + |M_y| c_z / I_y + |M_z| c_y / I_z, tau = |T| r / J, von Mises sqrt(sigma^2 + 3 tau^2).
"""

from __future__ import annotations

from typing import cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexpin.errors import ModelError
from flexpin.fem.assembly import _check_axes, _rot_blocks, expand
from flexpin.fem.elements import BeamProperties
from flexpin.fem.structure import FrameStructure

__all__ = ["nodal_displacements", "end_forces", "section_forces", "stresses"]

Array = NDArray[np.float64]


def nodal_displacements(structure: FrameStructure, u: ArrayLike) -> Array:
    """Nodal displacements and rotations (N, n, dpn) (or (n, dpn)) from free-dof values u."""
    return expand(structure, u)


def end_forces(
    structure: FrameStructure,
    u: ArrayLike,
    element_axes: ArrayLike | None = None,
    f_local: ArrayLike | None = None,
) -> Array:
    """Forces the nodes exert on each element, element frame: F_e = k_e T_e u_e - f_e.

    Args:
        structure: The frame structure.
        u: (N, nf) or (nf,) free-dof displacements.
        element_axes: (N, ne, 3, 3) element frames at each sample (default the structure's).
        f_local: (N, ne, 2 dpn) or (ne, 2 dpn) element equivalent nodal loads, element frame.

    Returns:
        (N, ne, 2, dpn) (or (ne, 2, dpn) for 1-D u): per end (N, Vy, Vz, T, My, Mz), planar (N, Vy, Mz).
    """
    uu = np.asarray(u, dtype=float)
    single = uu.ndim == 1
    nodal = expand(structure, np.atleast_2d(uu))
    n_samples = len(nodal)
    dpn, ne = structure.dpn, structure.n_elements
    axes = _check_axes(structure, element_axes)
    if len(axes) not in (1, n_samples):
        raise ModelError(f"end_forces: element_axes has {len(axes)} samples, u has {n_samples}")
    flat = nodal.reshape(n_samples, -1)[:, structure.element_dofs]  # (N, ne, 2 dpn)
    r = np.broadcast_to(_rot_blocks(structure, axes), (n_samples, ne, 3, 3))
    blocks = flat.reshape(n_samples, ne, 2 * dpn // 3, 3)
    local = (blocks @ r).reshape(n_samples, ne, 2 * dpn)  # [n, e, a, p] = sum_i u_ai r_ip
    k_t = np.swapaxes(np.asarray(structure.k_local), 1, 2)
    forces = np.swapaxes(np.swapaxes(local, 0, 1) @ k_t, 0, 1)  # k_e u_e: one product per element
    if f_local is not None:
        f = np.asarray(f_local, dtype=float)
        if f.shape[-2:] != (ne, 2 * dpn) or f.ndim not in (2, 3) or (f.ndim == 3 and len(f) != n_samples):
            raise ModelError(f"end_forces: f_local must be ({n_samples}, {ne}, {2 * dpn}), got {f.shape}")
        forces = forces - f
    out = np.ascontiguousarray(forces).reshape(n_samples, ne, 2, dpn)
    return out[0] if single else out


def section_forces(end: ArrayLike) -> Array:
    """Section resultants at both ends, positive-face convention: S_i = -F_i, S_j = F_j.

    Args:
        end: (..., ne, 2, dpn) end forces from :func:`end_forces`.

    Returns:
        Same shape: (N, Vy, Vz, T, My, Mz) (planar (N, Vy, Mz)); N > 0 is tension.
    """
    f = np.array(end, dtype=float)
    f[..., 0, :] *= -1.0
    return f


def stresses(structure: FrameStructure, end: ArrayLike) -> Array:
    """Largest extreme-fibre stress per element (max over its two ends).

    sigma = |N|/A + |M_y| c_z/I_y + |M_z| c_y/I_z; spatial: von Mises sqrt(sigma^2 + 3 (T r / J)^2).

    Args:
        structure: The frame structure (sections give A, I, c, J, r).
        end: (N, ne, 2, dpn) or (ne, 2, dpn) end forces.

    Returns:
        (N, ne) or (ne,) stress [Pa].
    """
    f = np.asarray(end, dtype=float)
    ne, dpn = structure.n_elements, structure.dpn
    if f.shape[-3:] != (ne, 2, dpn):
        raise ModelError(f"stresses: end forces must be (N, {ne}, 2, {dpn}), got {f.shape}")
    props = cast(tuple[BeamProperties, ...], structure.properties)  # a tuple after __post_init__
    area = np.array([p.area_m2 for p in props])[:, None]
    zmod = np.array([p.iz_m4 / p.extreme_y_m if p.extreme_y_m > 0 else np.inf for p in props])[:, None]
    if structure.planar:
        sigma = np.abs(f[..., 0]) / area + np.abs(f[..., 2]) / zmod
        return sigma.max(axis=-1)
    ymod = np.array([p.iy_m4 / p.extreme_z_m if p.extreme_z_m > 0 else np.inf for p in props])[:, None]
    tmod = np.array([p.j_m4 / p.torsion_radius_m if p.torsion_radius_m > 0 else np.inf for p in props])[
        :, None
    ]
    sigma = np.abs(f[..., 0]) / area + np.abs(f[..., 4]) / ymod + np.abs(f[..., 5]) / zmod
    tau = np.abs(f[..., 3]) / tmod
    return np.sqrt(sigma**2 + 3.0 * tau**2).max(axis=-1)
