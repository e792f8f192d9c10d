"""Inverse kinematics of the end frame's position: Newton-Raphson, then joint rates and accelerations.

Position: ``q_{k+1} = q_k (+) J^+ (x - f(q_k))`` (``(+)`` = ``pin.integrate``), warm-started from the
previous sample. Rates: ``v = J^+ xdot``; accelerations: ``a = J^+ (xddot - Jdot v)``, where ``Jdot v``
is the end frame's classical acceleration at ``a = 0``. ``J`` is the position rows of the frame Jacobian
(``LOCAL_WORLD_ALIGNED``); for a planar arm, only the two rows in its plane.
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

__all__ = ["JointMotion", "solve_ik", "reach", "RESIDUAL_M", "SINGULAR_RATIO"]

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


def _fk(arm: ArmModel, data: Any, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    import pinocchio as pin

    model = arm.model
    pin.framesForwardKinematics(model, data, q)
    J = pin.computeFrameJacobian(model, data, q, arm.end_frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
    return np.array(data.oMf[arm.end_frame_id].translation), J


def solve_ik(arm: ArmModel, path: TaskPath, options: IKOptions, initial_q: Any = None) -> JointMotion:
    """Joint positions, rates and accelerations that move the end frame along ``path``.

    Args:
        arm: The arm.
        path: The task path.
        options: Step tolerance [rad] and iteration bounds (the seed's 0.001 rad, 5..20); Newton keeps
            going past the step tolerance until the position residual is below ``RESIDUAL_M``.
        initial_q: Guess for the first sample (nq values); ``None`` = the model's neutral configuration.

    Returns:
        The joint motion.

    Raises:
        Unreachable: A point is outside the reach (or off a planar arm's plane).
        Singular: The Jacobian is singular at a sample.
        IKNotConverged: Newton did not converge.
    """
    import pinocchio as pin

    model, data = arm.model, arm.model.createData()
    q = pin.neutral(model) if initial_q is None else np.asarray(initial_q, dtype=float).copy()
    P = _rows(arm)
    base, outer, inner = reach(arm, q)
    scale = max(1.0, outer)
    offset = None
    if arm.plane_normal is not None:
        offset = float(np.dot(arm.plane_normal, _fk(arm, data, q)[0]))
    n = path.time_s.size
    Q, V, A, iters = (
        np.zeros((n, model.nq)),
        np.zeros((n, model.nv)),
        np.zeros((n, model.nv)),
        np.zeros(n, int),
    )
    for k in range(n):
        x = path.position_m[k]
        pt = ", ".join(f"{c:.6g}" for c in x)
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
        step = np.inf
        it = 0
        while True:
            p, J = _fk(arm, data, q)
            r = P @ (x - p)
            if (
                it >= options.min_iterations
                and step < options.tolerance_rad
                and np.linalg.norm(r) < RESIDUAL_M * scale
            ):
                break
            limit = options.max_iterations + (POLISH_STEPS if step < options.tolerance_rad else 0)
            if it >= limit or not np.all(np.isfinite(q)):
                break
            dq = np.linalg.lstsq(P @ J, r, rcond=None)[0]
            q = pin.integrate(model, q, dq)
            step = float(np.max(np.abs(dq)))
            it += 1
        p, J = _fk(arm, data, q)
        Jr = P @ J
        sv = np.linalg.svd(Jr, compute_uv=False)
        if not np.all(np.isfinite(q)) or sv[-1] < SINGULAR_RATIO * sv[0]:
            raise Singular(
                f"sample {k}: point ({pt}) m is at (or too near) a singular configuration of the arm "
                f"(sigma_min / sigma_max = {sv[-1] / sv[0]:.2g}); move the path away from it",
                k,
            )
        res = float(np.linalg.norm(P @ (x - p)))
        if res > 1e-9 * scale:
            raise IKNotConverged(
                f"sample {k}: Newton-Raphson did not reach point ({pt}) m in {it} iterations "
                f"(residual {res:.3g} m); raise ik.max_iterations or improve robot.initial_q_rad",
                k,
            )
        v = np.linalg.lstsq(Jr, P @ path.velocity_m_s[k], rcond=None)[0]
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        drift = pin.getFrameClassicalAcceleration(
            model, data, arm.end_frame_id, pin.LOCAL_WORLD_ALIGNED
        ).linear
        a = np.linalg.lstsq(Jr, P @ (path.acceleration_m_s2[k] - drift), rcond=None)[0]
        Q[k], V[k], A[k], iters[k] = q, v, a, it
    return JointMotion(path.time_s, Q, V, A, iters)
