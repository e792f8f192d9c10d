"""Inverse kinematics of the end frame: damped Newton on task and posture rows; joint rates, accelerations.

Task error (world-aligned): ``e = [x - p(q); log3(R_des R(q)^T)]``; the orientation rows only when
``orientation = "fixed"`` (the same zero set as ``pin.log6`` of the pose error, with the rows in fixed
world directions so a planar arm keeps a constant row selection ``S``: its two in-plane position rows and,
if fixed, the rotation about the plane normal). Redundant arms (``nv > m`` task rows) add the posture
rows ``Z (q0 - q) = 0``: ``Z`` (``nv - m`` rows) spans the null space of the task Jacobian at the initial
configuration ``q0`` (``robot.initial_q_rad``), so the null-space coordinates of ``q`` stay at their
initial values and ``q(x)`` is a function of the task point (periodic paths give periodic joints).
The augmented system ``A = [S J_t; Z]`` is square; each Newton step is damped least squares,
``dq = (A^T A + lambda^2 I)^-1 A^T r``, ``lambda^2 = |r|^2`` (vanishing at convergence, so Newton's rate),
warm-started from the previous sample. Rates and accelerations are the exact time derivatives of that
``q(t)``: ``A v = [S [xdot; 0]; 0]``, ``A a = [S ([xddot; 0] - Jdot v); 0]``, with ``Jdot v`` the end
frame's classical acceleration at ``a = 0`` (``LOCAL_WORLD_ALIGNED``). Joint limits of the model
(URDF ``<limit>``) are checked at every sample.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.errors import IKNotConverged, Singular, Unreachable
from flexpin.robot import ArmModel
from flexpin.study import IKOptions
from flexpin.trajectory import TaskPath

__all__ = ["JointMotion", "solve_ik", "reach", "posture_rows", "check_limits", "RESIDUAL_M", "SINGULAR_RATIO"]

#: Newton stops only when the position residual is below this [m] (times max(1, reach)).
RESIDUAL_M = 1e-12
#: A Jacobian with sigma_min / sigma_max below this is singular.
SINGULAR_RATIO = 1e-6
#: Extra Newton steps allowed past ``max_iterations`` to polish the residual once the step is small.
POLISH_STEPS = 30


@dataclass(frozen=True)
class JointMotion:
    """Joint motion at the N samples: ``q`` (N, nq) [rad], ``v``, ``a`` (N, nv), Newton iterations (N,)."""

    time_s: NDArray[np.float64]
    q: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    iterations: NDArray[np.int64]

    def __post_init__(self) -> None:
        n = np.shape(self.time_s)[0]
        for name in ("time_s", "q", "v", "a", "iterations"):
            arr = np.array(getattr(self, name))
            if arr.shape[0] != n or arr.ndim != (1 if name in ("time_s", "iterations") else 2):
                raise ValueError(f"JointMotion.{name}: expected {n} samples, got shape {arr.shape}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __repr__(self) -> str:
        n, nq, it = self.time_s.size, self.q.shape[1], self.iterations.max()
        return f"JointMotion(samples={n}, nq={nq}, max_iterations={it})"


def _rows(arm: ArmModel) -> NDArray[np.float64]:
    """Rows that select the constrained position components (2 in-plane rows for a planar arm)."""
    if arm.plane_normal is None:
        return np.eye(3)
    n = np.asarray(arm.plane_normal)
    e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return np.vstack([e1, np.cross(n, e1)])


def reach(arm: ArmModel, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], float, float]:
    """Base point, outer reach and (planar) inner reach [m] of the chain from joint 1 to the end frame."""
    import pinocchio as pin

    model, data = arm.model, arm.model.createData()
    pin.framesForwardKinematics(model, data, q)
    pts = [data.oMi[j].translation for j in range(1, model.njoints)] + [
        data.oMf[arm.end_frame_id].translation
    ]
    seg = np.diff(np.array(pts), axis=0)
    if arm.plane_normal is not None:
        seg = seg - np.outer(seg @ arm.plane_normal, arm.plane_normal)
    lengths = np.linalg.norm(seg, axis=1)
    inner = (
        max(0.0, 2 * lengths.max() - lengths.sum()) if arm.plane_normal is not None and lengths.size else 0.0
    )
    return np.array(pts[0]), float(lengths.sum()), inner


def _task_rows(arm: ArmModel, fixed: bool) -> NDArray[np.float64]:
    """Row selection ``S`` (m, 6) of the 6D world-aligned task error ``[position; rotation]``."""
    P = _rows(arm)
    if not fixed:
        return np.hstack([P, np.zeros((P.shape[0], 3))])
    ang = np.eye(3) if arm.plane_normal is None else np.asarray(arm.plane_normal)[None, :]
    return np.block([[P, np.zeros((P.shape[0], 3))], [np.zeros((ang.shape[0], 3)), ang]])


def posture_rows(J_task: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rows ``Z`` (nv - m, nv): an orthonormal basis of the null space of ``J_task`` (m, nv) (SVD)."""
    m, nv = J_task.shape
    return np.linalg.svd(J_task)[2][m:]


def _pose(arm: ArmModel, data: Any, q: NDArray[np.float64]) -> tuple[Any, NDArray[np.float64]]:
    import pinocchio as pin

    pin.framesForwardKinematics(arm.model, data, q)
    J = pin.computeFrameJacobian(arm.model, data, q, arm.end_frame_id, pin.LOCAL_WORLD_ALIGNED)
    return data.oMf[arm.end_frame_id], np.array(J)


def _error(
    oMf: Any, J: NDArray[np.float64], x: NDArray[np.float64], R_des: NDArray[np.float64] | None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """6D error ``[x - p; log3(R_des R^T)]`` and its Newton matrix ``[J_lin; Jlog3 J_ang]``.

    ``R_des = None`` (position only): the rotation rows are zero (the row selection drops them).
    """
    import pinocchio as pin

    if R_des is None:
        e = np.zeros(6)
        e[:3] = x - oMf.translation
        Jt = np.zeros_like(J)
        Jt[:3] = J[:3]
        return e, Jt
    R_err = R_des @ oMf.rotation.T
    e = np.concatenate([x - oMf.translation, pin.log3(R_err)])
    Jt = np.vstack([J[:3], pin.Jlog3(R_err) @ J[3:]])
    return e, Jt


class _Point:
    """A path point shown as ``x, y, z`` in messages (formatted lazily: most samples never need it)."""

    def __init__(self, x: NDArray[np.float64]) -> None:
        self.x = x

    def __format__(self, spec: str) -> str:
        return ", ".join(f"{c:.6g}" for c in self.x)

    def __str__(self) -> str:
        return format(self, "")


def check_limits(arm: ArmModel, q: NDArray[np.float64], k: int, x: NDArray[np.float64]) -> None:
    """Raise :class:`Unreachable` naming the joint, sample and limit if ``q`` leaves the model's limits.

    Revolute joints whose range spans a full turn or more (URDF +-2 pi, the seed arm, a spinning arm)
    are not checked: every orientation of such a joint is in its range up to a whole turn.
    """
    model = arm.model
    for j in range(1, model.njoints):
        if model.joints[j].nq != 1:
            continue  # continuous joints (cos, sin) have no limit
        i = model.joints[j].idx_q
        lo, hi = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
        if model.joints[j].shortname().startswith("JointModelR") and hi - lo >= 2 * np.pi - 1e-3:
            continue  # a full turn or more: every angle is in range up to a turn (spinning arms)
        if not (lo - 1e-9 <= q[i] <= hi + 1e-9):
            pt = ", ".join(f"{c:.6g}" for c in x)
            raise Unreachable(
                f"sample {k}: the path point ({pt}) m needs joint {model.names[j]!r} at "
                f"{q[i]:.6g} rad, beyond its limit [{lo:.6g}, {hi:.6g}] rad; move the path or change "
                "robot.initial_q_rad (the posture the arm keeps)",
                k,
                x,
            )


def solve_ik(
    arm: ArmModel,
    path: TaskPath,
    options: IKOptions,
    initial_q: Any = None,
    guesses: NDArray[np.float64] | None = None,
) -> JointMotion:
    """Joint positions, rates and accelerations that move the end frame along ``path``.

    Args:
        arm: The arm.
        path: The task path (``path.orientation`` ``"fixed"`` adds the orientation rows).
        options: Step tolerance [rad] and iteration bounds (the seed's 0.001 rad, 5..20); Newton keeps
            going past the step tolerance until the residual is below ``RESIDUAL_M``.
        initial_q: Initial configuration ``q0`` (nq values): first guess, posture of a redundant arm
            and, without ``path.rotation_world``, the held orientation; ``None`` = the neutral one.
        guesses: (n, nq) a start for Newton at every sample (e.g. interpolated from a coarser solution);
            Newton then only polishes (no minimum iteration count), instead of warm-starting from the
            previous sample.

    Returns:
        The joint motion.

    Raises:
        Unreachable: A point is outside the reach (or off a planar arm's plane), or beyond a joint limit.
        Singular: The augmented Jacobian is singular at a sample, or the task has more rows than joints.
        IKNotConverged: Newton did not converge.
    """
    import pinocchio as pin

    model, data = arm.model, arm.model.createData()
    q0 = pin.neutral(model) if initial_q is None else np.asarray(initial_q, dtype=float).copy()
    q = q0.copy()
    fixed = path.orientation == "fixed"
    S = _task_rows(arm, fixed)
    oMf0, J0 = _pose(arm, data, q0)
    R_des = np.asarray(path.rotation_world) if path.rotation_world is not None else np.array(oMf0.rotation)
    R_task = R_des if fixed else None  # position-only tasks skip the rotation error
    if S.shape[0] > model.nv:
        raise Singular(
            f"the task has {S.shape[0]} rows (position{' and orientation' if fixed else ''}) but the arm "
            f"has only {model.nv} joints; use trajectory.orientation = 'free'",
            0,
        )
    Z = posture_rows(S @ J0)
    base, outer, inner = reach(arm, q)
    scale = max(1.0, outer)
    offset = None if arm.plane_normal is None else float(np.dot(arm.plane_normal, oMf0.translation))
    n = path.time_s.size
    Q, V, A, iters = (
        np.zeros((n, model.nq)),
        np.zeros((n, model.nv)),
        np.zeros((n, model.nv)),
        np.zeros(n, int),
    )
    for k in range(n):
        x = path.position_m[k]
        pt = _Point(x)  # formatted only when a message needs it
        rel = x - base
        if offset is not None:
            off = float(np.dot(arm.plane_normal, x)) - offset  # type: ignore[arg-type]
            if abs(off) > 1e-9 * scale:
                raise Unreachable(
                    f"sample {k}: point ({pt}) m is {off:.3g} m off the plane of the planar arm", k, x
                )
            rel = rel - np.dot(rel, arm.plane_normal) * arm.plane_normal  # type: ignore[arg-type]
        dist = float(np.linalg.norm(rel))
        if dist > outer * (1 + 1e-9) or dist < inner * (1 - 1e-9):
            raise Unreachable(
                f"sample {k}: point ({pt}) m lies {dist:.6g} m from the base, outside the reach "
                f"[{inner:.6g}, {outer:.6g}] m of the arm",
                k,
                x,
            )
        step, it = np.inf, 0
        min_it = options.min_iterations
        if guesses is not None:
            q, min_it = np.array(guesses[k], dtype=float), 0
        while True:
            oMf, J = _pose(arm, data, q)
            e, Jt = _error(oMf, J, x, R_task)
            r = np.concatenate([S @ e, Z @ (q0 - q)])
            res = float(np.linalg.norm(r))
            if it >= min_it and step < options.tolerance_rad and res < RESIDUAL_M * scale:
                break
            limit = options.max_iterations + (POLISH_STEPS if step < options.tolerance_rad else 0)
            if it >= limit or not np.all(np.isfinite(q)):
                break
            Aug = np.vstack([S @ Jt, Z])
            dq = np.linalg.solve(Aug.T @ Aug + res**2 * np.eye(model.nv), Aug.T @ r)
            q = pin.integrate(model, q, dq)
            step = float(np.max(np.abs(dq)))
            it += 1
        oMf, J = _pose(arm, data, q)
        Aug = np.vstack([S @ J, Z])
        U, sv, Vt = np.linalg.svd(Aug)
        if not np.all(np.isfinite(q)) or sv[-1] < SINGULAR_RATIO * sv[0]:
            raise Singular(
                f"sample {k}: point ({pt}) m is at (or too near) a singular configuration of the arm "
                f"(sigma_min / sigma_max = {sv[-1] / sv[0]:.2g}); move the path away from it",
                k,
            )
        e, _ = _error(oMf, J, x, R_task)
        res = float(np.linalg.norm(S @ e))
        if res > 1e-9 * scale:
            raise IKNotConverged(
                f"sample {k}: Newton did not reach point ({pt}) m in {it} iterations "
                f"(residual {res:.3g}); raise ik.max_iterations or improve robot.initial_q_rad",
                k,
            )
        check_limits(arm, q, k, x)
        zero = np.zeros(Z.shape[0])
        inv = (Vt.T / sv) @ U.T  # Aug^-1 from the SVD that checked the singularity
        v = inv @ np.concatenate([S[:, :3] @ path.velocity_m_s[k], zero])
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        drift = pin.getFrameClassicalAcceleration(model, data, arm.end_frame_id, pin.LOCAL_WORLD_ALIGNED)
        rhs = S @ (np.concatenate([path.acceleration_m_s2[k], np.zeros(3)]) - drift.vector)
        a = inv @ np.concatenate([rhs, zero])
        Q[k], V[k], A[k], iters[k] = q, v, a, it
    return JointMotion(path.time_s, Q, V, A, iters)
