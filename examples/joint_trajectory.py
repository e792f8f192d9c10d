"""A joint trajectory made with Pinocchio's own functions, analysed as a move from rest.

Run: python examples/joint_trajectory.py
"""

from pathlib import Path

import numpy as np
import pinocchio as pin

import flexpin

HERE = Path(__file__).resolve().parent


def main() -> None:
    study = flexpin.load_study(HERE / "seed_move.toml")
    arm = flexpin.build_arm(study)
    q0 = np.array([1.0470321, 4.7102931])
    q1 = q0 + np.array([0.8, -0.6])
    move_s = 0.25
    t = np.linspace(0.0, move_s, 251)
    u = t / move_s
    s = 10 * u**3 - 15 * u**4 + 6 * u**5  # quintic: at rest at both ends
    q = np.array([pin.interpolate(arm.model, q0, q1, x) for x in s])
    result = flexpin.analyze(study, arm=arm, motion=flexpin.JointTrajectory(t, q, hold_s=0.25))
    print(f"largest deflection during the move: {result.max_deflection_during_move_m * 1e3:.4g} mm")
    print(f"residual vibration after it:        {result.residual_vibration_m * 1e3:.4g} mm")
    settle = result.settling_time_s
    print(
        "settling time:                      "
        + ("not within the hold" if settle is None else f"{settle * 1e3:.4g} ms")
    )


if __name__ == "__main__":
    main()
