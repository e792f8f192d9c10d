"""Task paths: position, velocity and acceleration of the end frame, and the payload, at N instants.

Samples are ``t_k = k T / N`` (k = 0..N-1), ``T = 60 / speed_cpm``, ``phi = 2 pi t / T``:

- circle: ``p = c + r (cos(phi) s + sin(phi) (n x s))`` (counter-clockwise about the normal ``n``);
- line: ``p = mid + (start - mid) cos(phi)``, ``mid = (start + end) / 2``;
- waypoints: a closed periodic cubic spline (scipy ``CubicSpline``, ``bc_type="periodic"``) through the
  points, time-parameterised by chord length (knot k at ``T`` times the chord length up to point k over
  the closed polygon's length).

Derivatives are analytic (the spline's own). The payload acts at the end frame, world frame.
Orientation ``fixed``: the end frame holds ``rotation_world`` (from ``orientation_rpy_rad``,
``R = Rz(yaw) Ry(pitch) Rx(roll)``), or, when that is ``None``, its orientation at the initial
configuration (set by :func:`flexpin.motion.ik.solve_ik`); its angular velocity and acceleration are zero.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.base.arrays import cross, readonly
from flexpin.base.fourier import resample
from flexpin.errors import StudyError
from flexpin.study.spec import PayloadSpec, TrajectorySpec

__all__ = ["TaskPath", "sample_path", "payload_force", "rpy_matrix"]

#: Relative speed below which an instant counts as one of zero velocity.
ZERO_SPEED = 1e-12


#: The per-sample fields of :class:`TaskPath`.
SAMPLED = (
    "time_s",
    "position_m",
    "velocity_m_s",
    "acceleration_m_s2",
    "payload_force_n",
    "payload_moment_nm",
    "deviation_direction",
)


@dataclass(frozen=True)
class TaskPath:
    """The end frame's required motion and the payload at N samples (world frame, SI units).

    Attributes:
        kind: The path kind.
        time_s: (N,) sample instants [s].
        period_s: T [s].
        position_m, velocity_m_s, acceleration_m_s2: (N, 3) end-frame motion.
        payload_force_n, payload_moment_nm: (N, 3) payload at the end frame [N], [N m].
        deviation_direction: (N, 3) unit in-plane normal of the path (``docs/conventions.md``).
        orientation: ``"free"`` (position only) or ``"fixed"`` (one orientation held all along).
        rotation_world: (3, 3) the held orientation (columns: end-frame axes in the world frame), or
            ``None`` (fixed: the end frame's orientation at the initial configuration).
    """

    kind: str
    time_s: NDArray[np.float64]
    period_s: float
    position_m: NDArray[np.float64]
    velocity_m_s: NDArray[np.float64]
    acceleration_m_s2: NDArray[np.float64]
    payload_force_n: NDArray[np.float64]
    payload_moment_nm: NDArray[np.float64]
    deviation_direction: NDArray[np.float64]
    orientation: str = "free"
    rotation_world: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        if self.orientation not in ("free", "fixed"):
            raise ValueError(f"TaskPath.orientation: expected 'free' or 'fixed', got {self.orientation!r}")
        if self.rotation_world is not None:
            R = readonly(self.rotation_world, (3, 3), "TaskPath.rotation_world")
            if np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0:
                raise ValueError("TaskPath.rotation_world: not a rotation matrix")
            object.__setattr__(self, "rotation_world", R)
        n = np.shape(self.time_s)[0]
        object.__setattr__(self, "time_s", readonly(self.time_s, (n,), "TaskPath.time_s"))
        for name in SAMPLED[1:]:
            object.__setattr__(self, name, readonly(getattr(self, name), (n, 3), f"TaskPath.{name}"))

    def take(self, index: slice | NDArray[np.int64]) -> TaskPath:
        """The same path at a subset of its samples (e.g. ``slice(0, 1)``: the first one)."""
        return replace(self, **{name: getattr(self, name)[index] for name in SAMPLED})

    def __repr__(self) -> str:
        return f"TaskPath(kind={self.kind!r}, samples={self.time_s.size}, period_s={self.period_s:g})"


def _kinematics(spec: TrajectorySpec, t: NDArray[np.float64]) -> tuple[Any, ...]:
    """Return p, v, a, deviation direction and the speed scale of the path."""
    T = spec.period_s
    w = 2 * np.pi / T
    phi = w * t
    n = np.asarray(spec.normal)
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    if spec.kind == "circle":
        e1 = np.asarray(spec.start_direction)
        e2 = cross(n, e1)
        r = float(spec.radius_m)  # type: ignore[arg-type]
        radial = c * e1 + s * e2
        p = np.asarray(spec.center_m) + r * radial
        v = r * w * (-s * e1 + c * e2)
        a = -r * w**2 * radial
        return p, v, a, radial, r * w
    if spec.kind == "seed_inp":
        inp = spec.inp
        p, v, a = (resample(x, t.size) for x in (inp.position_m, inp.velocity_m_s, inp.acceleration_m_s2))
        dev = cross(v, n)
        size = np.linalg.norm(dev, axis=1)
        for k in np.flatnonzero(size < 1e-9 * max(float(size.max()), 1e-300)):  # at rest: keep the last
            dev[k] = dev[k - 1]
            size[k] = size[k - 1]
        return p, v, a, dev / size[:, None], float(np.max(np.linalg.norm(v, axis=1)))
    if spec.kind == "line":
        start, end = np.asarray(spec.start_m), np.asarray(spec.end_m)
        mid, half = (start + end) / 2, (start - end) / 2
        p = mid + c * half
        v = -w * s * half
        a = -(w**2) * c * half
        d = cross(end - start, n)
        dev = np.tile(d / np.linalg.norm(d), (t.size, 1))
        return p, v, a, dev, float(np.linalg.norm(half)) * w
    from scipy.interpolate import CubicSpline

    pts = np.asarray(spec.points_m)
    closed = np.vstack([pts, pts[:1]])
    chord = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    knots = np.concatenate([[0.0], np.cumsum(chord)]) / chord.sum() * T
    spline = CubicSpline(knots, closed, bc_type="periodic", axis=0)
    tau = np.mod(t, T)
    p, v, a = spline(tau), spline(tau, 1), spline(tau, 2)
    tangent = cross(v, n)
    norms = np.linalg.norm(tangent, axis=1)
    if np.any(norms < 1e-12 * max(1.0, float(np.max(norms)))):
        raise StudyError(
            "trajectory.points_m: the spline stops or runs along the normal; cannot set the "
            "deviation direction",
            key="trajectory.points_m",
        )
    return p, v, a, tangent / norms[:, None], float(chord.sum()) / T


def payload_force(
    payload: PayloadSpec, velocity_m_s: NDArray[np.float64], speed_scale_m_s: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Payload force and moment at the end frame, world frame, at each sample.

    ``tangential``: ``F = -|F| v / |v|`` (opposing the motion; zero at an instant of zero velocity, the
    mean of both sides); ``seed_line``: ``F = (0, -|F|, 0)`` while ``v_y > 0``, zero while ``v_y < 0``,
    ``(0, -|F|/2, 0)`` when ``|v_y|`` is below ``1e-12`` of the speed scale; ``constant``: the given force
    and moment; ``none``: zero.

    Args:
        payload: The payload spec.
        velocity_m_s: (N, 3) end-frame velocity.
        speed_scale_m_s: The path's characteristic speed, for the zero-velocity test.

    Returns:
        (N, 3) force [N] and (N, 3) moment [N m].
    """
    v = np.asarray(velocity_m_s, dtype=float)
    F = np.zeros_like(v)
    M = np.zeros_like(v)
    eps = ZERO_SPEED * speed_scale_m_s
    if payload.kind == "tangential":
        speed = np.linalg.norm(v, axis=1)
        moving = speed > eps
        F[moving] = -payload.magnitude_n * v[moving] / speed[moving, None]
    elif payload.kind == "seed_line":
        F[:, 1] = np.where(
            v[:, 1] > eps, -payload.magnitude_n, np.where(v[:, 1] < -eps, 0.0, -payload.magnitude_n / 2)
        )
    elif payload.kind == "constant":
        F[:] = payload.force_n
        M[:] = payload.moment_nm
    return F, M


def sample_path(trajectory: TrajectorySpec, payload: PayloadSpec, n_samples: int) -> TaskPath:
    """Sample the task path and the payload at ``t_k = k T / n_samples``, k = 0..n_samples-1.

    Args:
        trajectory: The path spec.
        payload: The payload spec.
        n_samples: N >= 1 (any N; the study's ``samples`` is only the output resolution).

    Returns:
        The sampled task path.
    """
    if isinstance(n_samples, bool) or not isinstance(n_samples, int | np.integer) or n_samples < 1:
        raise StudyError(f"sample_path: n_samples must be a positive integer, got {n_samples!r}")
    t = np.arange(int(n_samples)) * trajectory.period_s / int(n_samples)
    p, v, a, dev, scale = _kinematics(trajectory, t)
    F, M = payload_force(payload, v, float(scale))
    if trajectory.kind == "seed_inp":  # the file's force inputs are the payload
        F = resample(trajectory.inp.payload_force_n, t.size)
    rpy = trajectory.orientation_rpy_rad
    R = None if rpy is None else rpy_matrix(np.asarray(rpy, dtype=float))
    return TaskPath(trajectory.kind, t, trajectory.period_s, p, v, a, F, M, dev, trajectory.orientation, R)


def rpy_matrix(rpy_rad: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` of roll, pitch, yaw [rad] (the URDF convention)."""
    r, p, y = (float(x) for x in rpy_rad)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx
