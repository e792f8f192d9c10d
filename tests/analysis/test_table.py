"""The seed program's table (M2L.OUT) against a closed-form two-link computation and RNEA's data.f."""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from flexpin.analysis.pipeline import analyze
from flexpin.analysis.table import table_csv
from flexpin.errors import UsageError
from flexpin.study import load_study


@pytest.fixture(scope="module")
def seed():
    return analyze(load_study(None))


def _unit(theta):
    return np.stack([np.cos(theta), np.sin(theta)], axis=1), np.stack([-np.sin(theta), np.cos(theta)], axis=1)


def _cross(a, b):
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


def test_table_against_closed_form_two_link(seed):
    t = seed.table()
    model = seed.arm.model
    (m2, m3), (lg2, lg3) = (
        [model.inertias[j].mass for j in (1, 2)],
        [model.inertias[j].lever[0] for j in (1, 2)],
    )
    i2, i3 = [model.inertias[j].inertia[2, 2] for j in (1, 2)]  # about the centre of mass
    l2 = float(np.linalg.norm(model.jointPlacements[2].translation))
    q, v, a = seed.q_rad, seed.v_rad_s, seed.a_rad_s2
    th2, th3 = q[:, 0], q[:, 0] + q[:, 1]
    w2, w3, al2, al3 = v[:, 0], v[:, 0] + v[:, 1], a[:, 0], a[:, 0] + a[:, 1]
    np.testing.assert_allclose(t["link2 theta [rad]"], np.mod(th2, 2 * np.pi), atol=1e-12)
    np.testing.assert_allclose(t["link3 theta [rad]"], np.mod(th3, 2 * np.pi), atol=1e-12)
    np.testing.assert_allclose(t["link3 omega [rad/s]"], w3, rtol=1e-12)
    np.testing.assert_allclose(t["link3 alpha [rad/s^2]"], al3, rtol=1e-12)
    (e2, n2), (e3, n3) = _unit(th2), _unit(th3)
    a_g2 = lg2 * (al2[:, None] * n2 - (w2**2)[:, None] * e2)
    a_a = l2 * (al2[:, None] * n2 - (w2**2)[:, None] * e2)
    a_g3 = a_a + lg3 * (al3[:, None] * n3 - (w3**2)[:, None] * e3)
    for name, acc in (("link2", a_g2), ("link3", a_g3)):
        np.testing.assert_allclose(t[f"{name} aG_x [m/s^2]"], acc[:, 0], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(t[f"{name} aG_y [m/s^2]"], acc[:, 1], rtol=1e-9, atol=1e-9)
    payload = seed.path.payload_force_n[:: seed.stride, :2]
    f23 = m3 * a_g3 - payload  # gravity is zero in the seed study
    f12 = m2 * a_g2 + f23
    r_a, r_g2 = l2 * e2, lg2 * e2
    r_g3, r_b = r_a + lg3 * e3, seed.rigid_path_m[:, :2]
    t3 = i3 * al3 + _cross(r_g3 - r_a, m3 * a_g3) - _cross(r_b - r_a, payload)
    t2 = i2 * al2 + _cross(r_g2, m2 * a_g2) + _cross(r_a, f23) + t3
    scale = np.abs(f12).max()
    np.testing.assert_allclose(t["j3 F_x [N]"], f23[:, 0], atol=1e-9 * scale)
    np.testing.assert_allclose(t["j3 F_y [N]"], f23[:, 1], atol=1e-9 * scale)
    np.testing.assert_allclose(t["j2 F_x [N]"], f12[:, 0], atol=1e-9 * scale)
    np.testing.assert_allclose(t["j2 F_y [N]"], f12[:, 1], atol=1e-9 * scale)
    np.testing.assert_allclose(t["j3 F_long [N]"], np.sum(f23 * e3, axis=1), atol=1e-9 * scale)
    np.testing.assert_allclose(t["j3 F_vert [N]"], np.sum(f23 * n3, axis=1), atol=1e-9 * scale)
    np.testing.assert_allclose(t["j2 F_long [N]"], np.sum(f12 * e2, axis=1), atol=1e-9 * scale)
    np.testing.assert_allclose(t["j3 torque [N m]"], t3, atol=1e-9 * np.abs(t2).max())
    np.testing.assert_allclose(t["j2 torque [N m]"], t2, atol=1e-9 * np.abs(t2).max())


def test_table_forces_are_rnea_data_f_in_world_axes(seed):
    t = seed.table()
    model = seed.arm.model
    data = model.createData()
    for k in (0, 7, 19):
        pin.forwardKinematics(model, data, seed.q_rad[k])
        for j, name in ((1, "j2"), (2, "j3")):
            f_world = data.oMi[j].rotation @ seed.joint_wrench[name][k, :3]
            np.testing.assert_allclose(
                [t[f"{name} F_x [N]"][k], t[f"{name} F_y [N]"][k]], f_world[:2], rtol=1e-12
            )
            assert abs(f_world[2]) < 1e-9
        np.testing.assert_allclose(
            [t["j2 torque [N m]"][k], t["j3 torque [N m]"][k]], seed.tau_nm[k], rtol=1e-12
        )


def test_table_csv_header_units_and_rows(seed):
    text = table_csv(seed.table())
    lines = text.splitlines()
    header = lines[0].split(",")
    assert header[0] == "time [s]" and len(lines) == 1 + seed.time_s.size
    assert all("[" in h and h.endswith("]") for h in header)
    assert {"link2 theta [rad]", "j3 F_long [N]", "j3 F_vert [N]", "link3 aG_y [m/s^2]"} <= set(header)
    assert float(lines[1].split(",")[header.index("link3 theta [rad]")]) == pytest.approx(5.75, abs=0.01)


def test_table_needs_a_planar_arm(seed):
    with pytest.raises(UsageError, match="planar arm"):
        replace(seed, arm=replace(seed.arm, plane_normal=None)).table()
