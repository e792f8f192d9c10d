"""What a move from rest adds to the analysis: the study of a given motion, the rest state, the metrics.

A move starts at rest in static equilibrium at its first pose (under gravity and the payload force at
rest; undeformed without them) and is marched in time. Its vibration is measured about the static
deflection of the final pose (zero without gravity and payload force): the residual vibration is the
largest distance from it after the move ends, and the move has settled when that distance stays below
``analysis.settle_tolerance_m`` to the end of the hold.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin import fem
from flexpin.elastic.response import MoveNodes
from flexpin.errors import UsageError
from flexpin.motion.ik import JointMotion
from flexpin.motion.moves import JointTrajectory
from flexpin.motion.path import TaskPath, payload_force
from flexpin.study.spec import Study, TrajectorySpec

__all__ = [
    "MoveMetrics",
    "NODE_LEAK",
    "NODE_TURN_RAD",
    "move_metrics",
    "move_nodes",
    "uniform_nodes",
    "rest_joint_motion",
    "rest_path",
    "rigid_joints",
    "with_motion",
]

FloatArray = NDArray[np.float64]


def with_motion(study: Study, spec: TrajectorySpec, motion: JointTrajectory) -> Study:
    """The study with its trajectory replaced by a given joint motion (recorded in the resolved study).

    Raises:
        UsageError: A move from rest with ``analysis.method = 'periodic'`` (a move is not a cycle).
    """
    if spec.from_rest and study.analysis.method == "periodic":
        raise UsageError(
            "analyze(motion=...): the study's analysis.method is 'periodic', but a JointTrajectory without "
            "periodic=True is a move from rest: load the study with analysis.method = 'transient' (or "
            "'quasistatic'), e.g. flexpin.with_overrides(study, {'analysis.method': 'transient'})"
        )
    raw = study.resolved()
    table: dict[str, Any] = {"kind": "joint_array", "periodic": motion.periodic, "samples": spec.samples}
    if not motion.periodic:
        table.update(hold_s=float(motion.hold_s), output_step_s=float(motion.output_step_s))
    raw["trajectory"] = table
    return replace(study, trajectory=spec, raw=raw)


def rigid_joints(rigid: Any) -> JointMotion:
    """The joint motion of a :class:`~flexpin.motion.dynamics.RigidMotion`."""
    return JointMotion(rigid.time_s, rigid.q, rigid.v, rigid.a, np.zeros(rigid.time_s.size, dtype=np.int64))


def rest_joint_motion(joints: JointMotion) -> JointMotion:
    """The first pose of a joint motion, at rest (zero rates and accelerations)."""
    q = joints.q[:1]
    zeros = np.zeros((1, joints.v.shape[1]))
    return JointMotion(joints.time_s[:1], q, zeros, zeros, np.zeros(1, dtype=np.int64))


def rest_path(path: TaskPath, payload: Any) -> TaskPath:
    """The first sample of a path, at rest: the payload force it exerts without motion."""
    first = path.take(slice(0, 1))
    zeros = np.zeros((1, 3))
    F, M = payload_force(payload, zeros, 1.0)
    return replace(first, velocity_m_s=zeros, acceleration_m_s2=zeros, payload_force_n=F, payload_moment_nm=M)


#: The largest angle [rad] a link turns between two nodes of a move's matrices (the first guess of their
#: spacing, which :data:`NODE_LEAK` then bounds).
NODE_TURN_RAD = 0.02

#: The largest stiffness the interpolation of a move's matrices between its nodes may leak, relative to
#: an element's bending stiffness: an element frame interpolated with an error eps leaks about
#: eps EA / l of axial stiffness across, against 12 EI / l^3 of bending stiffness. At 1e-5 the seed
#: arm's fast move and the UR5's move keep every sample's deflection to 1e-5 of its largest (nodes
#: every 3rd and 6th sample).
NODE_LEAK = 1e-5


def move_nodes(rigid: Any, loads: Any, turn_rad: float | None = None, leak: float | None = None) -> MoveNodes:
    """The output samples at which a move's matrices are built: every m-th while it moves, few at rest.

    m starts as the count of sample intervals over which no link turns by more than ``turn_rad``
    (default :data:`NODE_TURN_RAD`) at the largest angular rate of the motion; when the cubic
    interpolation (:func:`flexpin.fem.lagrange_weights`) of the element frames, the spring axes and the
    node positions between nodes that far apart misses them at some sample by more than ``leak``
    (default :data:`NODE_LEAK`, see there; on unit vectors and relative to the arm's extent), m is
    bisected down to a spacing that does not. In the final rest (every sample the same) two nodes carry
    the stencil of the last moving interval and one more the last sample; only the first is built.

    Args:
        rigid: The :class:`~flexpin.motion.dynamics.RigidMotion` at the output samples (equally spaced).
        loads: The arm at every output sample (its loads alone: its frames and positions are read).
        turn_rad: The largest turn between two nodes [rad].
        leak: The largest relative leak.
    """
    n = rigid.time_s.size
    turn = NODE_TURN_RAD if turn_rad is None else float(turn_rad)
    bound = NODE_LEAK if leak is None else float(leak)
    rate = float(np.linalg.norm(rigid.omega_world, axis=-1).max(initial=0.0))
    dt = float(rigid.time_s[1] - rigid.time_s[0]) if n > 1 else 1.0
    m = n - 1 if rate * dt * (n - 1) <= turn else int(turn / (rate * dt))
    still = rigid.still_from()
    best, m = 1, max(1, m)
    if _interpolation_leak(loads, uniform_nodes(n, m, still)) <= bound:
        return uniform_nodes(n, m, still)
    while m - best > 1:  # bisect: the leak grows with the spacing
        mid = (best + m) // 2
        if _interpolation_leak(loads, uniform_nodes(n, mid, still)) <= bound:
            best = mid
        else:
            m = mid
    return uniform_nodes(n, best, still)


def uniform_nodes(n: int, m: int, still: int) -> MoveNodes:
    """Nodes every m-th of n samples, the final rest (from sample ``still`` on) as :func:`move_nodes` says."""
    grid = np.arange(0, n, m)
    if still >= n - 1:  # no rest of two samples or more at the end
        nodes = np.unique(np.append(grid, n - 1))
        return MoveNodes(nodes, len(nodes))
    rest = grid[grid >= still][:2]
    nodes = np.unique(np.concatenate([grid[grid < still], rest, [n - 1]]))
    first_rest = int(np.searchsorted(nodes, rest[0] if rest.size else n - 1))
    return MoveNodes(nodes, first_rest + 1, first_rest)


def _interpolation_leak(loads: Any, nodes: MoveNodes) -> float:
    """How far the interpolation between ``nodes`` misses the arm's geometry at its samples (relative).

    Element frames weighted by A l^2 / (12 I) (axial stiffness leaked across, against the element's
    bending stiffness), spring axes as unit vectors, node positions relative to the arm's extent.
    """
    n = loads.F.shape[0]
    if len(nodes.nodes) == n:
        return 0.0
    W = fem.lagrange_weights(nodes.nodes, np.arange(n), nodes.still_from)

    def miss(A: FloatArray) -> FloatArray:
        return np.abs(fem.along_time(W, A[nodes.nodes]) - A).reshape(n, A.shape[1], -1).max(axis=(0, 2))

    worst = 0.0
    frame = loads.frame
    if frame.n_elements:
        ends = frame.nodes_m[frame.elements]  # (n_el, 2, 3)
        length = np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1)
        area = np.array([p.area_m2 for p in frame.properties])
        inertia = np.array([p.iz_m4 if frame.planar else min(p.iy_m4, p.iz_m4) for p in frame.properties])
        slender = area * length**2 / (12.0 * np.maximum(inertia, 1e-300))
        worst = float((miss(loads.element_axes) * slender).max())
    if loads.spring_axes.shape[1]:
        worst = max(worst, float(miss(loads.spring_axes).max()))
    positions = loads.node_positions_m
    extent = max(float(np.ptp(positions.reshape(-1, 3), axis=0).max()), 1e-300)
    return max(worst, float(miss(positions).max()) / extent)


@dataclass(frozen=True)
class MoveMetrics:
    """The headline numbers of a move from rest (SI units).

    Attributes:
        move_end_s: When the last move ends [s].
        max_deflection_during_move_m: Largest |deflection| for t <= move end [m].
        residual_vibration_m: Largest distance of the deflection from the final static one after the
            move end [m] (0 without samples after it).
        settling_time_s: Time after the move end until that distance stays below the tolerance [s];
            ``None`` when it does not settle within the hold.
        static_end_deflection_m: (3,) the final pose's static deflection [m].
    """

    move_end_s: float
    max_deflection_during_move_m: float
    residual_vibration_m: float
    settling_time_s: float | None
    static_end_deflection_m: FloatArray


def move_metrics(
    time_s: FloatArray,
    deflection_m: FloatArray,
    static_end_m: FloatArray,
    move_end_s: float,
    tolerance_m: float,
) -> MoveMetrics:
    """The largest deflection during the move, the residual vibration and the settling time.

    Args:
        time_s: (N,) the output instants [s].
        deflection_m: (N, 3) the end point's elastic deflection [m].
        static_end_m: (3,) the static deflection at the final pose [m].
        move_end_s: When the move ends [s].
        tolerance_m: The settle band [m].
    """
    size = np.linalg.norm(deflection_m, axis=1)
    eps = 1e-9 * max(1.0, float(time_s[-1]))
    during = time_s <= move_end_s + eps
    after = ~during
    ring = np.linalg.norm(deflection_m[after] - static_end_m, axis=1)
    settle: float | None = None if not ring.size else 0.0
    if ring.size:
        above = np.flatnonzero(ring >= tolerance_m)
        if above.size and above[-1] == ring.size - 1:
            settle = None
        elif above.size:
            settle = float(time_s[after][above[-1] + 1] - move_end_s)
    return MoveMetrics(
        move_end_s=float(move_end_s),
        max_deflection_during_move_m=float(size[during].max()),
        residual_vibration_m=float(ring.max()) if ring.size else 0.0,
        settling_time_s=settle,
        static_end_deflection_m=np.asarray(static_end_m, dtype=float),
    )
