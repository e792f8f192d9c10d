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
from numpy.typing import ArrayLike, NDArray

from flexpin import fem
from flexpin.elastic.response import MoveNodes
from flexpin.errors import UsageError
from flexpin.motion.ik import JointMotion
from flexpin.motion.moves import JointTrajectory
from flexpin.motion.path import TaskPath, payload_force
from flexpin.study.spec import Study, TrajectorySpec

__all__ = [
    "MoveMetrics",
    "NODE_TURN_RAD",
    "move_metrics",
    "check_samples",
    "move_nodes",
    "stiffness_miss",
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


#: The largest angle [rad] a link turns between two nodes of a move's matrices at first (the
#: analysis then checks the stiffness between them, :func:`stiffness_miss`, and narrows the spacing).
NODE_TURN_RAD = 0.02


def move_nodes(rigid: Any, turn_rad: float | None = None, still: int | None = None) -> MoveNodes:
    """A first guess of the samples at which a move's matrices are built: every m-th, few at rest.

    m is the largest count of sample intervals over which no link turns by more than ``turn_rad``
    (default :data:`NODE_TURN_RAD`) at the largest angular rate of the motion. In the final rest (every
    sample the same) two nodes carry the stencil of the last moving interval and one more the last
    sample; only the first of them is built.

    Args:
        rigid: The :class:`~flexpin.motion.dynamics.RigidMotion` at the output samples (equally spaced).
        turn_rad: The largest turn between two nodes [rad].
        still: ``rigid.still_from()`` when the caller has it.
    """
    n = rigid.time_s.size
    turn = NODE_TURN_RAD if turn_rad is None else float(turn_rad)
    rate = float(np.linalg.norm(rigid.omega_world, axis=-1).max(initial=0.0))
    dt = float(rigid.time_s[1] - rigid.time_s[0]) if n > 1 else 1.0
    m = n - 1 if rate * dt * (n - 1) <= turn else int(turn / (rate * dt))
    return uniform_nodes(n, max(1, m), rigid.still_from() if still is None else still)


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


def check_samples(nodes: MoveNodes, count: int) -> NDArray[np.int64]:
    """The middle samples of up to ``count`` node intervals, evenly over the moving part (not the rest)."""
    moving = nodes.nodes[: (nodes.still_from if nodes.still_from is not None else len(nodes.nodes) - 1) + 1]
    middle = (moving[:-1] + moving[1:]) // 2
    middle = middle[middle > moving[:-1]]  # intervals of one sample have none
    if middle.size > count:
        middle = middle[np.linspace(0, middle.size - 1, count).round().astype(int)]
    return np.unique(middle)


def stiffness_miss(structure: Any, nodes: MoveNodes, at: Any, samples: ArrayLike) -> float:
    """How much K interpolated between the nodes changes the quasi-static deflection at ``samples``.

    ``samples``: the instants, in output samples (a middle instant between two: k + 0.5):
    max_k |K_k^-1 (K~_k - K_k) u_k| / max_k |u_k| with u_k = K_k^-1 f_k, K_k and f_k those of ``at``
    (the arm built at ``samples``), K~_k the 4-point Lagrange interpolant of the nodes' (``structure``,
    built at the first ``nodes.built`` nodes). It weighs an interpolation error by what it does to the
    response: a turning stiff link's leaked axial stiffness, a soft mode coupled to a stiff one.
    """
    W = fem.lagrange_weights(nodes.nodes, samples, nodes.still_from).tocsc()
    used = np.flatnonzero(np.diff(W.indptr))  # the nodes the samples' stencils reach
    K_interp = fem.along_time(W[:, used], structure.K[nodes.of_built()[used]])
    u, factors = fem.factor_and_solve(at.K, at.F)
    force = np.einsum("nij,nj->ni", K_interp - at.K, u)
    change = factors.solve(force) if factors is not None else np.linalg.solve(at.K, force[..., None])[..., 0]
    size = float(np.linalg.norm(u, axis=1).max())
    return float(np.linalg.norm(change, axis=1).max()) / size if size > 0.0 else 0.0


@dataclass(frozen=True)
class MoveMetrics:
    """The headline numbers of a move from rest (SI units).

    Attributes:
        move_end_s: When the last move ends [s].
        max_deflection_during_move_m: Largest |deflection| for t <= move end [m].
        residual_vibration_m: Largest distance of the deflection from the final static one after the
            move end [m]; ``None`` without samples after it (``hold_s = 0``).
        settling_time_s: Time after the move end until that distance stays below the tolerance [s];
            ``None`` when it does not settle within the hold.
        static_end_deflection_m: (3,) the final pose's static deflection [m].
    """

    move_end_s: float
    max_deflection_during_move_m: float
    residual_vibration_m: float | None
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
        residual_vibration_m=float(ring.max()) if ring.size else None,
        settling_time_s=settle,
        static_end_deflection_m=np.asarray(static_end_m, dtype=float),
    )
