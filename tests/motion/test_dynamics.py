"""Rigid dynamics of the seed arm against the planar 2R Lagrange equations derived here."""

import numpy as np
import pinocchio as pin
import pytest

from flexpin.analysis import analyze_rigid as analyze
from flexpin.study import load_study
from tests.helpers import EXAMPLES

L1, LC1, M1, I1 = 0.3, 0.15, 1.5, 0.01125
L2, LC2, M2, I2 = 0.4, 0.20, 2.0, 0.02667


def closed_form_ik(p, v, a, elbow_sign):
    """Joint q, v, a of the 2R arm from the end-point motion (law of cosines, J^-1, J^-1 (a - Jdot v))."""
    x, y = p[0], p[1]
    c3 = (x * x + y * y - L1 * L1 - L2 * L2) / (2 * L1 * L2)
    q3 = elbow_sign * np.arccos(c3)
    q2 = np.arctan2(y, x) - np.arctan2(L2 * np.sin(q3), L1 + L2 * np.cos(q3))
    t2, t23 = q2, q2 + q3
    J = np.array(
        [
            [-L1 * np.sin(t2) - L2 * np.sin(t23), -L2 * np.sin(t23)],
            [L1 * np.cos(t2) + L2 * np.cos(t23), L2 * np.cos(t23)],
        ]
    )
    qd = np.linalg.solve(J, v[:2])
    w2, w23 = qd[0], qd[0] + qd[1]
    jdot_qd = np.array(
        [
            -L1 * np.cos(t2) * w2**2 - L2 * np.cos(t23) * w23**2,
            -L1 * np.sin(t2) * w2**2 - L2 * np.sin(t23) * w23**2,
        ]
    )
    qdd = np.linalg.solve(J, a[:2] - jdot_qd)
    return np.array([q2, q3]), qd, qdd, J


def lagrange_tau(q, qd, qdd, J, F):
    """tau = M(q) qdd + C(q, qd) qd - J^T F for the planar 2R arm (absolute angle of link 3 = q2 + q3)."""
    c, s = np.cos(q[1]), np.sin(q[1])
    m11 = I1 + I2 + M1 * LC1**2 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c)
    m12 = I2 + M2 * (LC2**2 + L1 * LC2 * c)
    m22 = I2 + M2 * LC2**2
    h = M2 * L1 * LC2 * s
    coriolis = np.array([-h * (2 * qd[0] * qd[1] + qd[1] ** 2), h * qd[0] ** 2])
    return np.array([[m11, m12], [m12, m22]]) @ qdd + coriolis - J.T @ F[:2]


def wrap(x):
    return (x + np.pi) % (2 * np.pi) - np.pi


@pytest.mark.parametrize("case", ["seed_circle", "seed_line"])
def test_seed_against_lagrange(case):
    r = analyze(load_study(EXAMPLES / f"{case}.toml", {"links.mass": "urdf"}))
    sign = np.sign(np.sin(r.q_rad[0, 1]))
    path = r.path
    worst = {"q": 0.0, "v": 0.0, "a": 0.0, "tau": 0.0, "elbow": 0.0}
    for k in range(r.time_s.size):
        q, qd, qdd, J = closed_form_ik(
            path.position_m[k], path.velocity_m_s[k], path.acceleration_m_s2[k], sign
        )
        tau = lagrange_tau(q, qd, qdd, J, path.payload_force_n[k])
        worst["q"] = max(worst["q"], np.abs(wrap(r.q_rad[k] - q)).max() / np.pi)
        worst["v"] = max(worst["v"], np.abs(r.v_rad_s[k] - qd).max() / np.abs(r.v_rad_s).max())
        worst["a"] = max(worst["a"], np.abs(r.a_rad_s2[k] - qdd).max() / np.abs(r.a_rad_s2).max())
        worst["tau"] = max(worst["tau"], np.abs(r.tau_nm[k] - tau).max() / np.abs(r.tau_nm).max())
        # elbow: force of link 2 on link 3 = m3 a_G3 - F (no gravity), world frame
        t2, t3 = q[0], q[0] + q[1]
        w2, w3, al2, al3 = qd[0], qd[0] + qd[1], qdd[0], qdd[0] + qdd[1]
        e = lambda t: np.array([np.cos(t), np.sin(t)])  # noqa: E731
        n = lambda t: np.array([-np.sin(t), np.cos(t)])  # noqa: E731
        a_g3 = L1 * (al2 * n(t2) - w2**2 * e(t2)) + LC2 * (al3 * n(t3) - w3**2 * e(t3))
        f_elbow = M2 * a_g3 - path.payload_force_n[k][:2]
        R = r.rigid.rotation_joint_to_world[k, 2]
        got = (R @ r.joint_wrench["j3"][k, :3])[:2]
        worst["elbow"] = max(worst["elbow"], np.abs(got - f_elbow).max() / 500.0)
    assert max(worst.values()) < 1e-8, worst


def test_rnea_static_equals_generalized_gravity():
    g = 9.81
    r = analyze(
        load_study(
            EXAMPLES / "seed_circle.toml", {"links.mass": "urdf", "robot.gravity_m_s2": [0.0, -g, 0.0]}
        )
    )
    model = r.arm.model
    data = model.createData()
    rng = np.random.default_rng(3)
    for q in rng.uniform(-np.pi, np.pi, size=(10, 2)):
        c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
        G = np.array([(M1 * LC1 + M2 * L1) * g * c1 + M2 * LC2 * g * c12, M2 * LC2 * g * c12])
        tau = pin.rnea(model, data, q, np.zeros(2), np.zeros(2))
        np.testing.assert_allclose(tau, G, rtol=1e-12, atol=1e-12)


def test_payload_lever_arm_matters():
    """A payload moved off the end frame would change tau: check J^T F enters with the tip's lever arm."""
    base = analyze(load_study(EXAMPLES / "seed_circle.toml", {"links.mass": "urdf", "payload.kind": "none"}))
    loaded = analyze(load_study(EXAMPLES / "seed_circle.toml", {"links.mass": "urdf"}))
    k = 5
    q = loaded.q_rad[k]
    J = closed_form_ik(
        loaded.path.position_m[k],
        loaded.path.velocity_m_s[k],
        loaded.path.acceleration_m_s2[k],
        np.sign(np.sin(q[1])),
    )[3]
    np.testing.assert_allclose(
        loaded.tau_nm[k] - base.tau_nm[k], -J.T @ loaded.path.payload_force_n[k][:2], rtol=1e-9, atol=1e-9
    )
