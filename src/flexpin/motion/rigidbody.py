"""Rigid-body fields of a moving link: point accelerations, spatial inertias, d'Alembert wrenches.

All functions are vectorised over samples (leading axis N) and work in world axes.

Classical acceleration of a point P fixed in a body whose origin O moves with classical acceleration
a_O, angular velocity omega and angular acceleration alpha, with r = P - O:

    a_P = a_O + alpha x r + omega x (omega x r).

A spatial inertia (6x6, Pinocchio order: linear, angular) about a point P, with mass m, first moment
h = m (c - P) and rotational inertia I_P about P:

    Y_P = [[m 1, -[h]x], [[h]x, I_P]].

Its d'Alembert wrench about P (force, moment) with v = (v_P, omega) and the spatial acceleration
A = (a_P - omega x v_P, alpha) is  w = -(Y_P A + v x* Y_P v).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexpin.base.arrays import cross

__all__ = [
    "point_acceleration",
    "point_velocity",
    "skew",
    "spatial_inertia",
    "shift_inertia",
    "rotate_inertia",
    "dalembert_wrench",
]

FloatArray = NDArray[np.float64]


def skew(v: FloatArray) -> FloatArray:
    """Cross-product matrices [v]x of (..., 3) vectors, shape (..., 3, 3)."""
    s = np.zeros(v.shape[:-1] + (3, 3))
    s[..., 0, 1], s[..., 0, 2] = -v[..., 2], v[..., 1]
    s[..., 1, 0], s[..., 1, 2] = v[..., 2], -v[..., 0]
    s[..., 2, 0], s[..., 2, 1] = -v[..., 1], v[..., 0]
    return s


def point_velocity(v_origin: FloatArray, omega: FloatArray, r: FloatArray) -> FloatArray:
    """Velocity v_P = v_O + omega x r of points at offsets r (N, ..., 3) from the origin."""
    shape = (v_origin.shape[0],) + (1,) * (r.ndim - 2) + (3,)
    return v_origin.reshape(shape) + cross(omega.reshape(shape), r)


def point_acceleration(
    a_origin: FloatArray, omega: FloatArray, alpha: FloatArray, r: FloatArray
) -> FloatArray:
    """Classical acceleration a_P = a_O + alpha x r + omega x (omega x r).

    Args:
        a_origin: (N, 3) classical acceleration of the body origin [m/s^2].
        omega: (N, 3) angular velocity [rad/s].
        alpha: (N, 3) angular acceleration [rad/s^2].
        r: (N, ..., 3) offsets of the points from the origin, world axes [m].

    Returns:
        (N, ..., 3) accelerations [m/s^2].
    """
    shape = (a_origin.shape[0],) + (1,) * (r.ndim - 2) + (3,)
    w = omega.reshape(shape)
    return a_origin.reshape(shape) + cross(alpha.reshape(shape), r) + cross(w, cross(w, r))


def spatial_inertia(mass_kg: FloatArray, com_m: FloatArray, inertia_com: FloatArray) -> FloatArray:
    """Spatial inertia about the frame origin from mass, centre of mass and inertia about the CoM.

    Args:
        mass_kg: (...,) masses.
        com_m: (..., 3) centre of mass relative to the origin.
        inertia_com: (..., 3, 3) rotational inertia about the CoM.

    Returns:
        (..., 6, 6) spatial inertia (linear, angular).
    """
    m = np.asarray(mass_kg, dtype=float)
    h = m[..., None] * com_m
    c = skew(com_m)
    out = np.zeros(m.shape + (6, 6))
    out[..., :3, :3] = m[..., None, None] * np.eye(3)
    out[..., :3, 3:] = -skew(h)
    out[..., 3:, :3] = skew(h)
    out[..., 3:, 3:] = inertia_com - m[..., None, None] * (c @ c)
    return out


def shift_inertia(inertia_o: FloatArray, offset_m: FloatArray) -> FloatArray:
    """Re-express a spatial inertia about a new point P = O + offset (same axes).

    Y_P = X^T Y_O X with X = [[1, -[r]x], [0, 1]], r = O - P = -offset (velocity transform P -> O).
    Valid for any symmetric 6x6 matrix (also an indefinite remainder inertia).
    """
    x = np.zeros(offset_m.shape[:-1] + (6, 6))
    x[..., :3, :3] = np.eye(3)
    x[..., 3:, 3:] = np.eye(3)
    x[..., :3, 3:] = skew(offset_m)  # -[r]x with r = -offset
    return np.swapaxes(x, -1, -2) @ inertia_o @ x


def rotate_inertia(inertia: FloatArray, rotation: FloatArray) -> FloatArray:
    """Express a spatial inertia in new axes: Y' = B Y B^T, B = blockdiag(R, R), R: old axes to new."""
    b = np.zeros(rotation.shape[:-2] + (6, 6))
    b[..., :3, :3] = rotation
    b[..., 3:, 3:] = rotation
    return b @ inertia @ np.swapaxes(b, -1, -2)


def dalembert_wrench(
    inertia_p: FloatArray, v_p: FloatArray, omega: FloatArray, a_p: FloatArray, alpha: FloatArray
) -> FloatArray:
    """Inertial (d'Alembert) wrench of rigid bodies about a point P of theirs, world axes.

    Args:
        inertia_p: (N, 6, 6) spatial inertia about P.
        v_p: (N, 3) velocity of P.
        omega: (N, 3) angular velocity.
        a_p: (N, 3) classical acceleration of P.
        alpha: (N, 3) angular acceleration.

    Returns:
        (N, 6) wrench (force, moment about P) that the bodies' inertia exerts, -(Y A + v x* Y v).
    """
    v = np.concatenate([v_p, omega], axis=-1)
    acc = np.concatenate([a_p - cross(omega, v_p), alpha], axis=-1)
    h = np.einsum("nij,nj->ni", inertia_p, v)
    h_lin, h_ang = h[:, :3], h[:, 3:]
    bias = np.concatenate([cross(omega, h_lin), cross(v_p, h_lin) + cross(omega, h_ang)], axis=-1)
    return -(np.einsum("nij,nj->ni", inertia_p, acc) + bias)
