"""Inverse kinematics of the end frame: damped Newton on the task rows; joint rates and accelerations.

The task (its rows ``S``, the posture rows ``Z`` of a redundant arm, the reach) is
:mod:`flexpin.motion.task`. The augmented system ``A = [S J_t; Z]`` is square; each Newton step is
damped least squares, ``dq = (A^T A + lambda^2 I)^-1 A^T r``, ``lambda^2 = |r|^2`` (vanishing at
convergence, so Newton's rate), warm-started from the previous sample: Newton runs in path order until
its step is below the tolerance, then every sample at once (stacked algebra, Pinocchio per sample) for
the residual polish and the minimum iteration count. Rates and accelerations are the exact time
derivatives of that ``q(t)``: ``A v = [S [xdot; 0]; 0]``, ``A a = [S ([xddot; 0] - Jdot v); 0]``, with
``Jdot v`` the end frame's classical acceleration at ``a = 0`` (``LOCAL_WORLD_ALIGNED``). Joint limits of
the model (URDF ``<limit>``, :mod:`flexpin.motion.limits`) are checked at every sample.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.base.arrays import readonly
from flexpin.errors import IKNotConverged, Singular
from flexpin.motion.limits import beyond_limits, check_limits
from flexpin.motion.path import TaskPath
from flexpin.motion.task import NewtonRows, Task, format_point, make_task, out_of_reach, unreachable
from flexpin.robot.joints import q_from_angles
from flexpin.robot.model import ArmModel
from flexpin.study.spec import IKOptions

__all__ = [
    "JointMotion",
    "solve_ik",
    "conditioning_warning",
    "RESIDUAL_M",
    "OUT_OF_REACH_M",
    "SINGULAR_RATIO",
    "CONDITIONING_WARNING_RATIO",
]

#: Newton stops only when the position residual is below this [m] (times max(1, reach)).
RESIDUAL_M = 1e-12
#: A Jacobian with sigma_min / sigma_max below this is singular.
SINGULAR_RATIO = 1e-6
#: A path whose Jacobian has sigma_min / sigma_max below this at some sample is flagged: near a
#: singularity the joint rates grow like 1 / sigma_min (at 1e-2, 1.7e-3 of the seed arm's full
#: stretch, its torques grow tens of times and its loads ring arm modes that a smooth path leaves alone).
CONDITIONING_WARNING_RATIO = 1e-2
#: Newton that stalls this far [m] (times max(1, reach)) from a point has met the edge of the workspace.
OUT_OF_REACH_M = 1e-6
#: Newton steps made, past a failure, to tell an out-of-reach point from too few iterations.
DIAGNOSIS_STEPS = 500
#: Extra Newton steps allowed past ``max_iterations`` to polish the residual once the step is small.
POLISH_STEPS = 30
#: Newton in path order hands a sample on to the batched steps once it converges quadratically there:
#: a second or later step below this [rad] and below a quarter of the step before.
HANDOFF_RAD = 0.05


@dataclass(frozen=True)
class JointMotion:
    """Joint motion at the N samples: ``q`` (N, nq) [rad], ``v``, ``a`` (N, nv), Newton iterations (N,).

    ``conditioning`` (N,): sigma_min / sigma_max of the augmented Jacobian at each sample (``None`` when
    not computed).
    """

    time_s: NDArray[np.float64]
    q: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    iterations: NDArray[np.int64]
    conditioning: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        n = np.shape(self.time_s)[0]
        for name, shape, dtype in (
            ("time_s", (n,), float),
            ("q", (n, None), float),
            ("v", (n, None), float),
            ("a", (n, None), float),
            ("iterations", (n,), np.int64),
        ):
            object.__setattr__(self, name, readonly(getattr(self, name), shape, f"JointMotion.{name}", dtype))
        if self.conditioning is not None:
            object.__setattr__(
                self, "conditioning", readonly(self.conditioning, (n,), "JointMotion.conditioning", float)
            )

    def take(self, index: slice | NDArray[np.int64]) -> JointMotion:
        """The same motion at a subset of its samples."""
        conditioning = None if self.conditioning is None else self.conditioning[index]
        return replace(
            self,
            **{k: getattr(self, k)[index] for k in ("time_s", "q", "v", "a", "iterations")},
            conditioning=conditioning,
        )

    def __repr__(self) -> str:
        n, nq, it = self.time_s.size, self.q.shape[1], self.iterations.max()
        return f"JointMotion(samples={n}, nq={nq}, max_iterations={it})"


def _configuration(model: Any, initial_q: Any) -> NDArray[np.float64]:
    """The Pinocchio configuration (nq,) of ``initial_q``: nv angles (converted) or nq values (kept)."""
    q = np.asarray(initial_q, dtype=float).reshape(-1)
    if q.size == model.nq:
        return q.copy()
    return q_from_angles(model, q)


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
    rows: NewtonRows, path: TaskPath, options: IKOptions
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

    task, model, X = rows.task, rows.model, path.position_m
    n = path.time_s.size
    Q, iters, steps = np.zeros((n, model.nq)), np.zeros(n, int), np.full(n, np.inf)
    q, tol = task.q0.copy(), options.tolerance_rad
    max_iterations = options.max_iterations
    for k in range(n):
        x, step, it, handed = X[k], math.inf, 0, False
        while it < max_iterations and not (step < tol or handed):
            dq = rows.step(q, x)
            q = pin.integrate(model, q, dq)
            before, step, it = step, float(np.abs(dq).max()), it + 1
            if not np.isfinite(dq).all():
                step = math.nan
                break
            handed = it > 1 and step < HANDOFF_RAD and step < 0.25 * before  # contracting
        Q[k], iters[k], steps[k] = q, it, step
        if not (step < tol or handed):  # not converging: go on only if the residual is as small as accepted
            e = rows.at(q, x)[: rows.m, -1]
            if not (math.isfinite(step) and math.sqrt(e @ e) <= 1e-9 * task.scale):
                return Q, iters, steps, k + 1
    return Q, iters, steps, n


def _newton_batched(
    rows: NewtonRows,
    X: NDArray[np.float64],
    options: IKOptions,
    start: NDArray[np.float64],
    min_iterations: int = 0,
    done_iterations: NDArray[np.int64] | None = None,
    done_steps: NDArray[np.float64] | None = None,
) -> tuple[
    NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]
]:
    """Newton from ``start`` (n, nq) towards the points ``X`` (n, 3) [m], all samples stepped together.

    Stops a sample when it has had ``min_iterations`` steps (counting ``done_iterations`` made before,
    whose last steps were ``done_steps`` [rad]), its last step is below the tolerance and its residual
    below ``RESIDUAL_M``; or, failing, at ``max_iterations`` (plus ``POLISH_STEPS`` once its step is below
    the tolerance). Returns q (n, nq), the frame Jacobians (n, 6, nv) and task residuals [m] (n,) at the
    solutions, the iteration counts and the last steps [rad] (n,).
    """
    n, nv, m = len(X), rows.nv, rows.m
    Q = np.array(start, dtype=float)
    Js, E = np.zeros((n, 6, nv)), np.zeros((n, m))
    iters = np.zeros(n, int) if done_iterations is None else np.array(done_iterations)
    step = np.full(n, np.inf) if done_steps is None else np.array(done_steps)  # a fresh start has no step
    active = np.arange(n)
    tol, tol_res = options.tolerance_rad, RESIDUAL_M * rows.task.scale
    while active.size:
        Qa, iters_a = Q[active], iters[active]
        M, Js[active] = rows.stacked(Qa, X[active])
        E[active] = M[:, :m, nv]
        G = np.swapaxes(M, 1, 2) @ M
        small = step[active] < tol
        done = (iters_a >= min_iterations) & small & (np.sqrt(G[:, nv, nv]) < tol_res)
        limit = np.where(small, options.max_iterations + POLISH_STEPS, options.max_iterations)
        go = ~done & (iters_a < limit) & np.isfinite(Qa).all(axis=1)
        active = active[go]
        if active.size:
            dq = _damped_steps(G[go])
            Q[active] = _integrate(rows.model, Qa[go], dq)
            step[active] = np.abs(dq).max(axis=1)
            iters[active] += 1
    return Q, Js, np.sqrt(np.einsum("ni,ni->n", E, E)), iters, step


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


def _diagnose(
    rows: NewtonRows,
    task: Task,
    q: NDArray[np.float64],
    x: NDArray[np.float64],
    k: int,
    tolerance_rad: float,
    done: int,
    singular: bool,
) -> None:
    """Why Newton failed at sample ``k``: go on from ``q`` (up to ``DIAGNOSIS_STEPS``) and say so.

    Newton that stalls (a step below the tolerance) with the end frame still ``OUT_OF_REACH_M`` (times
    the scale) or more from the point has found the closest the arm gets: the point is out of reach
    (:class:`Unreachable`, whatever the conditioning there). Newton that gets there with more steps:
    :class:`IKNotConverged` naming the iterations it needs. Otherwise the caller's message stands.
    """
    import pinocchio as pin

    if not np.isfinite(q).all():
        return
    model, scale = rows.model, task.scale
    for extra in range(1, DIAGNOSIS_STEPS + 1):
        dq = rows.step(q, x)
        if not np.isfinite(dq).all():
            return
        q = pin.integrate(model, q, dq)
        e = rows.at(q, x)[: rows.m, -1]
        gap = math.sqrt(float(e @ e))
        if gap <= 1e-9 * scale:
            if singular:
                return
            raise IKNotConverged(
                f"sample {k}: Newton did not reach point ({format_point(x)}) m in {done} iterations; it "
                f"gets there in {done + extra}: raise ik.max_iterations to {done + extra} or more, or "
                "improve robot.initial_q_rad",
                k,
            )
        if float(np.abs(dq).max()) < tolerance_rad and gap >= OUT_OF_REACH_M * scale:
            raise out_of_reach(rows.arm, task, k, x, gap)


def _check_solutions(
    arm: ArmModel,
    path: TaskPath,
    task: Task,
    rows: NewtonRows,
    Q: NDArray[np.float64],
    Js: NDArray[np.float64],
    res_task: NDArray[np.float64],
    iters: NDArray[np.int64],
    tolerance_rad: float,
    gave_up: int | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Raise at the first singular, unconverged or out-of-limit sample; else ``A = [S J; Z]``, ratios.

    The ratios are sigma_min / sigma_max of ``A`` at every sample. A singular or unconverged sample
    is first diagnosed (:func:`_diagnose`): out of reach, or more iterations needed.

    ``gave_up``: the sample at which Newton in path order gave up (unconverged, whatever its residual).
    """
    n = len(Q)
    A = np.empty((n, arm.model.nv, arm.model.nv))
    m = task.S.shape[0]
    A[:, :m] = task.S @ Js
    A[:, m:] = task.Z
    finite = np.asarray(np.isfinite(Q).all(axis=1) & np.isfinite(A).all(axis=(1, 2)))
    ratio = _singular_value_ratios(np.where(finite[:, None, None], A, 0.0))
    singular = np.logical_or(~finite, ratio < SINGULAR_RATIO)
    unconverged = np.array(~(res_task <= 1e-9 * task.scale), dtype=bool)  # NaN is unconverged
    if gave_up is not None:
        unconverged[gave_up] = True
    beyond = beyond_limits(arm.model, np.where(finite[:, None], Q, 0.0))
    bad = np.flatnonzero(singular | unconverged | beyond)
    if bad.size:
        k = int(bad[0])
        x = path.position_m[k]
        pt = format_point(x)
        if unconverged[k] or singular[k]:
            _diagnose(rows, task, Q[k], x, k, tolerance_rad, int(iters[k]), bool(singular[k]))
        if singular[k]:
            raise Singular(
                f"sample {k}: point ({pt}) m is at (or too near) a singular configuration of the arm "
                f"(sigma_min / sigma_max = {ratio[k]:.2g}); move the path away from it",
                k,
            )
        if unconverged[k]:  # nor in DIAGNOSIS_STEPS more (:func:`_diagnose`): not a matter of iterations
            raise IKNotConverged(
                f"sample {k}: Newton did not reach point ({pt}) m in {iters[k]} iterations (residual "
                f"{res_task[k]:.3g} m), nor in {DIAGNOSIS_STEPS} more (the arm's conditioning there, "
                f"sigma_min / sigma_max = {ratio[k]:.2g}): improve robot.initial_q_rad, or move the path "
                "away from a singular configuration",
                k,
            )
        check_limits(arm.model, Q[k], k, x)
    return A, ratio


def _rates(
    arm: ArmModel, path: TaskPath, task: Task, Q: NDArray[np.float64], A: NDArray[np.float64], data: Any
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Joint rates and accelerations: ``A v = [S [xdot; 0]; 0]``, ``A a = [S ([xddot; 0] - Jdot v); 0]``."""
    import pinocchio as pin

    model, fid = arm.model, arm.end_frame_id
    n, m = len(Q), task.S.shape[0]
    inv = np.asarray(np.linalg.inv(A), dtype=np.float64)
    rhs = np.zeros((n, model.nv, 1))
    rhs[:, :m, 0] = path.velocity_m_s @ task.S[:, :3].T
    V = (inv @ rhs)[..., 0]
    drift = np.empty((n, 6))
    a0 = np.zeros(model.nv)
    for k in range(n):
        pin.forwardKinematics(model, data, Q[k], V[k], a0)
        drift[k] = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector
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
        initial_q: Initial configuration ``q0``, one angle per joint (nv values, as
            ``robot.initial_q_rad``; Pinocchio's nq values are taken as they are): first guess, posture
            of a redundant arm and, without ``path.rotation_world``, the held orientation; ``None`` = the
            neutral one.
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
    q0 = pin.neutral(model) if initial_q is None else _configuration(model, initial_q)
    task = make_task(arm, path, q0, data)
    off = unreachable(arm, path, task)
    if off is not None:  # the samples before it are solved and checked first
        if off.sample == 0:
            raise off
        path = path.take(slice(0, off.sample))
        guesses = None if guesses is None else guesses[: off.sample]
    rows = NewtonRows(arm, task, data)
    gave_up = None
    if guesses is None:  # in path order until Newton converges at each sample, then all at once
        Q, iters, steps, solved = _newton_sequential(rows, path, options)
        gave_up = solved - 1 if solved < len(Q) else None
        part = slice(0, solved)
        Q, Js, res, iters, steps = _newton_batched(
            rows, path.position_m[part], options, Q[part], options.min_iterations, iters[part], steps[part]
        )
    else:
        Q, Js, res, iters, steps = _newton_batched(rows, path.position_m, options, guesses)
    A, ratio = _check_solutions(arm, path, task, rows, Q, Js, res, iters, options.tolerance_rad, gave_up)
    if off is not None:
        raise off
    V, Acc = _rates(arm, path, task, Q, A, data)
    return JointMotion(path.time_s, Q, V, Acc, iters, ratio)


def conditioning_warning(
    joints: JointMotion, points_m: NDArray[np.float64], threshold: float = CONDITIONING_WARNING_RATIO
) -> str | None:
    """A warning when the path comes near a singularity: sigma_min / sigma_max below ``threshold``.

    Args:
        joints: The IK's solution (with its ``conditioning``).
        points_m: (N, 3) the path's points at the same samples [m].
        threshold: The ratio below which the path is flagged.

    Returns:
        One line naming the worst sample, its point and ratio, and how many samples are below the
        threshold; ``None`` when the path stays well conditioned (or the ratios are not known).
    """
    ratio = joints.conditioning
    if ratio is None or ratio.size == 0 or float(ratio.min()) >= threshold:
        return None
    k = int(np.argmin(ratio))
    count = int(np.count_nonzero(ratio < threshold))
    return (
        f"near-singular path: at sample {k}, point ({format_point(points_m[k])}) m, the arm's Jacobian "
        f"has sigma_min / sigma_max = {ratio[k]:.2g} (below {threshold:g} at {count} of {ratio.size} "
        "samples); joint rates and torques grow like 1 / sigma_min there and any resonance warning may "
        "come from that: move the path away from the arm's full stretch or fold"
    )
