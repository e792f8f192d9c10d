"""The end frame's task for inverse kinematics: its rows, the posture of a redundant arm, the reach.

Task error (world-aligned): ``e = [x - p(q); log3(R_des R(q)^T)]``; the orientation rows only when
``orientation = "fixed"`` (the same zero set as ``pin.log6`` of the pose error, with the rows in fixed
world directions so a planar arm keeps a constant row selection ``S``: its two in-plane position rows and,
if fixed, the rotation about the plane normal). Redundant arms (``nv > m`` task rows) add the posture
rows ``Z (q0 - q) = 0``: ``Z`` (``nv - m`` rows) spans the null space of the task Jacobian at the initial
configuration ``q0``, so ``q(x)`` is a function of the task point (periodic paths give periodic joints).
The augmented rows at ``q`` are ``M = [A | r]`` (nv, nv + 1), ``A = [S J_t; Z]``, ``r = [S e; Z (q0 - q)]``,
``J_t = [J_lin; Jlog3 J_ang]``: all that a damped Newton step needs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.base.arrays import cross
from flexpin.errors import Singular, Unreachable
from flexpin.motion.path import TaskPath
from flexpin.robot.model import ArmModel

__all__ = [
    "Task",
    "make_task",
    "NewtonRows",
    "posture_rows",
    "reach",
    "unreachable",
    "out_of_reach",
    "format_point",
]


@dataclass(frozen=True)
class Task:
    """What every sample shares: row selection, posture rows, the held orientation, the length scale.

    Attributes:
        S: (m, 6) rows of the world-aligned 6D error.
        Z: (nv - m, nv) posture rows.
        q0: The initial configuration.
        R_task: The held orientation (fixed orientation only), else ``None``.
        scale: max(1, reach) [m]; residual tolerances are relative to it.
        reach: Base point, outer and inner reach [m] (:func:`reach`).
        end0: The end frame's position at ``q0`` [m].
    """

    S: NDArray[np.float64]
    Z: NDArray[np.float64]
    q0: NDArray[np.float64]
    R_task: NDArray[np.float64] | None
    scale: float
    reach: tuple[NDArray[np.float64], float, float]
    end0: NDArray[np.float64]


def format_point(x: NDArray[np.float64]) -> str:
    """A path point as ``x, y, z`` for messages."""
    return ", ".join(f"{c:.6g}" for c in x)


def _position_rows(arm: ArmModel) -> NDArray[np.float64]:
    """Rows that select the constrained position components (2 in-plane rows for a planar arm)."""
    if arm.plane_normal is None:
        return np.eye(3)
    n = np.asarray(arm.plane_normal, dtype=float)
    e1 = cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return np.array([e1, cross(n, e1)])


def _task_rows(arm: ArmModel, fixed: bool) -> NDArray[np.float64]:
    """Row selection ``S`` (m, 6) of the 6D world-aligned task error ``[position; rotation]``."""
    P = _position_rows(arm)
    ang = np.eye(3) if arm.plane_normal is None else np.asarray(arm.plane_normal)[None, :]
    S = np.zeros((len(P) + (len(ang) if fixed else 0), 6))
    S[: len(P), :3] = P
    if fixed:
        S[len(P) :, 3:] = ang
    return S


def posture_rows(J_task: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rows ``Z`` (nv - m, nv): an orthonormal basis of the null space of ``J_task`` (m, nv) (SVD)."""
    m, nv = J_task.shape
    if m >= nv:  # a square (or taller) task leaves no null space
        return np.zeros((0, nv))
    return np.linalg.svd(J_task)[2][m:]


def reach(
    arm: ArmModel, q: NDArray[np.float64], data: Any = None
) -> tuple[NDArray[np.float64], float, float]:
    """Base point, outer reach and (planar) inner reach [m] of the chain from joint 1 to the end frame.

    ``data``: Pinocchio data of the arm to use (left at ``q``); ``None`` = a fresh one.
    """
    import pinocchio as pin

    model = arm.model
    data = model.createData() if data is None else data
    pin.framesForwardKinematics(model, data, q)
    pts = [data.oMi[j].translation for j in range(1, model.njoints)] + [
        data.oMf[arm.end_frame_id].translation
    ]
    pts_m = np.array(pts)
    seg = pts_m[1:] - pts_m[:-1]
    if arm.plane_normal is not None:
        normal = np.asarray(arm.plane_normal)
        seg = seg - (seg @ normal)[:, None] * normal
    lengths = np.linalg.norm(seg, axis=1)
    planar = arm.plane_normal is not None and lengths.size
    inner = max(0.0, 2 * lengths.max() - lengths.sum()) if planar else 0.0
    return np.array(pts[0]), float(lengths.sum()), inner


def make_task(arm: ArmModel, path: TaskPath, q0: NDArray[np.float64], data: Any) -> Task:
    """Rows, posture and held orientation of the task at ``q0`` (``data`` is left at ``q0``).

    Raises:
        Singular: The task has more rows than the arm has joints.
    """
    import pinocchio as pin

    model = arm.model
    fixed = path.orientation == "fixed"
    S = _task_rows(arm, fixed)
    if S.shape[0] > model.nv:
        raise Singular(
            f"the task has {S.shape[0]} rows (position{' and orientation' if fixed else ''}) but the arm "
            f"has only {model.nv} joints; use trajectory.orientation = 'free'",
            0,
        )
    reaches = reach(arm, q0, data)
    J0 = pin.computeFrameJacobian(model, data, q0, arm.end_frame_id, pin.LOCAL_WORLD_ALIGNED)
    R0 = np.array(data.oMf[arm.end_frame_id].rotation)
    end0 = np.array(data.oMf[arm.end_frame_id].translation)
    R_des = np.asarray(path.rotation_world) if path.rotation_world is not None else R0
    return Task(S, posture_rows(S @ J0), q0, R_des if fixed else None, max(1.0, reaches[1]), reaches, end0)


def _vector(x: NDArray[np.float64]) -> str:
    return "(" + format_point(np.asarray(x)) + ")"


def unreachable(arm: ArmModel, path: TaskPath, task: Task) -> Unreachable | None:
    """The :class:`Unreachable` of the first sample off a planar arm's plane or outside the reach.

    The plane of a planar arm passes through the end frame at the initial configuration, normal to the
    joint axes; its message gives that plane as a point (the base joint's origin projected on it) and
    the normal.
    """
    base, outer, inner = task.reach
    X = path.position_m
    rel = X - base
    off = np.zeros(len(X))
    if arm.plane_normal is not None:
        normal = np.asarray(arm.plane_normal)
        off = X @ normal - float(normal @ task.end0)
        rel = rel - (rel @ normal)[:, None] * normal
    dist = np.linalg.norm(rel, axis=1)
    off_plane = np.abs(off) > 1e-9 * task.scale
    bad = np.flatnonzero(off_plane | (dist > outer * (1 + 1e-9)) | (dist < inner * (1 - 1e-9)))
    if not bad.size:
        return None
    k = int(bad[0])
    if off_plane[k]:
        normal = np.asarray(arm.plane_normal)
        on_plane = base - float((base - task.end0) @ normal) * normal
        return Unreachable(
            f"sample {k}: point ({format_point(X[k])}) m is {off[k]:.3g} m off the plane of the planar arm "
            f"(the plane through {_vector(on_plane)} m with normal {_vector(normal)}): put the path in "
            "that plane (flexpin pose shows the end frame's position)",
            k,
            X[k],
        )
    side = "beyond the arm's reach" if dist[k] > outer else "inside the arm's inner reach"
    return Unreachable(
        f"sample {k}: point ({format_point(X[k])}) m is out of reach: it lies {dist[k]:.6g} m from the "
        f"base {_vector(base)} m, {side} (outside the reach [{inner:.6g}, {outer:.6g}] m of the arm)",
        k,
        X[k],
    )


def out_of_reach(arm: ArmModel, task: Task, k: int, x: NDArray[np.float64], gap_m: float) -> Unreachable:
    """The :class:`Unreachable` of a point that Newton cannot reach: the end frame stops ``gap_m`` short.

    The reach bound (the sum of the segment lengths of the chain) lets the point through, but the
    arm's offsets, joint axes or held orientation keep the end frame from it.
    """
    base, outer, _ = task.reach
    dist = float(np.linalg.norm(np.asarray(x) - base))
    held = ", with the orientation held" if task.R_task is not None else ""
    return Unreachable(
        f"sample {k}: point ({format_point(x)}) m is out of reach: the end frame gets no closer than "
        f"{gap_m:.3g} m to it (the point lies {dist:.6g} m from the base {_vector(base)} m; the arm's "
        f"reach, the sum of its link lengths, is {outer:.6g} m{held})",
        k,
        x,
    )


def _difference(model: Any, q: NDArray[np.float64], q0: NDArray[np.float64]) -> NDArray[np.float64]:
    """``q0 - q`` in the tangent space (nv,): a plain difference unless a joint is continuous (cos/sin)."""
    import pinocchio as pin

    if model.nq == model.nv:
        return q0 - q
    return np.asarray(pin.difference(model, q, q0))


class NewtonRows:
    """The augmented Newton rows ``M = [A | r]`` of the task, from the end frame's Jacobian and placement.

    ``G = M^T M`` holds ``A^T A``, ``A^T r`` and ``|r|^2``: all that a damped Newton step needs.
    The rows use the Pinocchio data they are given as scratch space.
    """

    def __init__(self, arm: ArmModel, task: Task, data: Any) -> None:
        self.arm, self.model, self.data, self.fid, self.task = arm, arm.model, data, arm.end_frame_id, task
        self.m, self.nv = task.S.shape[0], arm.model.nv
        # the error rows S acts on: position only (m, 3), or position and rotation (m, 6)
        self.rows = task.S if task.R_task is not None else task.S[:, :3]

    def at(self, q: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
        """``M`` (nv, nv + 1) at ``q`` towards the path point ``x`` [m]."""
        import pinocchio as pin

        J = pin.computeFrameJacobian(self.model, self.data, q, self.fid, pin.LOCAL_WORLD_ALIGNED)
        frame, task, nv = self.data.oMf[self.fid], self.task, self.nv
        B = np.zeros((self.rows.shape[1], nv + 1))
        B[:3, :nv] = J[:3]
        B[:3, nv] = x - frame.translation
        if task.R_task is not None:
            R_err = task.R_task @ frame.rotation.T
            B[3:, :nv] = pin.Jlog3(R_err) @ J[3:]
            B[3:, nv] = pin.log3(R_err)
        M = np.empty((nv, nv + 1))
        M[: self.m] = self.rows @ B
        M[self.m :, :nv] = task.Z
        M[self.m :, nv] = task.Z @ _difference(self.model, q, task.q0)
        return M

    def step(self, q: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The damped least-squares step ``(A^T A + |r|^2 I)^-1 A^T r`` [rad] at ``q`` towards ``x`` [m].

        NaN where that system is singular (a singular A at a point already reached: no damping).
        """
        M = self.at(q, x)
        G = M.T @ M
        nv = self.nv
        try:
            return np.asarray(np.linalg.solve(G[:nv, :nv] + G[nv, nv] * np.eye(nv), G[:nv, nv]))
        except np.linalg.LinAlgError:
            return np.full(nv, np.nan)

    def stacked(
        self, Q: NDArray[np.float64], X: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``M`` (n, nv, nv + 1) and the frame Jacobians (n, 6, nv) at ``Q`` (n, nq) towards ``X`` (n, 3)."""
        import pinocchio as pin

        n, nv, m, task = len(Q), self.nv, self.m, self.task
        Js, H = np.empty((n, 6, nv)), np.empty((n, 4, 4))
        for i, q in enumerate(Q):  # Pinocchio per sample; the algebra is stacked below
            Js[i] = pin.computeFrameJacobian(self.model, self.data, q, self.fid, pin.LOCAL_WORLD_ALIGNED)
            H[i] = self.data.oMf[self.fid].homogeneous
        B = np.empty((n, self.rows.shape[1], nv + 1))
        B[:, :3, :nv] = Js[:, :3]
        B[:, :3, nv] = X - H[:, :3, 3]
        if task.R_task is not None:
            R_err = task.R_task @ np.swapaxes(H[:, :3, :3], 1, 2)
            Jlog = np.empty((n, 3, 3))
            for i in range(n):
                B[i, 3:, nv] = pin.log3(R_err[i])
                Jlog[i] = pin.Jlog3(R_err[i])
            B[:, 3:, :nv] = Jlog @ Js[:, 3:]
        if m == nv:  # no posture rows
            return self.rows @ B, Js
        M = np.empty((n, nv, nv + 1))
        M[:, :m] = self.rows @ B
        M[:, m:, :nv] = task.Z
        dQ = task.q0 - Q if Q.shape[1] == nv else np.array([_difference(self.model, q, task.q0) for q in Q])
        M[:, m:, nv] = dQ @ task.Z.T
        return M, Js
