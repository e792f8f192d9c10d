"""Stiffness-proportional damping on the strain rates of a moving arm (the co-rotational correction).

With C = beta K(t) written in world axes, a deflected link that merely turns would be damped through
its axial stiffness; the correction G u makes the damping force act on each element's deformation rate.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexpin.base.arrays import cross
from flexpin.elastic.whole_arm import ArmStructure
from flexpin.fem.assembly import transform_series

__all__ = ["corotational_damping"]

FloatArray = NDArray[np.float64]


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
    frame = structure.frame
    if beta == 0.0 or not frame.n_elements:  # no element: springs alone, their rates are strain rates
        return np.zeros_like(structure.K)
    w_loc = np.einsum("neji,nej->nei", structure.element_axes, structure.element_omega)  # axes^T omega
    local = _times_rotation_rate(np.asarray(frame.k_local), w_loc, frame.planar)
    G = structure.frame_matrices(transform_series(frame, local, structure.element_axes))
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
