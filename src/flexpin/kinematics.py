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

import math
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


class _Point:
    """A path point shown as ``x, y, z`` in messages (formatted lazily: most samples never need it)."""

    def __init__(self, x: NDArray[np.float64]) -> None:
        self.x = x

    def __format__(self, spec: str) -> str:
        return ", ".join(f"{c:.6g}" for c in self.x)

    def __str__(self) -> str:
        return format(self, "")


def _limited_joints(model: Any) -> list[tuple[int, int, float, float]]:
    """(joint, q index, lower, upper) of every joint whose limits are checked.

    Continuous joints (cos, sin) have no limit; revolute joints whose range spans a full turn or more
    (URDF +-2 pi, the seed arm, a spinning arm) are not checked: every orientation is in range up to a
    whole turn.
    """
    out = []
    for j in range(1, model.njoints):
        if model.joints[j].nq != 1:
            continue
        i = model.joints[j].idx_q
        lo, hi = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
        if model.joints[j].shortname().startswith("JointModelR") and hi - lo >= 2 * np.pi - 1e-3:
            continue
        out.append((j, i, lo, hi))
    return out


def check_limits(arm: ArmModel, q: NDArray[np.float64], k: int, x: NDArray[np.float64]) -> None:
    """Raise :class:`Unreachable` naming the joint, sample and limit if ``q`` leaves the model's limits.

    The joints checked are those of :func:`_limited_joints`.
    """
    model = arm.model
    for j, i, lo, hi in _limited_joints(model):
        if not (lo - 1e-9 <= q[i] <= hi + 1e-9):
            pt = ", ".join(f"{c:.6g}" for c in x)
            raise Unreachable(
                f"sample {k}: the path point ({pt}) m needs joint {model.names[j]!r} at "
                f"{q[i]:.6g} rad, beyond its limit [{lo:.6g}, {hi:.6g}] rad; move the path or change "
                "robot.initial_q_rad (the posture the arm keeps)",
                k,
                x,
            )


@dataclass(frozen=True)
class _Task:
    """What every sample shares: row selection, posture rows, the held orientation, the length scale."""

    S: NDArray[np.float64]  # (m, 6) rows of the world-aligned 6D error
    Z: NDArray[np.float64]  # (nv - m, nv) posture rows
    q0: NDArray[np.float64]
    R_task: NDArray[np.float64] | None  # desired orientation (fixed orientation only)
    scale: float  # max(1, reach) [m]: residual tolerances are relative to it
    reach: tuple[NDArray[np.float64], float, float]  # base point, outer and inner reach [m] (see reach)
    end0: NDArray[np.float64]  # end frame position at q0 [m]


class _Evaluator:
    """Task error and Newton matrix at one configuration (Pinocchio kinematics, small numpy algebra)."""

    def __init__(self, arm: ArmModel, task: _Task) -> None:
        self.model, self.data, self.fid = arm.model, arm.model.createData(), arm.end_frame_id
        self.task = task
        self.Sp, self.Sr = task.S[:, :3], task.S[:, 3:]

    def __call__(
        self, q: NDArray[np.float64], x: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``S e`` (m,), the Newton rows ``S J_t`` (m, nv) and the frame Jacobian J (6, nv) at ``q``.

        ``e = [x - p; log3(R_des R^T)]``, ``J_t = [J_lin; Jlog3 J_ang]`` (position only: ``R_des`` is
        ``None`` and the rotation rows drop out).
        """
        import pinocchio as pin

        pin.framesForwardKinematics(self.model, self.data, q)
        J = pin.computeFrameJacobian(self.model, self.data, q, self.fid, pin.LOCAL_WORLD_ALIGNED)
        oMf = self.data.oMf[self.fid]
        e = self.Sp @ (x - oMf.translation)
        Jt = self.Sp @ J[:3]
        R_des = self.task.R_task
        if R_des is not None:
            R_err = R_des @ oMf.rotation.T
            e = e + self.Sr @ pin.log3(R_err)
            Jt = Jt + self.Sr @ (pin.Jlog3(R_err) @ J[3:])
        return e, Jt, J


def _task(arm: ArmModel, path: TaskPath, q0: NDArray[np.float64]) -> _Task:
    """Rows, posture and held orientation of the task at ``q0`` (raises when the task is too big)."""
    import pinocchio as pin

    model, data = arm.model, arm.model.createData()
    fixed = path.orientation == "fixed"
    S = _task_rows(arm, fixed)
    if S.shape[0] > model.nv:
        raise Singular(
            f"the task has {S.shape[0]} rows (position{' and orientation' if fixed else ''}) but the arm "
            f"has only {model.nv} joints; use trajectory.orientation = 'free'",
            0,
        )
    pin.framesForwardKinematics(model, data, q0)
    J0 = pin.computeFrameJacobian(model, data, q0, arm.end_frame_id, pin.LOCAL_WORLD_ALIGNED)
    R0 = np.array(data.oMf[arm.end_frame_id].rotation)
    end0 = np.array(data.oMf[arm.end_frame_id].translation)
    R_des = np.asarray(path.rotation_world) if path.rotation_world is not None else R0
    reaches = reach(arm, q0)
    Z = posture_rows(S @ J0)
    return _Task(S, Z, q0, R_des if fixed else None, max(1.0, reaches[1]), reaches, end0)


def _unreachable(arm: ArmModel, path: TaskPath, task: _Task) -> Unreachable | None:
    """The :class:`Unreachable` of the first sample off a planar arm's plane or outside the reach."""
    base, outer, inner = task.reach
    X = path.position_m
    rel = X - base
    off = np.zeros(len(X))
    if arm.plane_normal is not None:
        normal = np.asarray(arm.plane_normal)
        off = X @ normal - float(normal @ task.end0)
        rel = rel - np.outer(rel @ normal, normal)
    dist = np.linalg.norm(rel, axis=1)
    off_plane = np.abs(off) > 1e-9 * task.scale
    bad = np.flatnonzero(off_plane | (dist > outer * (1 + 1e-9)) | (dist < inner * (1 - 1e-9)))
    if not bad.size:
        return None
    k = int(bad[0])
    pt = _Point(X[k])
    if off_plane[k]:
        return Unreachable(
            f"sample {k}: point ({pt}) m is {off[k]:.3g} m off the plane of the planar arm", k, X[k]
        )
    return Unreachable(
        f"sample {k}: point ({pt}) m lies {dist[k]:.6g} m from the base, outside the reach "
        f"[{inner:.6g}, {outer:.6g}] m of the arm",
        k,
        X[k],
    )


def _limit_violations(arm: ArmModel, Q: NDArray[np.float64]) -> NDArray[np.bool_]:
    """(n,) whether each configuration leaves a limit :func:`check_limits` checks."""
    bad = np.zeros(len(Q), bool)
    for _, i, lo, hi in _limited_joints(arm.model):
        bad |= (Q[:, i] < lo - 1e-9) | (Q[:, i] > hi + 1e-9)
    return bad


def _integrate(model: Any, Q: NDArray[np.float64], dQ: NDArray[np.float64]) -> NDArray[np.float64]:
    """Stacks q (+) dq: plain sums when every joint is a vector space, else ``pin.integrate``."""
    import pinocchio as pin

    if model.nq == model.nv:
        return Q + dQ
    return np.array([pin.integrate(model, q, dq) for q, dq in zip(Q, dQ, strict=True)])


def _newton_step(
    A: NDArray[np.float64], r: NDArray[np.float64], res: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Damped least-squares steps ``(A^T A + |r|^2 I)^-1 A^T r`` for stacks A (n, nv, nv), r (n, nv)."""
    At = np.swapaxes(A, 1, 2)
    N = At @ A + (res**2)[:, None, None] * np.eye(A.shape[2])
    return np.asarray(np.linalg.solve(N, (At @ r[..., None]))[..., 0], dtype=np.float64)


def _newton_sequential(
    evaluate: _Evaluator, path: TaskPath, options: IKOptions
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int64], int]:
    """Newton to convergence at every sample, warm-started from the previous one.

    Returns q (n, nq), the frame Jacobians (n, 6, nv) and task residuals (n,) at the solutions, the
    iteration counts and how many samples were solved (fewer when Newton failed at the last of them).
    The minimum iteration count is left to :func:`_newton_batched`, which continues every sample at
    once (a converged Newton step moves q by round-off only, so the warm starts are the same).
    """
    import pinocchio as pin
    from scipy.linalg.lapack import dgesv

    task, model = evaluate.task, evaluate.model
    n = path.time_s.size
    Q, Js = np.zeros((n, model.nq)), np.zeros((n, 6, model.nv))
    res_task, iters = np.zeros(n), np.zeros(n, int)
    q, Z, q0 = task.q0.copy(), task.Z, task.q0
    eye = np.eye(model.nv)
    tol_res, tol = RESIDUAL_M * task.scale, options.tolerance_rad
    for k in range(n):
        x = path.position_m[k]
        step, it, finite = math.inf, 0, True
        while True:
            e, Jt, J = evaluate(q, x)
            r = np.concatenate([e, Z @ (q0 - q)])
            res = math.sqrt(r @ r)
            if step < tol and res < tol_res:
                break
            limit = options.max_iterations + (POLISH_STEPS if step < tol else 0)
            if it >= limit or not finite:
                break
            A = np.concatenate([Jt, Z])
            dq = dgesv(A.T @ A + res**2 * eye, A.T @ r)[2]
            q = pin.integrate(model, q, dq)
            step = float(np.abs(dq).max())
            finite = math.isfinite(step)
            it += 1
        Q[k], Js[k], res_task[k], iters[k] = q, J, math.sqrt(e @ e), it
        if not (res_task[k] <= 1e-9 * task.scale and finite):
            return Q, Js, res_task, iters, k + 1
    return Q, Js, res_task, iters, n


def _newton_batched(
    evaluate: _Evaluator,
    path: TaskPath,
    options: IKOptions,
    start: NDArray[np.float64],
    min_iterations: int = 0,
    done_iterations: NDArray[np.int64] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int64], int]:
    """Newton from ``start`` (n, nq) at every sample, all samples stepped together.

    Stops a sample when it has had ``min_iterations`` steps (counting ``done_iterations`` made
    before), its last step is below the tolerance and its residual below ``RESIDUAL_M``; returns the
    fields of :func:`_newton_sequential`.
    """
    task, model = evaluate.task, evaluate.model
    n, nv, m = path.time_s.size, model.nv, task.S.shape[0]
    Q = np.array(start, dtype=float)
    Js, E, Jt = np.zeros((n, 6, nv)), np.zeros((n, m)), np.zeros((n, m, nv))
    iters = np.zeros(n, int) if done_iterations is None else np.array(done_iterations)
    # a continued sample has converged (its steps are below the tolerance); a fresh one has no step yet
    step = np.full(n, np.inf if done_iterations is None else 0.0)
    active = np.arange(n)
    tol_res = RESIDUAL_M * task.scale
    while active.size:
        for k in active:
            E[k], Jt[k], Js[k] = evaluate(Q[k], path.position_m[k])
        Qa = Q[active]
        r = np.concatenate([E[active], (task.q0 - Qa) @ task.Z.T], axis=1)
        res = np.sqrt(np.einsum("ni,ni->n", r, r))
        small = step[active] < options.tolerance_rad
        done = (iters[active] >= min_iterations) & small & (res < tol_res)
        limit = options.max_iterations + np.where(small, POLISH_STEPS, 0)
        stop = done | (iters[active] >= limit) | ~np.all(np.isfinite(Qa), axis=1)
        go = ~stop
        active, r, res = active[go], r[go], res[go]
        if not active.size:
            break
        A = np.concatenate([Jt[active], np.broadcast_to(task.Z, (active.size, *task.Z.shape))], axis=1)
        dq = _newton_step(A, r, res)
        Q[active] = _integrate(model, Q[active], dq)
        step[active] = np.abs(dq).max(axis=1)
        iters[active] += 1
    return Q, Js, np.sqrt(np.einsum("ni,ni->n", E, E)), iters, n


def _check_solutions(
    arm: ArmModel, path: TaskPath, task: _Task, Q, Js, res_task, iters
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Raise at the first singular, unconverged or out-of-limit sample; else the SVD of ``[S J; Z]``."""
    n = len(Q)
    A = np.concatenate([task.S @ Js, np.broadcast_to(task.Z, (n, *task.Z.shape))], axis=1)
    finite = np.all(np.isfinite(Q), axis=1) & np.all(np.isfinite(A), axis=(1, 2))
    U, sv, Vt = np.linalg.svd(np.where(finite[:, None, None], A, 0.0))
    ratio = np.divide(sv[:, -1], sv[:, 0], out=np.zeros(n), where=sv[:, 0] > 0)
    singular = ~finite | (ratio < SINGULAR_RATIO)
    unconverged = ~(res_task <= 1e-9 * task.scale)
    beyond = _limit_violations(arm, np.where(finite[:, None], Q, 0.0))
    bad = np.flatnonzero(singular | unconverged | beyond)
    if bad.size:
        k = int(bad[0])
        x = path.position_m[k]
        pt = _Point(x)
        if singular[k]:
            raise Singular(
                f"sample {k}: point ({pt}) m is at (or too near) a singular configuration of the arm "
                f"(sigma_min / sigma_max = {ratio[k]:.2g}); move the path away from it",
                k,
            )
        if unconverged[k]:
            raise IKNotConverged(
                f"sample {k}: Newton did not reach point ({pt}) m in {iters[k]} iterations "
                f"(residual {res_task[k]:.3g}); raise ik.max_iterations or improve robot.initial_q_rad",
                k,
            )
        check_limits(arm, Q[k], k, x)
    return U, sv, Vt


def _rates(
    arm: ArmModel, path: TaskPath, task: _Task, Q, U, sv, Vt
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Joint rates and accelerations: ``A v = [S [xdot; 0]; 0]``, ``A a = [S ([xddot; 0] - Jdot v); 0]``."""
    import pinocchio as pin

    model, data = arm.model, arm.model.createData()
    n, nz = len(Q), task.Z.shape[0]
    inv = np.swapaxes(Vt, 1, 2) / sv[:, None, :] @ np.swapaxes(U, 1, 2)  # A^-1 from the checking SVD
    zero = np.zeros((n, nz))
    V = (inv @ np.concatenate([path.velocity_m_s @ task.S[:, :3].T, zero], axis=1)[..., None])[..., 0]
    drift = np.zeros((n, 6))
    a0 = np.zeros(model.nv)
    for k in range(n):
        pin.forwardKinematics(model, data, Q[k], V[k], a0)
        drift[k] = pin.getFrameClassicalAcceleration(
            model, data, arm.end_frame_id, pin.LOCAL_WORLD_ALIGNED
        ).vector
    acc6 = np.concatenate([path.acceleration_m_s2, np.zeros((n, 3))], axis=1) - drift
    A = (inv @ np.concatenate([acc6 @ task.S.T, zero], axis=1)[..., None])[..., 0]
    return V, A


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
            Newton then only polishes (no minimum iteration count), every sample at once, instead of
            warm-starting from the previous sample.

    Returns:
        The joint motion.

    Raises:
        Unreachable: A point is outside the reach (or off a planar arm's plane), or beyond a joint limit.
        Singular: The augmented Jacobian is singular at a sample, or the task has more rows than joints.
        IKNotConverged: Newton did not converge.
    """
    import pinocchio as pin

    model = arm.model
    q0 = pin.neutral(model) if initial_q is None else np.asarray(initial_q, dtype=float).copy()
    task = _task(arm, path, q0)
    unreachable = _unreachable(arm, path, task)
    if unreachable is not None:  # the samples before it are solved and checked first
        if unreachable.sample == 0:
            raise unreachable
        path = path.take(slice(0, unreachable.sample))
        guesses = None if guesses is None else guesses[: unreachable.sample]
    evaluate = _Evaluator(arm, task)
    if guesses is None:
        Q, Js, res, iters, solved = _newton_sequential(evaluate, path, options)
        if solved == len(Q) and iters.min() < options.min_iterations:
            Q, Js, res, iters, solved = _newton_batched(
                evaluate, path, options, Q, options.min_iterations, iters
            )
    else:
        Q, Js, res, iters, solved = _newton_batched(evaluate, path, options, guesses)
    part = slice(0, solved)
    U, sv, Vt = _check_solutions(arm, path, task, Q[part], Js[part], res[part], iters[part])
    if unreachable is not None:
        raise unreachable
    V, A = _rates(arm, path, task, Q, U, sv, Vt)
    return JointMotion(path.time_s, Q, V, A, iters)
