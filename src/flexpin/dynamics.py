"""Rigid dynamics: RNEA with the payload, joint wrenches, each link's rigid motion, free-body check.

``tau = M(q) a + b(q, v) - sum_i J_i^T f_ext,i`` (``pin.rnea``), with the payload ``(F, M)`` acting at the
end frame, transported to the end frame's parent joint: ``f = R^T F``, ``m = R^T (M + (p - o) x F)``.
Free body of the body of joint i (world frame, about its origin ``o_i``):
``f_i + f_ext,i - sum_c X_c f_c = h_i``, with ``h_i`` the rate of momentum minus gravity of the beam
(``mu`` along the segment, ``a(r) = a_O - g + alpha x r + omega x (omega x r)``), its torsional
inertia and the remainder inertia (or the whole Pinocchio body inertia of a link without beam).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.kinematics import JointMotion
from flexpin.robot import ArmModel, LinkBeam
from flexpin.trajectory import TaskPath

__all__ = ["RigidMotion", "rigid_motion", "body_load_world"]

_SHAPES = {
    "q": ("nq",),
    "v": ("nv",),
    "a": ("nv",),
    "tau": ("nv",),
    "wrench_in_joint": ("nj", 6),
    "rotation_joint_to_world": ("nj", 3, 3),
    "position_joint_m": ("nj", 3),
    "omega_world": ("nj", 3),
    "alpha_world": ("nj", 3),
    "velocity_origin_world": ("nj", 3),
    "acceleration_origin_world": ("nj", 3),
    "end_position_m": (3,),
    "payload_force_n": (3,),
    "payload_moment_nm": (3,),
}


@dataclass(frozen=True)
class RigidMotion:
    """Rigid motion and loads at N samples (see docs/internals.md for every field)."""

    time_s: NDArray[np.float64]
    q: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    tau: NDArray[np.float64]
    wrench_in_joint: NDArray[np.float64]
    rotation_joint_to_world: NDArray[np.float64]
    position_joint_m: NDArray[np.float64]
    omega_world: NDArray[np.float64]
    alpha_world: NDArray[np.float64]
    velocity_origin_world: NDArray[np.float64]
    acceleration_origin_world: NDArray[np.float64]
    end_position_m: NDArray[np.float64]
    payload_force_n: NDArray[np.float64]
    payload_moment_nm: NDArray[np.float64]
    equilibrium_residual: float

    def __post_init__(self) -> None:
        n = np.shape(self.time_s)[0]
        dims = {"nq": np.shape(self.q)[1], "nv": np.shape(self.v)[1], "nj": np.shape(self.wrench_in_joint)[1]}
        for name in ("time_s", *_SHAPES):
            arr = np.array(getattr(self, name), dtype=float)
            want = (n,) + tuple(dims[d] if isinstance(d, str) else d for d in _SHAPES.get(name, ()))
            if arr.shape != want:
                raise ValueError(f"RigidMotion.{name}: expected shape {want}, got {arr.shape}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __repr__(self) -> str:
        return (
            f"RigidMotion(samples={self.time_s.size}, joints={self.wrench_in_joint.shape[1] - 1}, "
            f"equilibrium_residual={self.equilibrium_residual:.2g})"
        )


def _rigid_body_wrench(Y: NDArray[np.float64], v: Any, a_minus_g: NDArray[np.float64]) -> NDArray[np.float64]:
    """``Y a + v x* (Y v)`` in the body frame (6,), Pinocchio order."""
    import pinocchio as pin

    h = pin.Force(Y @ v.vector)
    return Y @ a_minus_g + v.cross(h).vector


def body_load_world(
    beam: LinkBeam | None,
    Y_body: NDArray[np.float64],
    R: NDArray[np.float64],
    v: Any,
    a: Any,
    g_world: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Rate of momentum minus gravity of the body of one joint, world frame, about the joint origin (6,).

    Args:
        beam: The link's beam, or ``None`` (then the whole body inertia ``Y_body`` is rigid).
        Y_body: (6, 6) Pinocchio spatial inertia of the body (joint frame).
        R: (3, 3) joint-to-world rotation.
        v: ``pin.Motion`` spatial velocity (joint frame).
        a: ``pin.Motion`` spatial acceleration without gravity (joint frame).
        g_world: Gravity [m/s^2].
    """
    a_g = a.vector.copy()
    a_g[:3] -= R.T @ g_world
    if beam is None:
        h = _rigid_body_wrench(Y_body, v, a_g)
        return np.concatenate([R @ h[:3], R @ h[3:]])
    h = _rigid_body_wrench(np.asarray(beam.remainder_inertia_in_joint), v, a_g)
    F, M = R @ h[:3], R @ h[3:]
    w, al = R @ v.angular, R @ a.angular
    a0 = R @ (a.linear + np.cross(v.angular, v.linear)) - g_world
    Rb = R @ beam.rotation_beam_in_joint
    e = Rb[:, 0]
    L, mu = beam.length_m, beam.mass_per_length_kg_m
    r_m = R @ (np.asarray(beam.start_in_joint_m) + beam.length_m / 2 * beam.rotation_beam_in_joint[:, 0])

    def acc(r: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.cross(al, r) + np.cross(w, np.cross(w, r))

    a_m = a0 + acc(r_m)
    F = F + mu * L * a_m
    M = M + mu * L * np.cross(r_m, a_m) + mu * L**3 / 12 * np.cross(e, acc(e))
    sec = beam.section
    It = Rb @ np.diag([mu / sec.area_m2 * (sec.iy_m4 + sec.iz_m4) * L, 0.0, 0.0]) @ Rb.T
    M = M + It @ al + np.cross(w, It @ w)
    return np.concatenate([F, M])


def rigid_motion(arm: ArmModel, path: TaskPath, joints: JointMotion) -> RigidMotion:
    """Torques, joint wrenches and link motion along the path, with the free-body check.

    Args:
        arm: The arm (gravity in ``arm.model.gravity``).
        path: The task path (payload at the end frame).
        joints: The joint motion from :func:`flexpin.kinematics.solve_ik`.

    Returns:
        The rigid motion; ``equilibrium_residual`` is the largest relative imbalance of any body
        (forces over the largest joint force, moments over the largest joint moment).
    """
    import pinocchio as pin

    model, data = arm.model, arm.model.createData()
    n, nj = path.time_s.size, model.njoints
    fid = arm.end_frame_id
    jend = model.frames[fid].parentJoint
    beams = {b.joint_id: b for b in arm.beams}
    out = {k: np.zeros((n, nj, *s[1:])) for k, s in _SHAPES.items() if s[0] == "nj"}
    out["end_position_m"] = np.zeros((n, 3))
    tau = np.zeros((n, model.nv))
    sums = np.zeros((n, nj, 6))
    g = np.asarray(arm.gravity_m_s2)
    for k in range(n):
        q, v, a = joints.q[k], joints.v[k], joints.a[k]
        pin.framesForwardKinematics(model, data, q)
        Rj, oj = data.oMi[jend].rotation, data.oMi[jend].translation
        F, Mw = path.payload_force_n[k], path.payload_moment_nm[k]
        pe = data.oMf[fid].translation
        fext = [pin.Force.Zero() for _ in range(nj)]
        fext[jend] = pin.Force(Rj.T @ F, Rj.T @ (Mw + np.cross(pe - oj, F)))
        tau[k] = pin.rnea(model, data, q, v, a, fext)
        f = np.array([data.f[i].vector for i in range(nj)])
        pin.forwardKinematics(model, data, q, v, a)
        pin.updateFramePlacements(model, data)
        out["end_position_m"][k] = data.oMf[fid].translation
        for i in range(1, nj):
            R, o = data.oMi[i].rotation, data.oMi[i].translation
            vi, ai = data.v[i], data.a[i]
            out["wrench_in_joint"][k, i] = f[i]
            out["rotation_joint_to_world"][k, i] = R
            out["position_joint_m"][k, i] = o
            out["omega_world"][k, i] = R @ vi.angular
            out["alpha_world"][k, i] = R @ ai.angular
            out["velocity_origin_world"][k, i] = R @ vi.linear
            out["acceleration_origin_world"][k, i] = R @ (ai.linear + np.cross(vi.angular, vi.linear))
            bal = np.concatenate([R @ f[i, :3], R @ f[i, 3:]])
            if i == jend:
                bal += np.concatenate([F, Mw + np.cross(pe - o, F)])
            for c in range(i + 1, nj):
                if model.parents[c] == i:
                    Rc, oc = data.oMi[c].rotation, data.oMi[c].translation
                    fc = Rc @ f[c, :3]
                    bal -= np.concatenate([fc, Rc @ f[c, 3:] + np.cross(oc - o, fc)])
            bal -= body_load_world(beams.get(i), model.inertias[i].matrix(), R, vi, ai, g)
            sums[k, i] = bal
    f_all = out["wrench_in_joint"]
    f_scale = max(np.abs(f_all[..., :3]).max(), np.abs(path.payload_force_n).max(), 1e-300)
    m_scale = max(np.abs(f_all[..., 3:]).max(), np.abs(path.payload_moment_nm).max(), 1e-300)
    residual = float(
        max(
            np.linalg.norm(sums[..., :3], axis=-1).max() / f_scale,
            np.linalg.norm(sums[..., 3:], axis=-1).max() / m_scale,
        )
    )
    return RigidMotion(
        path.time_s,
        joints.q,
        joints.v,
        joints.a,
        tau,
        payload_force_n=path.payload_force_n,
        payload_moment_nm=path.payload_moment_nm,
        equilibrium_residual=residual,
        **out,
    )
