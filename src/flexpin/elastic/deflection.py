"""The flexible-body path and the end-point error: its 3-D size, its path-frame split, the deviation.

The elastic displacement of the end frame is carried from the node it hangs on:
``deflection = u_node + theta_node x (p_end - p_node)`` (small rotations), the flexible path is
``FB = RB + deflection``. The whole error is ``|deflection|`` (its largest value over the samples is
``max_abs_deflection_m``). The path frame splits it into three orthogonal components
(``deflection_path_m``): along the path ``t``, the in-plane normal ``n`` and out of the plane ``b``:

- ``n`` is the path's in-plane normal (``docs/conventions.md``: radial outward on a circle, fixed and
  perpendicular to the line on a line, ``v x normal`` on waypoints and seed paths, where an instant at
  rest keeps the previous direction);
- ``b`` is the path plane's unit normal, made orthogonal to ``n``;
- ``t = b x n``: the velocity direction wherever the end frame moves (on a line: the fixed direction from
  ``start_m`` to ``end_m``, also at the turning points where the velocity is zero).

A sample whose ``n`` is missing (not finite, or not of unit length) falls back to the plane's in-plane
axis closest to world x (y, then z, if x is along the plane normal); the frame is never NaN. The
frame is orthonormal, so the split recombines: ``|deflection_path_m[k]| = |deflection_m[k]|`` (with the
outward normal ``n`` the triple ``(t, n, b)`` is left-handed; only the components matter). The deviation
is its in-plane normal component, ``deviation = deflection . n``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexpin.base.arrays import cross, readonly

__all__ = ["Deviation", "end_deflection", "deviation", "path_frame"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Deviation:
    """The flexible path and how far it departs from the rigid one (all true scale, SI units).

    Attributes:
        flexible_path_m: (N, 3) FB path of the end frame [m].
        deflection_m: (N, 3) FB - RB [m].
        deflection_path_m: (N, 3) the deflection in the path frame: along the path, in-plane normal,
            out of plane [m].
        deviation_m: (N,) signed in-plane normal component of the deflection [m].
        max_abs_deflection_m: max |FB - RB| over the samples, 3-D norm [m].
        max_abs_deviation_m: max |deviation| [m].
        rms_deviation_m: root mean square of the deviation [m].
    """

    flexible_path_m: FloatArray
    deflection_m: FloatArray
    deflection_path_m: FloatArray
    deviation_m: FloatArray
    max_abs_deflection_m: float
    max_abs_deviation_m: float
    rms_deviation_m: float

    def __post_init__(self) -> None:
        n = np.shape(self.deviation_m)[0]
        shapes = [
            ("flexible_path_m", (n, 3)),
            ("deflection_m", (n, 3)),
            ("deflection_path_m", (n, 3)),
            ("deviation_m", (n,)),
        ]
        for name, want in shapes:
            object.__setattr__(self, name, readonly(getattr(self, name), want, f"Deviation.{name}"))


def end_deflection(
    node_translation_m: FloatArray, node_rotation_rad: FloatArray, offset_m: FloatArray
) -> FloatArray:
    """Elastic displacement of a point rigidly attached to a node.

    ``d = u + theta x r`` for small rotations theta, with ``r`` the point's offset from the node.

    Args:
        node_translation_m: (N, 3) translation u of the node [m].
        node_rotation_rad: (N, 3) small rotation theta of the node [rad].
        offset_m: (N, 3) or (3,) world vector from the node to the point [m].

    Returns:
        (N, 3) displacement of the point [m].
    """
    offset = np.broadcast_to(offset_m, node_translation_m.shape)
    return node_translation_m + cross(node_rotation_rad, offset)


def _unit(v: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Rows of ``v`` scaled to unit length, and which rows had a usable (finite, non-zero) length."""
    size = np.linalg.norm(v, axis=-1)
    ok = np.isfinite(size) & (size > 1e-9)
    out = np.zeros_like(v)
    out[ok] = v[ok] / size[ok, None]
    return out, ok


def path_frame(direction: FloatArray, plane_normal: FloatArray) -> FloatArray:
    """The path frame at each sample: rows along the path, in-plane normal, out of plane.

    Args:
        direction: (N, 3) the path's in-plane normal at each sample (the deviation direction).
        plane_normal: (3,) normal of the path plane (need not be unit, nor exactly orthogonal).

    Returns:
        (N, 3, 3) orthonormal frames; ``frame[k] @ d`` gives the components of a world vector ``d``.
    """
    d = np.asarray(direction, dtype=float)
    b0, b_ok = _unit(np.asarray(plane_normal, dtype=float).reshape(1, 3))
    b = b0[0] if b_ok[0] else np.array([0.0, 0.0, 1.0])
    n, ok = _unit(d - (d @ b)[:, None] * b)
    if not np.all(ok):  # fallback: the in-plane axis closest to world x (then y, z)
        axes = np.eye(3)
        axis = axes[int(np.argmin(np.abs(axes @ b)))]
        n[~ok] = _unit((axis - (axis @ b) * b).reshape(1, 3))[0][0]
    b_rows = np.broadcast_to(b, n.shape)
    t = cross(b_rows, n)
    return np.stack([t, n, np.array(b_rows)], axis=1)


def deviation(
    rigid_path_m: FloatArray,
    deflection_m: FloatArray,
    direction: FloatArray,
    plane_normal: FloatArray | None = None,
    magnitude: bool = False,
) -> Deviation:
    """Flexible path, its path-frame split and the signed deviation along the path normal.

    Args:
        rigid_path_m: (N, 3) RB path of the end frame [m].
        deflection_m: (N, 3) elastic displacement of the end frame [m].
        direction: (N, 3) unit normal of the path at each sample (radial outward for a circle).
        plane_normal: (3,) normal of the path plane; ``None``: world z.
        magnitude: The deviation is |deflection| (a joint motion, which has no path plane) instead of
            its signed in-plane normal component.

    Returns:
        The :class:`Deviation`.
    """
    d = np.asarray(deflection_m, dtype=float)
    dev = np.linalg.norm(d, axis=1) if magnitude else np.einsum("ij,ij->i", d, direction)
    frame = path_frame(direction, np.array([0.0, 0.0, 1.0]) if plane_normal is None else plane_normal)
    split = np.einsum("kij,kj->ki", frame, d)
    return Deviation(
        flexible_path_m=np.array(rigid_path_m + d),
        deflection_m=np.array(d),
        deflection_path_m=split,
        deviation_m=dev,
        max_abs_deflection_m=float(np.max(np.linalg.norm(d, axis=1))),
        max_abs_deviation_m=float(np.max(np.abs(dev))),
        rms_deviation_m=float(np.sqrt(np.mean(dev**2))),
    )
