"""Geometric stiffness of the arm's quasi-static axial forces (centrifugal stiffening), and buckling.

K_G is linear in each element's axial force N (the mean of its end section forces, tension positive);
a compressive N beyond a buckling load of the arm leaves K + K_G not positive definite, which is an
error naming the most compressed link.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack

from flexpin import fem
from flexpin.elastic.whole_arm import ArmStructure
from flexpin.errors import SingularStiffness
from flexpin.fem.solvers import cholesky_pivots_ok

__all__ = ["with_geometric", "check_buckling"]

FloatArray = NDArray[np.float64]


def with_geometric(structure: ArmStructure) -> tuple[ArmStructure, FloatArray]:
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


def check_buckling(structure: ArmStructure, K: FloatArray, axial_n: FloatArray) -> None:
    """Raise :class:`SingularStiffness` at the first sample where K + K_G is not positive definite.

    The message names the link with the largest compression there (``axial_n`` (N, ne) [N], tension
    positive): its axial force exceeds a buckling load of the arm.
    """
    for k in range(len(K)):  # LAPACK potrf per sample: a factor, or the first failing pivot
        c, info = lapack.dpotrf(K[k], lower=1)
        if info == 0 and cholesky_pivots_ok(np.diagonal(c), K[k]):
            continue
        e = int(np.argmin(axial_n[k]))
        link = next((m.name for m in structure.links if e in m.elements), f"element {e}")
        raise SingularStiffness(
            f"sample {k}: with analysis.geometric_stiffness the stiffness is not positive definite: the "
            f"compressive axial forces exceed a buckling load of the arm ({link} carries "
            f"{-axial_n[k, e]:.3g} N of compression); slow the motion, stiffen the links or set "
            "analysis.geometric_stiffness = false"
        )
