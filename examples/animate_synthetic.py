"""Animate the seed two-link arm on its circle with a made-up ~1 mm bending (no FE analysis needed).

The joint motion is the closed-form 2R inverse kinematics of the seed circle (centre (0.396, 0.059) m,
radius 0.1 m, 600 cpm, 32 samples), elbow down as the seed's initial guess (q3 = theta3 - theta2 < 0):

    c3 = (x^2 + y^2 - l2^2 - l3^2) / (2 l2 l3),  q3 = -acos(c3),
    q2 = atan2(y, x) - atan2(l3 sin q3, l2 + l3 cos q3).

The deflection is invented: each link bends like a tip-loaded cantilever, w(s) = a (3 xi^2 - xi^3) / 2
(xi = s / L), with a_2 = 0.4 mm sin(w t) and a_3 = 0.5 mm cos(w t); link 3 also rides on link 2's tip
displacement and slope. The "stress" is E c w'' (c = half the side of a 500 mm^2 square).

Run ``python examples/animate_synthetic.py OUT.html`` to write the page (without OUT.html: the numbers
only); ``main()`` returns the numbers.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "robots" / "two_link.urdf"
L2_M, L3_M = 0.3, 0.4
CENTER_M, RADIUS_M, SPEED_CPM, SAMPLES = (0.396, 0.059), 0.1, 600.0, 32
YOUNGS_PA, HALF_SIDE_M = 200e9, 0.5 * np.sqrt(500e-6)


def circle_ik(n_samples: int = SAMPLES) -> tuple[np.ndarray, np.ndarray, float]:
    """Return (t [s], q (N, 2) [rad], period [s]) of the seed circle by the closed-form elbow solution."""
    period = 60.0 / SPEED_CPM
    t = np.arange(n_samples) * period / n_samples
    phase = 2.0 * np.pi * t / period
    x = CENTER_M[0] + RADIUS_M * np.cos(phase)
    y = CENTER_M[1] + RADIUS_M * np.sin(phase)
    c3 = (x**2 + y**2 - L2_M**2 - L3_M**2) / (2.0 * L2_M * L3_M)
    q3 = -np.arccos(c3)
    q2 = np.arctan2(y, x) - np.arctan2(L3_M * np.sin(q3), L2_M + L3_M * np.cos(q3))
    return t, np.column_stack([q2, q3]), period


def _cantilever(xi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shape w/a, slope L w'/a and curvature L^2 w''/a of w = a (3 xi^2 - xi^3) / 2."""
    return 0.5 * (3 * xi**2 - xi**3), 0.5 * (6 * xi - 3 * xi**2), 0.5 * (6 - 6 * xi)


def synthetic_data(n_samples: int = SAMPLES, n_nodes: int = 8, title: str = "seed arm, synthetic bending"):
    """Build :class:`flexpin.viz.AnimationData` of the seed arm with the invented deflection."""
    import pinocchio as pin

    from flexpin.viz import AnimationData, LinkDeformation, load_visual_model

    model = pin.buildModelFromUrdf(str(URDF))
    visual = load_visual_model(model, URDF)
    pdata = model.createData()
    tip = model.getFrameId("tip")
    t, q, period = circle_ik(n_samples)
    omega = 2.0 * np.pi / period
    xi = np.linspace(0.0, 1.0, n_nodes)
    xi_mid = 0.5 * (xi[1:] + xi[:-1])
    amp2, amp3 = 0.4e-3 * np.sin(omega * t), 0.5e-3 * np.cos(omega * t)
    nodes2, nodes3 = np.empty((n_samples, n_nodes, 3)), np.empty((n_samples, n_nodes, 3))
    disp2, disp3 = np.zeros_like(nodes2), np.zeros_like(nodes3)
    rigid, flexible = np.empty((n_samples, 3)), np.empty((n_samples, 3))
    z = np.array([0.0, 0.0, 1.0])
    for k in range(n_samples):
        pin.framesForwardKinematics(model, pdata, q[k])
        for nodes, disp, joint, length, amp, base_u, base_slope in (
            (nodes2, disp2, 1, L2_M, amp2[k], np.zeros(3), 0.0),
            (nodes3, disp3, 2, L3_M, amp3[k], None, None),
        ):
            frame = pdata.oMi[joint]
            e_x, e_y = frame.rotation[:, 0], frame.rotation[:, 1]
            nodes[k] = frame.translation + np.outer(xi * length, e_x)
            w, slope, _ = _cantilever(xi)
            if base_u is None:  # link 3 rides on link 2's tip: u2(L2) + theta2 x (s e_x)
                base_u = disp2[k, -1]
                base_slope = amp2[k] * _cantilever(np.array([1.0]))[1][0] / L2_M
            ride = base_u + base_slope * np.cross(z, np.outer(xi * length, e_x))
            disp[k] = ride + np.outer(amp * w, e_y)
        rigid[k] = pdata.oMf[tip].translation
        flexible[k] = rigid[k] + disp3[k, -1]
    stress2 = YOUNGS_PA * HALF_SIDE_M * amp2[:, None] * _cantilever(xi_mid)[2] / L2_M**2
    stress3 = YOUNGS_PA * HALF_SIDE_M * amp3[:, None] * _cantilever(xi_mid)[2] / L3_M**2
    links = (
        LinkDeformation("link2", nodes2, disp2, np.broadcast_to(stress2, (n_samples, n_nodes - 1))),
        LinkDeformation("link3", nodes3, disp3, np.broadcast_to(stress3, (n_samples, n_nodes - 1))),
    )
    return AnimationData(t, q, model, visual, links, rigid, flexible, period_s=period, title=title)


def main(out: str | None = None, scale: float = 100.0, speed: float = 0.05) -> dict[str, float]:
    """Write the page (if ``out``) and return key numbers of the synthetic motion."""
    data = synthetic_data()
    if out is not None:
        from flexpin.viz import write_html

        write_html(data, out, scale=scale, speed=speed)
    deflection = np.linalg.norm(data.flexible_path_m - data.rigid_path_m, axis=1)
    stress = max(float(np.max(np.abs(link.stress_pa))) for link in data.links)
    return {"max_tip_deflection_m": float(deflection.max()), "max_stress_pa": stress}


if __name__ == "__main__":
    print(main(sys.argv[1] if len(sys.argv) > 1 else None))
