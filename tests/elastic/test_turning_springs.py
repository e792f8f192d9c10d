"""Joint springs on turning axes and arms of rigid links on springs, against hand results."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import flexpin
from flexpin import fem
from flexpin.elastic import equilibrium
from flexpin.elastic.response import world_fields
from flexpin.errors import RobotError
from flexpin.study.registry import share_dir
from tests.helpers import EXAMPLES

H, L2, L3 = 0.3, 0.4, 0.3  # column (j1 to j2), upper arm (j2 to j3), forearm (j3 to the tip) [m]
K2 = 2e3  # the spring on j2 [N m/rad]


def _inertial(mass_kg: float, com: str) -> str:
    return (
        f'<inertial><origin xyz="{com}"/><mass value="{mass_kg}"/>'
        '<inertia ixx="2e-3" ixy="0" ixz="0" iyy="3e-3" iyz="0" izz="4e-3"/></inertial>'
    )


def _revolute(name: str, parent: str, child: str, xyz: str, axis: str) -> str:
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/><axis xyz="{axis}"/>'
        '<limit lower="-6" upper="6" effort="1e6" velocity="1e3"/></joint>'
    )


def spatial_urdf() -> str:
    """A vertical base joint j1, then two horizontal joints j2, j3 (their axes turn with j1)."""
    return f"""<?xml version="1.0"?>
<robot name="turning">
  <link name="base"/>
  {_revolute("j1", "base", "link1", "0 0 0", "0 0 1")}
  <link name="link1">{_inertial(2.0, f"0 0 {H / 2}")}</link>
  {_revolute("j2", "link1", "link2", f"0 0 {H}", "0 1 0")}
  <link name="link2">{_inertial(1.5, f"{L2 / 2} 0.01 0")}</link>
  {_revolute("j3", "link2", "link3", f"{L2} 0 0", "0 1 0")}
  <link name="link3">{_inertial(0.8, f"{L3 / 2} 0 0.02")}</link>
  <joint name="tip_joint" type="fixed"><parent link="link3"/><child link="tip"/>
    <origin xyz="{L3} 0 0"/></joint>
  <link name="tip"/>
</robot>
"""


def spatial_study(tmp_path: Path, flexible: str, springs: dict[str, float], samples: int = 12) -> Path:
    """The arm of :func:`spatial_urdf` drawing a tilted circle that turns j1 by about +-0.4 rad."""
    (tmp_path / "turning.urdf").write_text(spatial_urdf())
    table = ", ".join(f"{k} = {v}" for k, v in springs.items())
    path = tmp_path / "turning.toml"
    path.write_text(
        f"""
[robot]
urdf = "turning.urdf"
end_frame = "tip"
initial_q_rad = [0.0, 0.3, 0.6]
[material]
youngs_modulus_pa = 70e9
density_kg_m3 = 2700.0
[section]
shape = "tube"
outer_diameter_m = 0.06
wall_m = 0.004
[links]
flexible = {flexible}
elements = 4
[joints]
stiffness_nm_rad = {{ {table} }}
[trajectory]
kind = "circle"
center_m = [0.4, 0.0, 0.1]
radius_m = 0.15
normal = [0.3, 0.0, 1.0]
start_direction = [0.0, 1.0, 0.0]
speed_cpm = 40.0
samples = {samples}
[payload]
kind = "none"
[analysis]
method = "quasistatic"
"""
    )
    return path


def _static(result: flexpin.Result) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quasi-static nodal translations and rotations (world axes), and the free-dof solution."""
    st = result.structure
    u = fem.quasistatic_series(st.K, st.F).u
    trans, rot = world_fields(st, u)
    return trans, rot, u


def _axis_world(result: flexpin.Result, joint: str) -> tuple[int, np.ndarray]:
    model = result.arm.model
    j = model.getJointId(joint)
    return j, result.rigid.rotation_joint_to_world[:, j] @ np.array([0.0, 1.0, 0.0])


def test_spring_on_a_turning_axis_takes_the_joint_torque(tmp_path):
    # a flexible column on j1, the spring on j2 whose axis j1 turns, rigid links past it
    result = flexpin.analyze(flexpin.load_study(spatial_study(tmp_path, '["link1"]', {"j2": K2})))
    j, axis = _axis_world(result, "j2")
    assert np.ptp(result.q_rad[:, 0]) > 0.5  # j1 turns the spring's axis
    st = result.structure
    (spring,) = st.frame.springs
    trans, rot, _ = _static(result)
    rel = rot[:, spring.node_b] - rot[:, spring.node_a]
    phi = np.einsum("ni,ni->n", rel, axis)
    tau = result.rigid.tau[:, result.arm.model.joints[j].idx_v]
    # the load the motor balances in the rigid motion turns the spring instead: k phi = -tau
    np.testing.assert_allclose(phi, -tau / K2, rtol=1e-6, atol=0)
    # the relative rotation is about the joint axis only, the translations are shared
    np.testing.assert_allclose(rel - phi[:, None] * axis, 0.0, atol=1e-9 * np.abs(phi).max())
    np.testing.assert_allclose(trans[:, spring.node_b], trans[:, spring.node_a], atol=1e-15)
    assert result.equilibrium_residual < 1e-8


def test_rigid_arm_on_a_turning_spring_moves_its_end_by_the_spring_rotation(tmp_path):
    # no flexible link: the column is clamped with the base, link2 and link3 a rigid body on j2's spring
    result = flexpin.analyze(flexpin.load_study(spatial_study(tmp_path, "[]", {"j2": K2})))
    j, axis = _axis_world(result, "j2")
    assert not result.structure.links and result.structure.frame.n_elements == 0
    tau = result.rigid.tau[:, result.arm.model.joints[j].idx_v]
    phi = -tau / K2
    lever = result.rigid.end_position_m - result.rigid.position_joint_m[:, j]
    expected = phi[:, None] * np.cross(axis, lever)
    np.testing.assert_allclose(result.deflection_m, expected, rtol=0, atol=1e-6 * np.abs(expected).max())
    assert np.abs(expected).max() > 1e-5
    assert result.equilibrium_residual < 1e-8
    assert result.max_abs_deflection_m == np.linalg.norm(result.deflection_m, axis=1).max()


def test_rigid_arm_on_two_turning_springs_keeps_equilibrium(tmp_path):
    result = flexpin.analyze(flexpin.load_study(spatial_study(tmp_path, "[]", {"j2": K2, "j3": 800.0})))
    st = result.structure
    assert len(st.frame.springs) == 2 and st.constraint is not None and st.constraint.extra == 2
    moment, tau = equilibrium.spring_moments(st, result.rigid)
    np.testing.assert_allclose(moment, -tau, rtol=1e-9)
    assert result.equilibrium_residual < 1e-8
    assert np.all(np.isfinite(result.arm_frequencies_hz)) and len(result.arm_frequencies_hz) == 2


def test_rigid_arm_on_a_spring_runs_the_dynamic_methods(tmp_path):
    path = spatial_study(tmp_path, "[]", {"j2": K2})
    quasi = flexpin.analyze(flexpin.load_study(path))
    periodic = flexpin.analyze(flexpin.load_study(path, {"analysis.method": "periodic"}))
    assert np.all(np.isfinite(periodic.deflection_m)) and periodic.equilibrium_residual < 1e-8
    # the first mode (15 Hz) lies far above the path's harmonics: a dynamic response near the static one
    assert periodic.max_abs_deflection_m == pytest.approx(quasi.max_abs_deflection_m, rel=0.2)


UR5_SPRINGS = {
    "shoulder_pan_joint": 2e4,
    "shoulder_lift_joint": 2e4,
    "elbow_joint": 1e4,
    "wrist_1_joint": 3e3,
    "wrist_2_joint": 3e3,
    "wrist_3_joint": 3e3,
}


def _ur5(overrides: dict) -> flexpin.Result:
    try:
        share_dir()
    except RobotError:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")
    fast = {"analysis.method": "quasistatic", "trajectory.samples": 8, "links.mass": "urdf"}
    return flexpin.analyze(flexpin.load_study(EXAMPLES / "ur5_line.toml", {**fast, **overrides}))


def test_rigid_ur5_on_six_springs_has_the_joint_space_frequencies():
    # every link rigid, a spring on every joint: the structure is the joint-space model M(q) phi'' + K phi
    result = _ur5({"links.flexible": [], "joints.stiffness_nm_rad": UR5_SPRINGS})
    model = result.arm.model
    M = pin.crba(model, model.createData(), result.rigid.q[0])
    K = np.diag([UR5_SPRINGS[model.names[j]] for j in range(1, model.njoints)])
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    f = result.arm_frequencies_hz
    np.testing.assert_allclose(f, (np.sqrt(w2) / (2 * np.pi))[: len(f)], rtol=1e-6)
    assert result.equilibrium_residual < 1e-8
    # the quasi-static joint deflections phi = -K^-1 tau move the end frame by J(q) phi
    data, frame = model.createData(), result.arm.end_frame_id
    for n, q in enumerate(result.rigid.q):
        J = pin.computeFrameJacobian(model, data, q, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        expected = J[:3] @ np.linalg.solve(K, -result.rigid.tau[n])
        scale = np.abs(expected).max()
        np.testing.assert_allclose(result.deflection_m[n], expected, rtol=0, atol=1e-6 * scale)
    # the axes of the base joint and of the tool's (held vertical) stay fixed; the other four turn
    st = result.structure
    assert st.constraint is not None and st.constraint.extra == 4


def test_ur5_wrist_springs_with_flexible_links_keep_equilibrium():
    result = _ur5({"joints.stiffness_nm_rad": UR5_SPRINGS})
    moment, tau = equilibrium.spring_moments(result.structure, result.rigid)
    np.testing.assert_allclose(moment, -tau, rtol=1e-6, atol=1e-9 * np.abs(tau).max())
    assert result.equilibrium_residual < 1e-8
