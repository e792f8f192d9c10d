"""Use flexpin on a Pinocchio model you built yourself: the UR5 of ``examples/ur5_line.toml``.

The model comes from ``pin.buildModelsFromUrdf`` (with the visual geometry and the ``package_dirs`` of
example-robot-data), is handed to ``flexpin.build_arm(study, model=..., visual_model=...)``, and
the rigid stages run on it: task path, IK (tool held pointing down), RNEA with the 3 kg payload. The
joint wrenches come back as ``pin.Force`` (``flexpin.analysis.joint_wrench_force``), and the torques
are checked against ``pin.rnea`` called on the user's own model.

Run ``python examples/with_pinocchio.py``; ``main()`` returns the numbers it prints.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent


def main() -> dict[str, Any]:
    """Build the arm on a user model, run IK and RNEA, and return key numbers."""
    import pinocchio as pin

    from flexpin.analysis import joint_wrench_force
    from flexpin.motion import rigid_motion, sample_path, solve_ik
    from flexpin.robot import build_arm
    from flexpin.study import load_study

    study = load_study(HERE / "ur5_line.toml", {"links.mass": "urdf"})  # keep the URDF inertias
    dirs = [str(d) for d in study.package_dirs]
    model, _collision, visual = pin.buildModelsFromUrdf(str(study.urdf_path), package_dirs=dirs)
    model.gravity = pin.Motion(np.array(study.gravity_m_s2), np.zeros(3))

    arm = build_arm(study, model=model, visual_model=visual)
    path = sample_path(study.trajectory, study.payload, study.trajectory.samples)
    joints = solve_ik(arm, path, study.ik, study.initial_q_rad)
    rigid = rigid_motion(arm, path, joints)

    data = model.createData()
    fid = model.getFrameId(study.end_frame)
    worst = 0.0
    for k in range(path.time_s.size):
        J = pin.computeFrameJacobian(model, data, joints.q[k], fid, pin.LOCAL_WORLD_ALIGNED)
        w = np.concatenate([path.payload_force_n[k], path.payload_moment_nm[k]])
        tau = pin.rnea(model, data, joints.q[k], joints.v[k], joints.a[k]) - J.T @ w
        worst = max(worst, float(np.abs(tau - rigid.tau[k]).max()))
    table = {name: rigid.wrench_in_joint[:, i + 1] for i, name in enumerate(arm.joint_names)}
    shoulder = joint_wrench_force({"joint_wrench": table}, "shoulder_lift_joint", 0)
    return {
        "beams": [b.name for b in arm.beams],
        "max_tau_nm": float(np.abs(rigid.tau).max()),
        "tau_vs_user_rnea_nm": worst,
        "shoulder_force_n": np.array(shoulder.linear),
        "shoulder_moment_nm": np.array(shoulder.angular),
        "equilibrium_residual": rigid.equilibrium_residual,
        "visual_geometries": int(arm.visual_model.ngeoms),
    }


if __name__ == "__main__":
    for key, value in main().items():
        print(f"{key}: {value}")
