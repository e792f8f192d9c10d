"""Motions in time: the move laws, joint trajectories from tables and arrays, and their task paths.

Laws of a rest-to-rest segment, ``q = q0 + (q1 - q0) s(u)``, ``u = t / move_s``:

- quintic: ``s = 10 u^3 - 15 u^4 + 6 u^5`` (zero rate and acceleration at both ends);
- trapezoid (trapezoidal velocity, blend fraction ``b``, ``V = 1 / (1 - b)``): ``s = V u^2 / (2 b)`` for
  ``u < b``, ``V (u - b / 2)`` up to ``1 - b``, then ``1 - V (1 - u)^2 / (2 b)``.

Rates and accelerations are the laws' exact derivatives (where the acceleration steps, the mean of its
two sides: :func:`law`). A joint table (a file or
:class:`JointTrajectory`) is interpolated: with rate and acceleration columns by quintic Hermite
polynomials (``scipy.interpolate.BPoly.from_derivatives``: q, v and a exact at the rows), with rates only
by cubic Hermite ones, otherwise by a C2 cubic spline (``CubicSpline``; periodic for a periodic table,
not-a-knot otherwise), whose second derivative is the acceleration. After the last row of a move the arm
holds the last pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import BPoly, CubicHermiteSpline, CubicSpline

from flexpin.base.arrays import cross, readonly, repeats_last_from
from flexpin.errors import StudyError, UsageError, nearest
from flexpin.motion.ik import JointMotion
from flexpin.motion.limits import LIMIT_TOLERANCE_RAD, limited_joints
from flexpin.motion.path import TaskPath, payload_force, rpy_matrix
from flexpin.robot.joints import angles_from_q, is_continuous, q_from_angles
from flexpin.robot.model import ArmModel
from flexpin.study import ranges as rg
from flexpin.study.joint_file import ACCELERATION, MIN_STEP_S, RATE, TIME_S, outside, too_close, wrap_problem
from flexpin.study.moves import UNIFORM, move_samples, resolution_problem
from flexpin.study.spec import JointTable, MoveSpec, PayloadSpec, TrajectorySpec

__all__ = [
    "JointTrajectory",
    "law",
    "move_times",
    "joint_motion",
    "joint_task_path",
    "move_task_path",
    "table_end_rates",
    "trajectory_spec",
]

FloatArray = NDArray[np.float64]

#: Normalised times within this of a step of a law's acceleration are at the step (sample instants
#: k * output_step_s carry rounding).
STEP_TOLERANCE = 1e-9


def law(name: str, u: FloatArray, blend_fraction: float = 0.25) -> tuple[FloatArray, FloatArray, FloatArray]:
    """s(u), s'(u), s''(u) of a rest-to-rest law at ``u`` in [0, 1] (clipped outside).

    Where s'' steps (the trapezoid at u = b and 1 - b) it is the mean of its two sides: a load sampled
    there and interpolated linearly between the samples then steps at the right instant on average
    (with the value of one side the step would shift by half a sample interval, and the ringing it
    starts would converge only to first order in the output step).

    Args:
        name: ``"quintic"`` or ``"trapezoid"``.
        u: Normalised time t / move_s.
        blend_fraction: b in (0, 0.5] (trapezoid).
    """
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    if name == "quintic":
        return (
            10 * u**3 - 15 * u**4 + 6 * u**5,
            30 * u**2 - 60 * u**3 + 30 * u**4,
            60 * u - 180 * u**2 + 120 * u**3,
        )
    if name != "trapezoid":
        raise ValueError(f"unknown move law {name!r}")
    b = float(blend_fraction)
    V = 1.0 / (1.0 - b)
    for step in (b, 1.0 - b):  # an instant at a step of s'' within rounding is at the step
        u = np.where(np.abs(u - step) <= STEP_TOLERANCE, step, u)
    rise, fall = u < b, u > 1.0 - b
    s = np.where(rise, V * u**2 / (2 * b), np.where(fall, 1 - V * (1 - u) ** 2 / (2 * b), V * (u - b / 2)))
    ds = np.where(rise, V * u / b, np.where(fall, V * (1 - u) / b, V))
    below = np.where(u <= b, V / b, np.where(fall, -V / b, 0.0))  # s'' as u is approached from below
    above = np.where(rise, V / b, np.where(u >= 1.0 - b, -V / b, 0.0))  # and from above
    return s, ds, (below + above) / 2


def move_times(trajectory: TrajectorySpec, samples: int | None = None) -> FloatArray:
    """The sample instants: ``k * output_step_s`` for a move (k = 0..samples-1), ``k T / N`` for a cycle."""
    n = trajectory.samples if samples is None else int(samples)
    return np.arange(n, dtype=float) * float(trajectory.period_s / n)


def _law_angles(move: MoveSpec, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Angles, rates and accelerations of a ``joint`` move through its poses at the instants t."""
    poses = np.asarray(move.poses_rad)
    q = np.repeat(poses[-1:], t.size, axis=0)
    v, a = np.zeros_like(q), np.zeros_like(q)
    durations = np.asarray(move.move_s, dtype=float)
    ends = np.cumsum(durations)
    for end, d in zip(ends, durations, strict=True):  # an instant at a segment's end within rounding is there
        t = np.where(np.abs(t - end) <= STEP_TOLERANCE * d, end, t)
    last = np.zeros_like(a)  # at a segment's end: the acceleration it ends with
    starts = np.concatenate([[0.0], ends[:-1]])  # each the previous end exactly (end - d would round)
    for i, (start, end, d) in enumerate(zip(starts, ends, durations, strict=True)):
        inside = (t >= start) & (t < end)
        s, ds, dds = law(move.law, (t[inside] - start) / d, move.blend_fraction)
        step = poses[i + 1] - poses[i]
        q[inside] = poses[i] + s[:, None] * step
        v[inside] = ds[:, None] * step / d
        a[inside] = dds[:, None] * step / d**2
        last[t == end] = law(move.law, np.ones(1), move.blend_fraction)[2] * step / d**2
    # a segment's end holds the next segment's (or the hold's) first acceleration: the mean of both sides
    at_end = np.isin(t, ends)
    a[at_end] = (a[at_end] + last[at_end]) / 2
    return q, v, a


@dataclass(frozen=True)
class JointTrajectory:
    """A joint motion given as arrays, e.g. from a planner, crocoddyl, pink or a robot log.

    ``flexpin.analyze(study, motion=JointTrajectory(time_s, q))`` analyses it instead of the study's
    trajectory. Without ``periodic`` it is a move from rest: marched from the first row, the last pose
    held for ``hold_s``, output every ``output_step_s``.

    Attributes:
        time_s: (n,) strictly increasing instants from 0 [s] (a periodic one uniformly spaced: its period
            is n times the step, the last row wrapping to the first).
        q: (n, nv) one angle [rad] (or length [m]) per moving joint, or (n, nq) Pinocchio configurations
            (e.g. from ``pin.interpolate``).
        v: (n, nv) rates, or ``None`` (from the interpolating spline).
        a: (n, nv) accelerations, or ``None`` (from the spline; needs ``v`` when given).
        periodic: One period of a cycle (the periodic solver runs on it).
        hold_s: Time held still after the last row [s] (a move).
        output_step_s: Spacing of the output samples [s] (a move).
        names: The joints of the columns (default: the arm's moving joints, root to tip).
    """

    time_s: Any
    q: Any
    v: Any = None
    a: Any = None
    periodic: bool = False
    hold_s: float = 0.5
    output_step_s: float = 1e-3
    names: tuple[str, ...] | None = field(default=None)

    def __post_init__(self) -> None:
        def arr(x: Any, name: str) -> FloatArray:
            try:
                if np.iscomplexobj(x):
                    raise TypeError
                out = np.array(x, dtype=float)
            except (TypeError, ValueError):
                raise UsageError(f"JointTrajectory.{name} must be an array of real numbers") from None
            if out.ndim == 0:
                raise UsageError(f"JointTrajectory.{name} must be an array of numbers, got {x!r:.40}")
            if not np.all(np.isfinite(out)):
                k = np.argwhere(~np.isfinite(out))[0]
                raise UsageError(f"JointTrajectory.{name}: a non-finite value at {tuple(int(i) for i in k)}")
            return out

        t = arr(self.time_s, "time_s")
        if t.ndim != 1 or t.size < 2:
            raise UsageError(f"JointTrajectory.time_s must be (n,) with n >= 2, got shape {t.shape}")
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            raise UsageError(f"JointTrajectory.time_s must strictly increase: row {int(bad[0]) + 1} does not")
        if t[0] != 0.0:
            raise UsageError(f"JointTrajectory.time_s must start at 0, got {t[0]:g}")
        close = too_close(t)
        if close is not None or t[-1] > TIME_S.high:
            k = t.size - 1 if close is None else close
            raise UsageError(
                f"JointTrajectory.time_s: row {k} at {t[k]:.17g} s: rows at least {MIN_STEP_S:g} s apart, "
                f"up to {TIME_S.high:g} s, are accepted"
            )
        q = arr(self.q, "q")
        if q.ndim != 2 or len(q) != t.size:
            raise UsageError(f"JointTrajectory.q must be (n={t.size}, joints), got shape {q.shape}")
        object.__setattr__(self, "time_s", readonly(t))
        object.__setattr__(self, "q", readonly(q))
        for name in ("v", "a"):
            value = getattr(self, name)
            if value is not None:
                x = arr(value, name)
                if x.ndim != 2 or len(x) != t.size:
                    raise UsageError(f"JointTrajectory.{name} must be (n={t.size}, nv), got shape {x.shape}")
                object.__setattr__(self, name, readonly(x))
        for name, rng in (("q", rg.JOINT_Q), ("v", RATE), ("a", ACCELERATION)):  # as a joint file's
            x = getattr(self, name)
            flat = None if x is None else outside(x, rng)
            if flat is not None:
                k = np.unravel_index(flat, x.shape)
                raise UsageError(f"JointTrajectory.{name}[{k[0]}, {k[1]}] = {x[k]:g} is outside {rng.text()}")
        if self.names is not None:
            names = self.names
            if isinstance(names, str) or not all(isinstance(n, str) for n in names):
                raise UsageError(
                    f"JointTrajectory.names must be a sequence of joint names, got {names!r:.60}"
                )
            if len(set(names)) != len(names):
                raise UsageError(f"JointTrajectory.names names a joint twice: {list(names)!r:.80}")
            object.__setattr__(self, "names", tuple(names))
        if self.a is not None and self.v is None:
            raise UsageError("JointTrajectory.a needs v too (or give neither: both come from the spline)")
        for name, lo in (("hold_s", 0.0), ("output_step_s", 1e-6)):
            x = getattr(self, name)
            if isinstance(x, bool) or not isinstance(x, int | float) or not np.isfinite(x) or x < lo:
                raise UsageError(f"JointTrajectory.{name} must be a number >= {lo:g}, got {x!r}")

    def table(self, arm: ArmModel) -> JointTable:
        """The arrays as a joint table of angles on ``arm`` (Pinocchio configurations converted)."""
        model = arm.model
        q = self.q
        names = tuple(self.names) if self.names is not None else tuple(arm.joint_names)
        if q.shape[1] == model.nq and model.nq != model.nv and self.names is None:
            q = angles_from_q(model, q)
        if q.shape[1] != len(names):
            given = "names" if self.names is not None else f"moving joints ({', '.join(names)})"
            if model.nq == model.nv:
                nq = ""
            elif self.names is None:
                nq = f", or {model.nq} configuration values"
            else:
                nq = f" ({model.nq} columns are Pinocchio configurations: give them without names)"
            raise UsageError(
                f"JointTrajectory.q has {q.shape[1]} columns for the {len(names)} {given}: give one "
                f"column per joint{nq}"
            )
        for rate in ("v", "a"):
            x = getattr(self, rate)
            if x is not None and x.shape[1] != len(names):
                raise UsageError(
                    f"JointTrajectory.{rate} has {x.shape[1]} columns for the {len(names)} joints of q"
                )
        return JointTable(
            "JointTrajectory", tuple(names), self.time_s, q, self.v, self.a, tuple(range(len(q)))
        )


def trajectory_spec(motion: JointTrajectory, arm: ArmModel, samples: int | None = None) -> TrajectorySpec:
    """The trajectory spec of a :class:`JointTrajectory` on ``arm`` (it replaces the study's).

    Raises:
        UsageError: Too few or too many samples for the step, or a periodic one not uniformly spaced.
    """
    table = motion.table(arm)
    t = table.time_s
    if motion.periodic:
        steps = np.diff(t)
        if np.ptp(steps) > UNIFORM * float(np.mean(steps)):
            raise UsageError("JointTrajectory: a periodic trajectory must be uniformly spaced in time")
        wrap = wrap_problem(table.q, table.names)
        if wrap:
            raise UsageError(f"JointTrajectory: periodic, but {wrap}")
        period = float(np.mean(steps)) * len(t)
        n = len(t) if samples is None else samples
        move = MoveSpec("file", 0.25, (), 0.0, period / n, table=table, periodic=True)
        return TrajectorySpec(kind="joint_file", period_s=period, samples=n, orientation="free", move=move)
    step = float(motion.output_step_s)
    coarse = resolution_problem(float(t[-1]), step)
    if coarse:
        raise UsageError(f"JointTrajectory.output_step_s: {coarse}")
    move = MoveSpec("file", 0.25, (), float(motion.hold_s), step, table=table)
    n = move_samples(move.duration_s, step)
    if not 4 <= n <= 10**8:
        raise UsageError(
            f"JointTrajectory: {n} output samples at output_step_s = {step:g} s (4..1e8 accepted)"
        )
    return TrajectorySpec(kind="joint_file", period_s=n * step, samples=n, orientation="free", move=move)


def _columns(table: JointTable, arm: ArmModel) -> NDArray[np.int64]:
    """For each of the arm's moving joints, its column in the table.

    Raises:
        StudyError: A joint of the arm without a column, or a column naming no moving joint.
    """
    names = list(arm.joint_names)
    unknown = [n for n in table.names if n not in names]
    where = (
        f"trajectory.file {table.source}" if table.source != "JointTrajectory" else "JointTrajectory.names"
    )
    if unknown:
        hint = next((n for n in names if n.lower() == unknown[0].lower()), None) or nearest(unknown[0], names)
        tip = f"; did you mean {hint!r}?" if hint else ""
        raise StudyError(
            f"{where}: column {unknown[0]!r} names no moving joint of the arm (joints: {', '.join(names)}"
            f"{tip})",
            key="trajectory.file",
        )
    missing = [n for n in names if n not in table.names]
    if missing:
        raise StudyError(
            f"{where}: no column for joint {missing[0]!r} (the arm's moving joints: {', '.join(names)})",
            key="trajectory.file",
        )
    return np.array([table.names.index(n) for n in names])


def _where(table: JointTable) -> str:
    """A table's place in messages: its file, or the arrays."""
    return f"trajectory.file {table.source}" if table.source != "JointTrajectory" else "JointTrajectory"


def _turning(arm: ArmModel) -> NDArray[np.bool_]:
    """For each moving joint (nv order), whether it is continuous (its angle unbounded)."""
    mask = np.zeros(arm.model.nv, dtype=bool)
    for joint in arm.model.joints[1:]:
        if is_continuous(joint):
            mask[joint.idx_v] = True
    return mask


def _check_table_limits(table: JointTable, arm: ArmModel, cols: NDArray[np.int64]) -> None:
    """Refuse a row outside a joint's position limits, naming the file, line and column."""
    model = arm.model
    names = list(arm.joint_names)
    for j, _, lo, hi in limited_joints(model):
        c = cols[names.index(model.names[j])]
        x = table.q[:, c]
        bad = np.flatnonzero((x < lo - LIMIT_TOLERANCE_RAD) | (x > hi + LIMIT_TOLERANCE_RAD))
        if bad.size:
            k = int(bad[0])
            line = table.lines[k] if table.lines else k
            where = (
                f"trajectory.file {table.source}, line {line}"
                if table.source != "JointTrajectory"
                else f"JointTrajectory row {k}"
            )
            raise StudyError(
                f"{where}, column {table.names[c]!r}: {x[k]:.6g} is beyond the joint's limit "
                f"[{lo:.6g}, {hi:.6g}] (robot.joint_limits_rad overrides the URDF's limits)",
                key="trajectory.file",
            )


class _TableMotion:
    """The interpolant of a joint table: angles, rates and accelerations at any instant."""

    def __init__(
        self,
        table: JointTable,
        cols: NDArray[np.int64],
        periodic: bool,
        turning: NDArray[np.bool_] | None = None,
    ) -> None:
        t, q = table.time_s, table.q[:, cols]
        if turning is not None and turning.any():  # continuous joints' angles, unwrapped along the rows
            q = q.copy()
            q[:, turning] = np.unwrap(q[:, turning], axis=0)
            wound = turning & (np.abs(q[-1] - q[0]) > np.pi)
            if periodic and wound.any():
                j = int(np.argmax(wound))
                raise StudyError(
                    f"{_where(table)}: column {table.names[int(cols[j])]!r}, a continuous joint, turns by "
                    f"{(q[-1, j] - q[0, j]) / (2 * np.pi):.3g} turns from the first row to the last: a "
                    "periodic table must come back to its first pose (give a turning motion as a move, "
                    "periodic = false)",
                    key="trajectory.file",
                )
        v = None if table.v is None else table.v[:, cols]
        a = None if table.a is None else table.a[:, cols]
        self.periodic, self.end = periodic, float(t[-1])
        if periodic:
            self.period = float(np.mean(np.diff(t))) * len(t)
            t, q = np.append(t, self.period), np.vstack([q, q[:1]])
            v = None if v is None else np.vstack([v, v[:1]])
            a = None if a is None else np.vstack([a, a[:1]])
            self.end = self.period
        if a is not None and v is not None:
            self.curve: Any = BPoly.from_derivatives(t, np.stack([q, v, a], axis=1))
        elif v is not None:
            self.curve = CubicHermiteSpline(t, q, v, axis=0)
        else:
            self.curve = CubicSpline(t, q, axis=0, bc_type="periodic" if periodic else "not-a-knot")

    def at(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        tau = np.mod(t, self.period) if self.periodic else np.minimum(t, self.end)
        q, v, a = self.curve(tau), self.curve(tau, 1), self.curve(tau, 2)
        if not self.periodic:
            after = t > self.end
            v[after], a[after] = 0.0, 0.0
        return np.asarray(q), np.asarray(v), np.asarray(a)


def joint_motion(arm: ArmModel, trajectory: TrajectorySpec, samples: int | None = None) -> JointMotion:
    """The joint motion of a ``joint`` or ``joint_file`` trajectory at its samples (or ``samples``).

    Raises:
        StudyError: A table whose columns do not match the arm's joints, or a value beyond a limit.
    """
    move = trajectory.move
    if move is None or not trajectory.in_joint_space:
        raise ValueError(f"joint_motion: trajectory kind {trajectory.kind!r} is not given in joint space")
    t = move_times(trajectory, samples)
    if move.table is not None:
        cols = _columns(move.table, arm)
        _check_table_limits(move.table, arm, cols)
        angles, v, a = _TableMotion(move.table, cols, move.periodic, _turning(arm)).at(t)
    else:
        poses = np.asarray(move.poses_rad)
        if poses.shape[1] != arm.model.nv:
            raise StudyError(
                f"trajectory: the poses have {poses.shape[1]} joint values, the arm has {arm.model.nv} "
                "moving "
                f"joints ({', '.join(arm.joint_names)})",
                key="trajectory.q_start_rad" if len(poses) == 2 else "trajectory.waypoints_rad",
            )
        _check_pose_limits(arm, poses)
        angles, v, a = _law_angles(move, t)
    Q = np.array([q_from_angles(arm.model, x) for x in angles]) if arm.model.nq != arm.model.nv else angles
    return JointMotion(t, Q, v, a, np.zeros(t.size, dtype=np.int64))


def table_end_rates(arm: ArmModel, trajectory: TrajectorySpec) -> tuple[float, FloatArray]:
    """A joint table's last instant [s] and the joint rates there [rad/s] (the interpolant's, or given)."""
    move = trajectory.move
    if move is None or move.table is None:
        raise ValueError("table_end_rates: the trajectory is not a joint table")
    end = float(move.table.time_s[-1])
    cols = _columns(move.table, arm)
    _, v, _ = _TableMotion(move.table, cols, move.periodic, _turning(arm)).at(np.array([end]))
    return end, v[0]


def _check_pose_limits(arm: ArmModel, poses: FloatArray) -> None:
    model, names = arm.model, list(arm.joint_names)
    for j, _, lo, hi in limited_joints(model):
        c = names.index(model.names[j])
        for i, x in enumerate(poses[:, c]):
            if not lo - LIMIT_TOLERANCE_RAD <= x <= hi + LIMIT_TOLERANCE_RAD:
                raise StudyError(
                    f"trajectory: pose {i} puts joint {model.names[j]!r} at {x:.6g}, beyond its limit "
                    f"[{lo:.6g}, {hi:.6g}] (robot.joint_limits_rad overrides the URDF's limits)",
                    key="trajectory.waypoints_rad" if len(poses) > 2 else "trajectory.q_end_rad",
                )


def _fill_at_rest(direction: FloatArray, moving: NDArray[np.bool_]) -> FloatArray:
    """Where the path is at rest, the direction of the nearest moving sample."""
    if not moving.any() or moving.all():
        return direction
    idx = np.flatnonzero(moving)
    nearest = idx[np.clip(np.searchsorted(idx, np.arange(len(direction))), 0, len(idx) - 1)]
    before = idx[np.clip(np.searchsorted(idx, np.arange(len(direction))) - 1, 0, len(idx) - 1)]
    k = np.arange(len(direction))
    pick = np.where(np.abs(before - k) < np.abs(nearest - k), before, nearest)
    return direction[pick]


def _normal_direction(velocity: FloatArray, normal: FloatArray) -> FloatArray:
    """The unit in-plane normal ``v x n`` of the path, carried over the instants at rest."""
    d = cross(velocity, np.broadcast_to(normal, velocity.shape))
    size = np.linalg.norm(d, axis=1)
    scale = float(size.max()) if size.size else 0.0
    moving = size > 1e-9 * scale if scale > 0 else np.zeros(len(d), bool)
    out = np.zeros_like(d)
    out[moving] = d[moving] / size[moving, None]
    return _fill_at_rest(out, moving)


def joint_task_path(
    arm: ArmModel, trajectory: TrajectorySpec, payload: PayloadSpec, joints: JointMotion
) -> TaskPath:
    """The end frame's path along a joint motion (forward kinematics), with the payload.

    The deviation direction is the path's in-plane normal ``v x n`` (n: the plane normal of a planar
    arm, else world z), that of the nearest moving instant while the end frame is at rest.
    """
    import pinocchio as pin

    model, data, fid = arm.model, arm.model.createData(), arm.end_frame_id
    n = joints.time_s.size
    p, v, a = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    rest = repeats_last_from(joints.q, joints.v, joints.a)  # a final rest: its first sample, repeated
    for k in range(rest + 1):
        pin.forwardKinematics(model, data, joints.q[k], joints.v[k], joints.a[k])
        p[k] = pin.updateFramePlacement(model, data, fid).translation
        v[k] = pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
        a[k] = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
    p[rest:], v[rest:], a[rest:] = p[rest], v[rest], a[rest]
    normal = np.array([0.0, 0.0, 1.0]) if arm.plane_normal is None else np.asarray(arm.plane_normal)
    direction = _normal_direction(v, normal)
    speed = float(np.max(np.linalg.norm(v, axis=1)))
    F, M = payload_force(payload, v, speed)
    return TaskPath(trajectory.kind, joints.time_s, trajectory.period_s, p, v, a, F, M, direction)


def move_task_path(trajectory: TrajectorySpec, payload: PayloadSpec, samples: int | None = None) -> TaskPath:
    """The end frame's straight move (kind ``move``) at the samples, with the payload."""
    move = trajectory.move
    if move is None or move.points_m is None:
        raise ValueError("move_task_path: not a task-space move")
    t = move_times(trajectory, samples)
    start, end = np.asarray(move.points_m)
    d = move.move_s[0]
    s, ds, dds = law(move.law, t / d, move.blend_fraction)
    held = t >= d
    s, ds, dds = np.where(held, 1.0, s), np.where(held, 0.0, ds), np.where(held, 0.0, dds)
    at_end = np.abs(t - d) <= STEP_TOLERANCE * d  # the move's end: the mean of its last a and the hold's 0
    dds[at_end] = law(move.law, np.ones(1), move.blend_fraction)[2] / 2
    step = end - start
    p = start + s[:, None] * step
    v = ds[:, None] * step / d
    acc = dds[:, None] * step / d**2
    normal = np.asarray(trajectory.normal)
    n_dir = cross(step, normal)
    direction = np.tile(n_dir / np.linalg.norm(n_dir), (t.size, 1))
    F, M = payload_force(payload, v, float(np.linalg.norm(step)) / d)
    rpy = trajectory.orientation_rpy_rad
    R = None if rpy is None else rpy_matrix(np.asarray(rpy, dtype=float))
    return TaskPath("move", t, trajectory.period_s, p, v, acc, F, M, direction, trajectory.orientation, R)
