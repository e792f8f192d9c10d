"""The flexible-body path and its deviation from the rigid-body path.

The elastic displacement of the end frame is carried from the node it hangs on:
``deflection = u_node + theta_node x (p_end - p_node)`` (small rotations), the flexible path is
``FB = RB + deflection`` and the deviation is the signed component of the deflection along the path's
in-plane normal ``n`` (``docs/conventions.md``): ``deviation = deflection . n``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexpin.base.arrays import cross, readonly

__all__ = ["Deviation", "end_deflection", "deviation"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Deviation:
    """The flexible path and how far it departs from the rigid one (all true scale, SI units).

    Attributes:
        flexible_path_m: (N, 3) FB path of the end frame [m].
        deflection_m: (N, 3) FB - RB [m].
        deviation_m: (N,) signed component of the deflection along the path normal [m].
        max_abs_deviation_m: max |deviation| [m].
        rms_deviation_m: root mean square of the deviation [m].
    """

    flexible_path_m: FloatArray
    deflection_m: FloatArray
    deviation_m: FloatArray
    max_abs_deviation_m: float
    rms_deviation_m: float

    def __post_init__(self) -> None:
        n = np.shape(self.deviation_m)[0]
        for name, want in [("flexible_path_m", (n, 3)), ("deflection_m", (n, 3)), ("deviation_m", (n,))]:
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


def deviation(rigid_path_m: FloatArray, deflection_m: FloatArray, direction: FloatArray) -> Deviation:
    """Flexible path and signed deviation along the path normal.

    Args:
        rigid_path_m: (N, 3) RB path of the end frame [m].
        deflection_m: (N, 3) elastic displacement of the end frame [m].
        direction: (N, 3) unit normal of the path at each sample (radial outward for a circle).

    Returns:
        The :class:`Deviation`.
    """
    dev = np.einsum("ij,ij->i", deflection_m, direction)
    return Deviation(
        flexible_path_m=np.array(rigid_path_m + deflection_m),
        deflection_m=np.array(deflection_m),
        deviation_m=dev,
        max_abs_deviation_m=float(np.max(np.abs(dev))),
        rms_deviation_m=float(np.sqrt(np.mean(dev**2))),
    )
