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
warm-started from the previous sample: Newton runs in path order until its step is below the tolerance,
then every sample at once (stacked algebra, Pinocchio per sample) for the residual polish and the minimum
iteration count. Rates and accelerations are the exact time derivatives of that
``q(t)``: ``A v = [S [xdot; 0]; 0]``, ``A a = [S ([xddot; 0] - Jdot v); 0]``, with ``Jdot v`` the end
frame's classical acceleration at ``a = 0`` (``LOCAL_WORLD_ALIGNED``). Joint limits of the model
(URDF ``<limit>``) are checked at every sample.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin._arrays import cross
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
#: Newton in path order hands a sample on to the batched steps once it converges quadratically there:
#: a second or later step below this [rad] and below a quarter of the step before.
HANDOFF_RAD = 0.05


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
    n = np.asarray(arm.plane_normal, dtype=float)
    e1 = cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return np.array([e1, cross(n, e1)])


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
    inner = (
        max(0.0, 2 * lengths.max() - lengths.sum()) if arm.plane_normal is not None and lengths.size else 0.0
    )
    return np.array(pts[0]), float(lengths.sum()), inner


def _task_rows(arm: ArmModel, fixed: bool) -> NDArray[np.float64]:
    """Row selection ``S`` (m, 6) of the 6D world-aligned task error ``[position; rotation]``."""
    P = _rows(arm)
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
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    joints = model.joints
    for j in range(1, model.njoints):  # by index: iterating Pinocchio's vectors costs 3x more
        joint = joints[j]
        if joint.nq != 1:  # a joint without one angle or length
            continue
        i = joint.idx_q
        lo, hi = float(lower[i]), float(upper[i])
        if joint.shortname().startswith("JointModelR") and hi - lo >= 2 * np.pi - 1e-3:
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


class _Kinematics:
    """The end frame's Jacobian and placement (Pinocchio) and the augmented Newton rows built from them.

    The augmented rows at ``q`` are ``M = [A | r]`` (nv, nv + 1) with ``A = [S J_t; Z]`` and
    ``r = [S e; Z (q0 - q)]``, ``e = [x - p; log3(R_des R^T)]``, ``J_t = [J_lin; Jlog3 J_ang]`` (position
    only: ``R_des`` is ``None`` and the rotation rows drop out). ``G = M^T M`` holds ``A^T A``, ``A^T r``
    and ``|r|^2``: all that a damped Newton step needs. One sample works in preallocated arrays through
    fixed views of them (numpy's per-call overhead dominates on arrays this small).
    """

    def __init__(self, arm: ArmModel, task: _Task, data: Any) -> None:
        import pinocchio as pin
        from scipy.linalg.lapack import dgesv

        self.model, self.data, self.fid, self.task = arm.model, data, arm.end_frame_id, task
        self.frame = data.oMf[self.fid]  # a live view: computeFrameJacobian updates this placement
        self.frame_jacobian, self.world_aligned = pin.computeFrameJacobian, pin.LOCAL_WORLD_ALIGNED
        self.log3, self.jlog3, self.dgesv = pin.log3, pin.Jlog3, dgesv
        m, nv = self.m, self.nv = task.S.shape[0], arm.model.nv
        # the error rows S acts on: position only (m, 3), or position and rotation (m, 6)
        self.rows = task.S if task.R_task is not None else task.S[:, :3]
        self.B = np.zeros((6, nv + 1))  # [J_t | e] of one sample (the rotation rows only if held)
        self.M = np.zeros((nv, nv + 1))  # M of one sample; its Z block is set once
        self.M[m:, :nv] = task.Z
        self.G = np.zeros((nv + 1, nv + 1))  # M^T M of one sample
        self.B_J, self.B_pos, self.B_rows = self.B[:, :nv], self.B[:3, nv], self.B[: self.rows.shape[1]]
        self.MT, self.M_task = self.M.T, self.M[:m]
        self.N, self.ATr = self.G[:nv, :nv], self.G[:nv, nv]
        self.N_diagonal = self.G.reshape(-1)[: nv * (nv + 2) : nv + 2]

    def jacobian(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """The end frame's Jacobian (6, nv) at ``q`` (``LOCAL_WORLD_ALIGNED``); updates its placement."""
        J: NDArray[np.float64] = self.frame_jacobian(self.model, self.data, q, self.fid, self.world_aligned)
        return J

    def rows_at(self, q: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
        """``M`` (nv, nv + 1) at ``q`` towards the path point ``x`` [m] (scratch: the next call reuses it)."""
        J, B, task = self.jacobian(q), self.B, self.task
        self.B_J[:] = J
        np.subtract(x, self.frame.translation, out=self.B_pos)
        if task.R_task is not None:
            R_err = np.dot(task.R_task, self.frame.rotation.T)
            B[3:, :-1] = np.dot(self.jlog3(R_err), J[3:])
            B[3:, -1] = self.log3(R_err)
        np.dot(self.rows, self.B_rows, out=self.M_task)  # np.dot: less overhead than @ on tiny arrays
        if self.m < self.nv:
            self.M[self.m :, -1] = np.dot(task.Z, task.q0 - q)
        return self.M

    def step_at(self, q: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The damped least-squares step ``(A^T A + |r|^2 I)^-1 A^T r`` [rad] at ``q`` towards ``x`` [m]."""
        self.rows_at(q, x)
        G = np.dot(self.MT, self.M, out=self.G)
        self.N_diagonal += G[-1, -1]  # + |r|^2 on the diagonal of A^T A
        dq: NDArray[np.float64] = self.dgesv(self.N, self.ATr)[2]
        return dq

    def stacked_rows(
        self, Q: NDArray[np.float64], X: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``M`` (n, nv, nv + 1) and the frame Jacobians (n, 6, nv) at ``Q`` (n, nq) towards ``X`` (n, 3)."""
        n, nv, m, task = len(Q), self.nv, self.m, self.task
        Js, H = np.empty((n, 6, nv)), np.empty((n, 4, 4))
        jacobian, model, data, fid, frame = self.frame_jacobian, self.model, self.data, self.fid, self.frame
        for i, q in enumerate(Q):  # Pinocchio only; the algebra is stacked below
            Js[i] = jacobian(model, data, q, fid, self.world_aligned)
            H[i] = frame.homogeneous  # a copy: the translation and rotation views change with the next q
        B = np.empty((n, self.rows.shape[1], nv + 1))
        B[:, :3, :nv] = Js[:, :3]
        B[:, :3, nv] = X - H[:, :3, 3]
        if task.R_task is not None:
            R_err = task.R_task @ np.swapaxes(H[:, :3, :3], 1, 2)
            Jlog = np.empty((n, 3, 3))
            for i in range(n):
                B[i, 3:, nv] = self.log3(R_err[i])
                Jlog[i] = self.jlog3(R_err[i])
            B[:, 3:, :nv] = Jlog @ Js[:, 3:]
        if m == nv:  # no posture rows
            return self.rows @ B, Js
        M = np.empty((n, nv, nv + 1))
        M[:, :m] = self.rows @ B
        M[:, m:, :nv] = task.Z
        M[:, m:, nv] = (task.q0 - Q) @ task.Z.T
        return M, Js


def _task(arm: ArmModel, path: TaskPath, q0: NDArray[np.float64], data: Any) -> _Task:
    """Rows, posture and held orientation of the task at ``q0`` (raises when the task is too big).

    ``data`` (the arm's Pinocchio data) is left at ``q0``.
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
        rel = rel - (rel @ normal)[:, None] * normal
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


def _damped_steps(G: NDArray[np.float64]) -> NDArray[np.float64]:
    """Damped least-squares steps (n, nv) [rad] from the stacked ``G = M^T M`` (n, nv + 1, nv + 1).

    A sample whose ``A^T A + |r|^2 I`` is exactly singular gets a NaN step (it then stops, non-finite).
    """
    nv = G.shape[1] - 1
    N, b = G[:, :nv, :nv] + G[:, nv, nv, None, None] * np.eye(nv), G[:, :nv, nv:]
    try:
        return np.asarray(np.linalg.solve(N, b)[..., 0], dtype=np.float64)
    except np.linalg.LinAlgError:
        dq = np.full((len(G), nv), np.nan)
        for i in range(len(G)):
            with contextlib.suppress(np.linalg.LinAlgError):
                dq[i] = np.linalg.solve(N[i], b[i])[:, 0]
        return dq


def _newton_sequential(
    kin: _Kinematics, path: TaskPath, options: IKOptions
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64], int]:
    """Newton at every sample in path order, from the previous sample's solution, until it converges.

    A sample is left once its step is below the tolerance, or once Newton converges quadratically
    there (``HANDOFF_RAD``): the steps still needed are made for all samples at once.

    Returns q (n, nq), the iteration counts, the last steps [rad] (n,) and how many samples were reached
    (fewer when Newton failed at the last of them: neither a step below the tolerance nor a hand-off
    within ``max_iterations``, and a task residual above 1e-9 m (times the scale) or a non-finite step).
    The residual polish and the minimum iteration count are left to :func:`_newton_batched`, which
    continues every sample at once.
    """
    import pinocchio as pin

    task, model, X = kin.task, kin.model, path.position_m
    n = path.time_s.size
    Q, iters, steps = np.zeros((n, model.nq)), np.zeros(n, int), np.full(n, np.inf)
    q, tol = task.q0.copy(), options.tolerance_rad
    integrate, step_at, max_iterations = pin.integrate, kin.step_at, options.max_iterations
    for k in range(n):
        x, step, it, handed = X[k], math.inf, 0, False
        while it < max_iterations and not (step < tol or handed):
            dq = step_at(q, x)
            q = integrate(model, q, dq)
            components = dq.tolist()  # plain floats: max and sum cost less than numpy's on nv values
            before, step, it = step, max(map(abs, components)), it + 1
            if not math.isfinite(sum(components)):  # NaN or inf anywhere (max may skip a NaN)
                step = math.nan
                break
            handed = it > 1 and step < HANDOFF_RAD and step < 0.25 * before  # contracting
        Q[k], iters[k], steps[k] = q, it, step
        if not (step < tol or handed):  # not converging: go on only if the residual is as small as accepted
            e = kin.rows_at(q, x)[: kin.m, -1]
            if not (math.isfinite(step) and math.sqrt(e @ e) <= 1e-9 * task.scale):
                return Q, iters, steps, k + 1
    return Q, iters, steps, n


def _newton_batched(
    kin: _Kinematics,
    X: NDArray[np.float64],
    options: IKOptions,
    start: NDArray[np.float64],
    min_iterations: int = 0,
    done_iterations: NDArray[np.int64] | None = None,
    done_steps: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Newton from ``start`` (n, nq) towards the points ``X`` (n, 3) [m], all samples stepped together.

    Stops a sample when it has had ``min_iterations`` steps (counting ``done_iterations`` made before,
    whose last steps were ``done_steps`` [rad]), its last step is below the tolerance and its residual
    below ``RESIDUAL_M``; or, failing, at ``max_iterations`` (plus ``POLISH_STEPS`` once its step is below
    the tolerance). Returns q (n, nq), the frame Jacobians (n, 6, nv) and task residuals [m] (n,) at the
    solutions and the iteration counts.
    """
    n, nv, m = len(X), kin.nv, kin.m
    Q = np.array(start, dtype=float)
    Js, E = np.zeros((n, 6, nv)), np.zeros((n, m))
    iters = np.zeros(n, int) if done_iterations is None else np.array(done_iterations)
    step = np.full(n, np.inf) if done_steps is None else np.array(done_steps)  # a fresh start has no step
    active = np.arange(n)
    tol, tol_res = options.tolerance_rad, RESIDUAL_M * kin.task.scale
    while active.size:
        Qa, iters_a = Q[active], iters[active]
        M, Js[active] = kin.stacked_rows(Qa, X[active])
        E[active] = M[:, :m, nv]
        G = np.swapaxes(M, 1, 2) @ M
        small = step[active] < tol
        done = (iters_a >= min_iterations) & small & (np.sqrt(G[:, nv, nv]) < tol_res)
        limit = np.where(small, options.max_iterations + POLISH_STEPS, options.max_iterations)
        go = ~done & (iters_a < limit) & np.isfinite(Qa).all(axis=1)
        active = active[go]
        if active.size:
            dq = _damped_steps(G[go])
            Q[active] = _integrate(kin.model, Qa[go], dq)
            step[active] = np.abs(dq).max(axis=1)
            iters[active] += 1
    return Q, Js, np.sqrt(np.einsum("ni,ni->n", E, E)), iters


def _singular_value_ratios(A: NDArray[np.float64]) -> NDArray[np.float64]:
    """``sigma_min / sigma_max`` of each matrix of the stack A (n, nv, nv); 0 for a zero matrix.

    Screened with the eigenvalues of ``A^T A`` (cheaper than an SVD; accurate to ~1e-8 in the ratio),
    and taken from the SVD for the matrices the screen puts below ``2 SINGULAR_RATIO``, so the ratios
    that decide (and are reported) are the SVD's.
    """
    lam = np.linalg.eigvalsh(np.swapaxes(A, 1, 2) @ A)  # ascending
    ratio = np.sqrt(
        np.divide(np.maximum(lam[:, 0], 0.0), lam[:, -1], out=np.zeros(len(A)), where=lam[:, -1] > 0)
    )
    near = np.flatnonzero(ratio < 2 * SINGULAR_RATIO)
    if near.size:
        sv = np.linalg.svd(A[near], compute_uv=False)
        ratio[near] = np.divide(sv[:, -1], sv[:, 0], out=np.zeros(near.size), where=sv[:, 0] > 0)
    return ratio


def _check_solutions(
    arm: ArmModel, path: TaskPath, task: _Task, Q, Js, res_task, iters, gave_up: int | None = None
) -> NDArray[np.float64]:
    """Raise at the first singular, unconverged or out-of-limit sample; else the matrices ``A = [S J; Z]``.

    ``gave_up``: the sample at which Newton in path order gave up (unconverged, whatever its residual).
    """
    n = len(Q)
    A = np.empty((n, arm.model.nv, arm.model.nv))
    m = task.S.shape[0]
    A[:, :m] = task.S @ Js
    A[:, m:] = task.Z
    finite = np.isfinite(Q).all(axis=1) & np.isfinite(A).all(axis=(1, 2))
    ratio = _singular_value_ratios(np.where(finite[:, None, None], A, 0.0))
    singular = ~finite | (ratio < SINGULAR_RATIO)
    unconverged = ~(res_task <= 1e-9 * task.scale)
    if gave_up is not None:
        unconverged[gave_up] = True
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
    return A


def _rates(
    arm: ArmModel, path: TaskPath, task: _Task, Q, A, data: Any
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Joint rates and accelerations: ``A v = [S [xdot; 0]; 0]``, ``A a = [S ([xddot; 0] - Jdot v); 0]``."""
    import pinocchio as pin

    model, fid, frame = arm.model, arm.end_frame_id, pin.LOCAL_WORLD_ALIGNED
    n, m = len(Q), task.S.shape[0]
    inv = np.linalg.inv(A)
    rhs = np.zeros((n, model.nv, 1))
    rhs[:, :m, 0] = path.velocity_m_s @ task.S[:, :3].T
    V = (inv @ rhs)[..., 0]
    drift = np.empty((n, 6))
    a0 = np.zeros(model.nv)
    kinematics, acceleration = pin.forwardKinematics, pin.getFrameClassicalAcceleration
    for k in range(n):
        kinematics(model, data, Q[k], V[k], a0)
        drift[k] = acceleration(model, data, fid, frame).vector
    drift[:, :3] -= path.acceleration_m_s2
    rhs[:, :m, 0] = -drift @ task.S.T
    return V, (inv @ rhs)[..., 0]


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
    data = model.createData()
    q0 = pin.neutral(model) if initial_q is None else np.asarray(initial_q, dtype=float).copy()
    task = _task(arm, path, q0, data)
    unreachable = _unreachable(arm, path, task)
    if unreachable is not None:  # the samples before it are solved and checked first
        if unreachable.sample == 0:
            raise unreachable
        path = path.take(slice(0, unreachable.sample))
        guesses = None if guesses is None else guesses[: unreachable.sample]
    kin = _Kinematics(arm, task, data)
    gave_up = None
    if guesses is None:  # in path order until Newton converges at each sample, then all at once
        Q, iters, steps, solved = _newton_sequential(kin, path, options)
        gave_up = solved - 1 if solved < len(Q) else None
        part = slice(0, solved)
        Q, Js, res, iters = _newton_batched(
            kin, path.position_m[part], options, Q[part], options.min_iterations, iters[part], steps[part]
        )
    else:
        Q, Js, res, iters = _newton_batched(kin, path.position_m, options, guesses)
    A = _check_solutions(arm, path, task, Q, Js, res, iters, gave_up)
    if unreachable is not None:
        raise unreachable
    V, Acc = _rates(arm, path, task, Q, A, data)
    return JointMotion(path.time_s, Q, V, Acc, iters)
