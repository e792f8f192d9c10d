"""Deflection-compensated joint trajectories: joint angles whose *flexible* end point follows the path.

The required path p_req(t) is the study's rigid path (the IK solution's end point of a periodic path,
the end point of a move). Its joint angles q_c(t) solve the fixed point

    e(q_c) = p_FB(q_c) - p_req = p_RB(q_c) + delta(q_c) - p_req = 0,

where the deflection delta depends on q_c through the loads. With F(q) = -J^+(q) e(q) (J the end
frame's Jacobian, world-aligned; 6 rows for ``trajectory.orientation = "fixed"``, whose error adds the
rotation ``log(R_RB(q_c) R_req^T) + end_rotation``) the plain update is q_c <- q_c + F(q_c). Near a
resonance the correction's own loads are amplified and that update diverges, so each iterate is a
quasi-Newton step F(q) ~ F_k - B (q - q_k), B block diagonal over the harmonics of the samples (one
period, or the whole move and hold taken as one: one nv x nv complex block per harmonic, started at the
identity, updated by Broyden's rule from every evaluated step, refused ones included). A step that does
not lower the residual is halved (backtracking); the accepted residuals decrease strictly. When a step
keeps more than half of the residual (the block-diagonal model misses the coupling between harmonics,
e.g. of a payload that switches) and a periodic path is short enough (samples x joints <= 400), the
next steps are Newton steps on the finite-difference Jacobian of F, one analysis per sample and joint. The
correction's rates are exact derivatives of its interpolant (Fourier for a period, a clamped cubic
spline for a move) added to the rigid motion's exact rates.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline

from flexpin.analysis.cache import AnalysisCache
from flexpin.analysis.pipeline import analyze
from flexpin.analysis.result import Result
from flexpin.errors import NotConverged, UsageError
from flexpin.motion.moves import JointTrajectory
from flexpin.robot.joints import q_from_angles
from flexpin.robot.model import ArmModel
from flexpin.study.spec import Study

__all__ = ["Compensation", "SCHEMA", "compensate", "DEFAULT_MAX_ITERATIONS", "RELATIVE_TOLERANCE"]

SCHEMA = "flexpin.compensate/1"
#: Default iteration limit.
DEFAULT_MAX_ITERATIONS = 8
#: Default tolerance: this share of the uncompensated error (position; rotation alike).
RELATIVE_TOLERANCE = 0.01
#: Absolute floors of the default tolerances [m], [rad].
FLOOR_M, FLOOR_RAD = 1e-7, 1e-7
#: Payload kinds whose force follows the end point's direction of motion.
VELOCITY_PAYLOADS = ("tangential", "seed_line")
#: Where the required end point's speed is below this share of its largest, it is at rest.
REST_SHARE = 1e-9
#: The motion's harmonics that the error message compares with the arm's first three modes.
HINT_HARMONICS = 8
#: Broyden updates the harmonics whose share of the step is above this (the others keep their block).
UPDATE_SHARE = 1e-3
#: Halvings of a step that does not lower the residual before the iteration is given up.
BACKTRACKS = 3
#: An accepted step that keeps more than this share of the residual has stalled: the next iterate of a
#: periodic path is a Newton step on the finite-difference Jacobian of F, when it costs at most
#: NEWTON_ANALYSES analyses (a move keeps the harmonic model: its Jacobian couples the hold to the move).
STALL_SHARE = 0.5
NEWTON_ANALYSES = 400
#: The joint perturbation of the finite differences [rad] (the map is nearly affine in q_c).
NEWTON_STEP_RAD = 1e-5

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Compensation:
    """A compensated joint trajectory and how it was found (SI units).

    Attributes:
        joint_names: The moving joints, root to tip (the CSV's columns).
        time_s: (N,) the output instants [s] (one period, or the move and its hold).
        q_rad: (N, nv) compensated angles; ``v_rad_s``, ``a_rad_s2`` their rates.
        periodic: One period of a cycle (else a move from rest).
        required_path_m: (N, 3) the required end-point path (the uncompensated rigid path) [m].
        error_before_m: max |FB - required| without compensation (3-D) [m].
        error_after_m: The same with it [m].
        residual_history_m: The accepted iterates' residuals, from the uncompensated one [m].
        rotation_history_rad: The same for the end frame's rotation (orientation held; else empty).
        tolerance_m, tolerance_rad: The stop tolerances.
        analyses: The analyses run (backtracked steps included).
        correction_rad: Per joint, max |q_c - q| [rad].
        result: The compensated trajectory's analysis.
    """

    joint_names: tuple[str, ...]
    time_s: FloatArray
    q_rad: FloatArray
    v_rad_s: FloatArray
    a_rad_s2: FloatArray
    periodic: bool
    required_path_m: FloatArray
    error_before_m: float
    error_after_m: float
    residual_history_m: tuple[float, ...]
    rotation_history_rad: tuple[float, ...]
    tolerance_m: float
    tolerance_rad: float | None
    analyses: int
    correction_rad: dict[str, float]
    result: Result = field(repr=False, compare=False)

    @property
    def iterations(self) -> int:
        """The accepted iterations (the history's length minus the uncompensated start)."""
        return len(self.residual_history_m) - 1

    def trajectory(self) -> JointTrajectory:
        """The compensated motion, for ``flexpin.analyze(study, motion=...)``."""
        return _motion(self.time_s, self.q_rad, self.v_rad_s, self.a_rad_s2, self.periodic)

    def csv_text(self) -> str:
        """The ``joint_file`` CSV: ``t_s``, one column per joint, then ``<joint>_v`` and ``<joint>_a``."""
        names = self.joint_names
        header = ["t_s", *names, *(f"{n}_v" for n in names), *(f"{n}_a" for n in names)]
        out = io.StringIO()
        out.write(",".join(header) + "\n")
        rows = np.column_stack([self.time_s, self.q_rad, self.v_rad_s, self.a_rad_s2])
        for row in rows:
            out.write(",".join(repr(float(x)) for x in row) + "\n")
        return out.getvalue()

    def to_json_dict(self) -> dict[str, Any]:
        """The summary file's object (schema ``flexpin.compensate/1``)."""
        out: dict[str, Any] = {
            "schema": SCHEMA,
            "motion": "periodic" if self.periodic else "move",
            "joint_names": list(self.joint_names),
            "samples": int(self.time_s.size),
            "error_before_m": self.error_before_m,
            "error_after_m": self.error_after_m,
            "tolerance_m": self.tolerance_m,
            "iterations": self.iterations,
            "analyses": self.analyses,
            "residual_history_m": list(self.residual_history_m),
            "joint_correction_rad": dict(self.correction_rad),
        }
        if self.tolerance_rad is not None:
            out["tolerance_rad"] = self.tolerance_rad
            out["rotation_history_rad"] = list(self.rotation_history_rad)
        return out

    def summary_lines(self) -> list[str]:
        """The human summary: the error before and after, the iterations, the correction."""
        hist = ", ".join(f"{r * 1e3:.4g}" for r in self.residual_history_m)
        lines = [
            f"flexpin compensate: {'one period' if self.periodic else 'a move'} of {self.time_s.size} "
            "samples",
            f"  error max |FB - required|: {self.error_before_m * 1e3:.4g} mm -> "
            f"{self.error_after_m * 1e3:.4g} mm ({100 * self.error_after_m / self.error_before_m:.3g} %)"
            if self.error_before_m > 0
            else "  error max |FB - required|: 0 (nothing to compensate)",
            f"  iterations: {self.iterations} ({self.analyses} analyses), residual [mm]: {hist}",
        ]
        if self.tolerance_rad is not None:
            rot = ", ".join(f"{r * 1e3:.4g}" for r in self.rotation_history_rad)
            lines.append(f"  end rotation error [mrad]: {rot}")
        corr = ", ".join(f"{n} {x * 1e3:.4g}" for n, x in self.correction_rad.items())
        lines.append(f"  joint correction max |q_c - q| [mrad]: {corr}")
        return lines


def _motion(t: FloatArray, q: FloatArray, v: FloatArray, a: FloatArray, periodic: bool) -> JointTrajectory:
    if periodic:
        return JointTrajectory(t, q, v, a, periodic=True)
    return JointTrajectory(t, q, v, a, hold_s=0.0, output_step_s=float(t[1] - t[0]))


class _Rates:
    """Rates and accelerations of a joint correction by the interpolant of its kind."""

    def __init__(self, t: FloatArray, periodic: bool) -> None:
        self.t, self.periodic, n = t, periodic, t.size
        w = 2 * np.pi * np.fft.rfftfreq(n, d=float(t[1] - t[0]))
        self.d1, self.d2 = 1j * w, -(w**2)
        if n % 2 == 0:  # the Nyquist term has no consistent derivative: drop it
            self.d1[-1] = self.d2[-1] = 0.0

    def __call__(self, dq: FloatArray) -> tuple[FloatArray, FloatArray]:
        if self.periodic:
            X = np.fft.rfft(dq, axis=0)
            n = dq.shape[0]
            return (
                np.fft.irfft(X * self.d1[:, None], n=n, axis=0),
                np.fft.irfft(X * self.d2[:, None], n=n, axis=0),
            )
        spline = CubicSpline(self.t, dq, axis=0, bc_type="clamped")
        return np.asarray(spline(self.t, 1)), np.asarray(spline(self.t, 2))


class _Problem:
    """The error of a joint trajectory and its joint-space step, for one study."""

    def __init__(self, study: Study, base: Result, cache: AnalysisCache) -> None:
        self.study, self.cache = study, cache
        self.arm: ArmModel = base.arm  # type: ignore[assignment]  # a flexible result has its arm
        self.model = self.arm.model
        self.data = self.model.createData()
        self.fid = self.arm.end_frame_id
        self.t = np.array(base.time_s)
        self.q0, self.v0, self.a0 = np.array(base.q_rad), np.array(base.v_rad_s), np.array(base.a_rad_s2)
        self.periodic = base.motion != "move"
        self.p_req = np.array(base.rigid_path_m)
        self.fixed = study.trajectory.orientation == "fixed"
        self.R_req = [self._placement(q).rotation.copy() for q in self.q0] if self.fixed else []
        self.rates = _Rates(self.t, self.periodic)
        self.analyses = 0
        speed = np.linalg.norm(np.asarray(base.path.velocity_m_s)[:: base.stride], axis=1)  # type: ignore[union-attr]
        at_rest = speed <= REST_SHARE * max(float(speed.max()), 1e-300)
        # a payload force that switches with the direction of motion switches at rest: keep it at rest
        self.at_rest = (
            np.flatnonzero(at_rest) if study.payload.kind in VELOCITY_PAYLOADS else np.array([], int)
        )

    def _placement(self, angles: FloatArray) -> Any:
        q = q_from_angles(self.model, angles) if self.model.nq != self.model.nv else angles
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.fid]

    def motion(self, qc: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Rates and accelerations of q_c: the rigid ones plus the correction's (at rest where p_req is)."""
        dv, da = self.rates(qc - self.q0)
        for k in self.at_rest:  # the end point stays at rest there: a payload law switching at rest holds
            J = self._jacobian(qc[k])[: 6 if self.fixed else 3]
            dv[k] -= np.linalg.pinv(J) @ (J @ dv[k])
        return self.v0 + dv, self.a0 + da

    def _jacobian(self, angles: FloatArray) -> FloatArray:
        q = q_from_angles(self.model, angles) if self.model.nq != self.model.nv else angles
        return np.asarray(
            pin.computeFrameJacobian(self.model, self.data, q, self.fid, pin.LOCAL_WORLD_ALIGNED)
        )

    def error(self, result: Result, qc: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        """(N, 3) position error [m] and, orientation held, (N, 3) rotation error [rad]."""
        e = np.asarray(result.flexible_path_m) - self.p_req
        if not self.fixed:
            return e, None
        theta = np.asarray(result.end_rotation_rad)
        rot = np.array(
            [pin.log3(self._placement(q).rotation @ R.T) for q, R in zip(qc, self.R_req, strict=True)]
        )
        return e, rot + theta

    def evaluate(self, qc: FloatArray) -> tuple[Result, FloatArray, FloatArray | None]:
        v, a = self.motion(qc)
        self.analyses += 1
        result = analyze(self.study, cache=self.cache, motion=_motion(self.t, qc, v, a, self.periodic))
        e, rot = self.error(result, qc)
        return result, e, rot

    def step(self, qc: FloatArray, e: FloatArray, rot: FloatArray | None) -> FloatArray:
        """F = -J^+ e at every sample (6-D with the rotation when the orientation is held)."""
        out = np.zeros_like(qc)
        for k, angles in enumerate(qc):
            J = self._jacobian(angles)
            err = e[k] if rot is None else np.concatenate([e[k], rot[k]])
            out[k] = -np.linalg.lstsq(J[: err.size], err, rcond=1e-10)[0]
        return out


def _newton_matrix(problem: _Problem, qc: FloatArray, F: FloatArray) -> FloatArray:
    """The finite-difference Jacobian dF/dq_c (N nv x N nv), one analysis per sample and joint."""
    n, nv = qc.shape
    D = np.empty((n * nv, n * nv))
    for col in range(n * nv):
        dq = np.zeros(n * nv)
        dq[col] = NEWTON_STEP_RAD
        q = qc + dq.reshape(n, nv)
        _, e, rot = problem.evaluate(q)
        D[:, col] = (problem.step(q, e, rot) - F).ravel() / NEWTON_STEP_RAD
    return D


class _HarmonicBroyden:
    """The quasi-Newton model F(q) ~ F_k - B (q - q_k), B block diagonal over the samples' harmonics."""

    def __init__(self, n: int, nv: int) -> None:
        self.n = n
        self.B = np.tile(np.eye(nv, dtype=complex), (n // 2 + 1, 1, 1))

    def solve(self, F: FloatArray) -> FloatArray:
        """The step s with B s = F."""
        X = np.fft.rfft(F, axis=0)
        D = np.linalg.solve(self.B, X[:, :, None])[:, :, 0]
        if self.n % 2 == 0:
            D[-1] = 0.0
        return np.fft.irfft(D, n=self.n, axis=0)

    def update(self, s: FloatArray, y: FloatArray) -> None:
        """Broyden's rule per harmonic from the step s and the change y = F_old - F_new."""
        S, Y = np.fft.rfft(s, axis=0), np.fft.rfft(y, axis=0)
        size = np.linalg.norm(S, axis=1)
        for h in np.flatnonzero(size > UPDATE_SHARE * size.max(initial=0.0)):
            self.B[h] += np.outer(Y[h] - self.B[h] @ S[h], S[h].conj()) / float(np.vdot(S[h], S[h]).real)


def _peak(x: FloatArray | None) -> float:
    return 0.0 if x is None else float(np.linalg.norm(x, axis=1).max())


def _resonance_hint(base: Result) -> str:
    """Which harmonic of the motion lies nearest an arm mode (a periodic path), for the error message."""
    freqs = base.arm_frequencies_hz
    if base.motion == "move" or freqs is None or base.path is None or not len(freqs):
        return "the correction's loads excite the arm (a stiffer arm or a slower move helps)"
    f0 = 1.0 / base.path.period_s
    near = [
        (abs(k * f0 - f) / f, k, m + 1, float(f))
        for m, f in enumerate(freqs[:3])
        for k in range(1, HINT_HARMONICS + 1)
    ]
    best = min(near)
    gap, k, mode, f = best
    return (
        f"likely near a resonance: harmonic {k} of the motion ({k * f0:.4g} Hz) lies within "
        f"{100 * gap:.2g} % of arm mode {mode} ({f:.4g} Hz); "
        "slow the motion, stiffen the arm or raise analysis.damping_ratio"
    )


def compensate(
    study: Study,
    *,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    tolerance_m: float | None = None,
    cache: AnalysisCache | None = None,
) -> Compensation:
    """The joint trajectory whose flexible end point follows the study's rigid path.

    Args:
        study: A periodic path (circle, line, waypoints, File 1, a periodic joint file) or a move
            (kinds ``joint``, ``move``, ``joint_file``).
        max_iterations: Accepted iterations at most (>= 1).
        tolerance_m: Stop when max |FB - required| is below it [m]; default 1 % of the uncompensated
            error (at least 1e-7 m). An orientation-held path also needs its rotation error below 1 % of
            the uncompensated one.
        cache: Reused across the analyses (a new one by default).

    Returns:
        The :class:`Compensation`.

    Raises:
        UsageError: A bad ``max_iterations`` or ``tolerance_m``.
        NotConverged: The residual grows even with the step halved, or the iterations run out.
    """
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or max_iterations < 1:
        raise UsageError(f"compensate: max_iterations must be an integer >= 1, got {max_iterations!r}")
    if tolerance_m is not None and (
        isinstance(tolerance_m, bool)
        or not isinstance(tolerance_m, int | float)
        or not np.isfinite(tolerance_m)
        or tolerance_m <= 0
    ):
        raise UsageError(f"compensate: tolerance_m must be a number > 0, got {tolerance_m!r}")
    cache = AnalysisCache() if cache is None else cache
    base = analyze(study, cache=cache)
    if base.flexible_path_m is None or base.arm is None:
        raise UsageError("compensate: the study has no flexible links to compensate")
    problem = _Problem(study, base, cache)
    e, rot = problem.error(base, problem.q0)
    rp, rr = _peak(e), _peak(rot)
    tol_p = float(tolerance_m) if tolerance_m is not None else max(RELATIVE_TOLERANCE * rp, FLOOR_M)
    tol_r = None if rot is None else max(RELATIVE_TOLERANCE * rr, FLOOR_RAD)

    def score(p: float, r: float) -> float:
        return max(p / tol_p, 0.0 if tol_r is None else r / tol_r)

    qc, result = problem.q0.copy(), base
    history, rotations = [rp], ([rr] if rot is not None else [])
    current = score(rp, rr)
    model = _HarmonicBroyden(len(qc), qc.shape[1])
    F = problem.step(qc, e, rot)
    newton: FloatArray | None = None  # the finite-difference Jacobian, once Broyden stalls
    stalled = False
    while current >= 1.0:
        if len(history) > max_iterations:
            raise NotConverged(
                f"compensate: not converged in {max_iterations} iterations: residual "
                f"{history[-1] * 1e3:.4g} mm, tolerance {tol_p * 1e3:.4g} mm (raise --max-iterations or "
                "--tolerance-m)"
            )
        if stalled and newton is None and problem.periodic and qc.size <= NEWTON_ANALYSES:
            newton = _newton_matrix(problem, qc, F)
        if newton is not None:
            step = np.linalg.lstsq(newton, -F.ravel(), rcond=1e-12)[0].reshape(qc.shape)
        else:
            step = model.solve(F)
        lam, tried = 1.0, []
        while True:
            q_new = qc + lam * step
            r_new, e_new, rot_new = problem.evaluate(q_new)
            F_new = problem.step(q_new, e_new, rot_new)
            model.update(q_new - qc, F - F_new)  # a refused step still teaches the model
            p_new, a_new = _peak(e_new), _peak(rot_new)
            tried.append(p_new)
            if score(p_new, a_new) < current:
                break
            if len(tried) > BACKTRACKS:
                grown = ", ".join(f"{x * 1e3:.3g}" for x in tried)
                raise NotConverged(
                    f"compensate: the residual grows at iteration {len(history)} "
                    f"({history[-1] * 1e3:.4g} mm; the tries, the step halved {BACKTRACKS} times: "
                    f"{grown} mm): {_resonance_hint(base)}"
                )
            lam *= 0.5
        qc, result, e, rot, F = q_new, r_new, e_new, rot_new, F_new
        stalled = score(p_new, a_new) > STALL_SHARE * current
        current = score(p_new, a_new)
        history.append(p_new)
        if rot is not None:
            rotations.append(a_new)
    v, a = problem.motion(qc)
    names = base.joint_names
    corr = np.abs(qc - problem.q0).max(axis=0)
    return Compensation(
        joint_names=names,
        time_s=problem.t,
        q_rad=qc,
        v_rad_s=v,
        a_rad_s2=a,
        periodic=problem.periodic,
        required_path_m=problem.p_req,
        error_before_m=history[0],
        error_after_m=history[-1],
        residual_history_m=tuple(history),
        rotation_history_rad=tuple(rotations),
        tolerance_m=tol_p,
        tolerance_rad=tol_r,
        analyses=problem.analyses,
        correction_rad={n: float(x) for n, x in zip(names, corr, strict=True)},
        result=result,
    )
