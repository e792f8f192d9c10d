"""Compliant joints anywhere on the chain, against closed forms: springs under rigid and flexible links."""

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

import flexpin
from flexpin import fem
from flexpin.analysis.pipeline import natural_frequencies
from flexpin.elastic.response import world_fields
from flexpin.errors import RobotError

L, E, RHO, AREA = 0.4, 200e9, 7800.0, 500e-6
I_SQ = AREA**2 / 12.0  # square section


def _urdf(tip_mass_kg: float, link_mass_kg: float = 1e-9, hand_mass_kg: float = 1e-9) -> str:
    tip = (
        f'<inertial><mass value="{tip_mass_kg}"/>'
        '<inertia ixx="1e-12" ixy="0" ixz="0" iyy="1e-12" iyz="0" izz="1e-12"/></inertial>'
        if tip_mass_kg
        else ""
    )
    return f"""<?xml version="1.0"?>
<robot name="spring_link">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1e3" upper="1e3" effort="1e6" velocity="1e3"/>
  </joint>
  <link name="arm">
    <inertial><origin xyz="{L / 2} 0 0"/><mass value="{link_mass_kg}"/>
      <inertia ixx="1e-12" ixy="0" ixz="0" iyy="1e-12" iyz="0" izz="1e-12"/></inertial>
  </link>
  <joint name="mass_joint" type="fixed">
    <parent link="arm"/><child link="mass"/><origin xyz="{L} 0 0"/>
  </joint>
  <link name="mass">{tip}</link>
  <joint name="j2" type="revolute">
    <parent link="arm"/><child link="hand"/>
    <origin xyz="{L} 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1e3" upper="1e3" effort="1e6" velocity="1e3"/>
  </joint>
  <link name="hand">
    <inertial><origin xyz="0.05 0 0"/><mass value="{hand_mass_kg}"/>
      <inertia ixx="1e-12" ixy="0" ixz="0" iyy="1e-12" iyz="0" izz="1e-12"/></inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="hand"/><child link="tip"/><origin xyz="0.1 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
"""


def _study(
    tmp_path: Path, flexible: str, k: float, tip_mass_kg: float = 0.0, extra: str = "", hand_kg: float = 1e-9
) -> Path:
    """One link ``arm`` (0.4 m) on joint j1 with stiffness ``k``, a light hand (0.1 m) on a rigid j2."""
    (tmp_path / "arm.urdf").write_text(_urdf(tip_mass_kg, hand_mass_kg=hand_kg))
    study = tmp_path / "study.toml"
    study.write_text(
        f"""
[robot]
urdf = "arm.urdf"
end_frame = "tip"
initial_q_rad = [0.3, -0.6]
[material]
youngs_modulus_pa = {E}
density_kg_m3 = {RHO}
[section]
shape = "square"
area_m2 = {AREA}
[links]
flexible = {flexible}
elements = 24
[joints]
stiffness_nm_rad = {{ j1 = {k} }}
[trajectory]
kind = "circle"
center_m = [0.4, 0.1, 0.0]
radius_m = 0.05
normal = [0.0, 0.0, 1.0]
start_direction = [1.0, 0.0, 0.0]
speed_cpm = 6.0
samples = 16
[payload]
kind = "none"
[analysis]
method = "quasistatic"
{extra}
"""
    )
    return study


def test_rigid_link_with_tip_mass_on_a_root_spring(tmp_path):
    # the arm link is rigid (a rigid body on the base spring); a light, stiff hand is the flexible link
    m, k, hand_area = 2.0, 1e4, 1e-5
    extra = (
        '[links.hand]\nsection = { shape = "custom", area_m2 = 1e-5, iy_m4 = 1e-9, iz_m4 = 1e-9, '
        "j_m4 = 1e-9 }\n"
    )
    path = _study(tmp_path, '["hand"]', k, tip_mass_kg=m)
    path.write_text(path.read_text().replace("elements = 24", "elements = 4") + extra)
    study = flexpin.load_study(path)
    out = natural_frequencies(study)
    result = flexpin.analyze(study)
    # the hand: a uniform rod turning about j1 with the arm (at its angle to the arm at the first sample)
    st = result.structure
    j1 = result.rigid.position_joint_m[0, 1]
    p0, p1 = (st.node_positions_m[0, st.links[0].nodes[i]] - j1 for i in (0, -1))
    d = p1 - p0
    rod = RHO * hand_area * np.linalg.norm(d) * (p0 @ p0 + p0 @ d + d @ d / 3)
    expected = np.sqrt(k / (m * L**2 + rod)) / (2 * np.pi)
    assert out["arm_frequencies_hz"][0] == pytest.approx(expected, rel=1e-5)
    assert np.all(np.isfinite(result.deflection_m))
    assert result.equilibrium_residual < 1e-8


def _spring_hinged_free_lambda(K: float) -> float:
    """First root of the frequency equation of a beam on a root rotational spring (K = k L / EI), free tip."""

    def det(lam: float) -> float:
        s, c, sh, ch = np.sin(lam), np.cos(lam), np.sinh(lam), np.cosh(lam)
        # w = A cos + B sin + C cosh + D sinh (beta x); w(0) = 0, EI w''(0) = k w'(0), w''(L) = w'''(L) = 0
        A = np.array([[1.0, -2.0 * lam / K, 1.0], [-s, c + ch, sh], [-c, sh - s, ch]])
        return float(np.linalg.det(A))

    grid = np.linspace(1e-3, 2.5, 500)
    values = [det(x) for x in grid]
    i = next(i for i in range(len(grid) - 1) if values[i] * values[i + 1] < 0)
    return float(brentq(det, grid[i], grid[i + 1], xtol=1e-14))


@pytest.mark.parametrize("k", [500.0, 5e3, 5e4])
def test_cantilever_on_a_root_spring_matches_its_frequency_equation(tmp_path, k):
    study = flexpin.load_study(_study(tmp_path, '["arm"]', k))
    lam = _spring_hinged_free_lambda(k * L / (E * I_SQ))
    expected = lam**2 / (2 * np.pi * L**2) * np.sqrt(E * I_SQ / (RHO * AREA))
    f1 = natural_frequencies(study)["arm_frequencies_hz"][0]
    assert f1 == pytest.approx(expected, rel=2e-4)


def test_clamped_limit_of_the_frequency_equation():
    assert _spring_hinged_free_lambda(1e9) == pytest.approx(1.8751041, rel=1e-6)


@pytest.mark.parametrize("k", [500.0, 5e4])
def test_static_tip_deflection_adds_beam_and_spring(tmp_path, k):
    st = flexpin.analyze(flexpin.load_study(_study(tmp_path, '["arm"]', k))).structure
    P = 10.0
    nodes = st.links[0].nodes
    along = st.frame.nodes_m[nodes[-1], :2] - st.frame.nodes_m[nodes[0], :2]
    across = np.array([-along[1], along[0]]) / np.linalg.norm(along)  # in the plane, across the beam
    nodal = np.zeros((1, st.frame.nodes_m.shape[0], st.frame.dpn))
    nodal[0, nodes[-1], :2] = P * across
    f = fem.nodal_loads(st.frame, nodal)
    u = np.linalg.solve(st.K[0], f[0])
    trans, _ = world_fields(st, u[None])
    tip = trans[0, nodes[-1]] @ st.world_to_fe.T
    expected = P * L**3 / (3 * E * I_SQ) + P * L**2 / k
    assert tip[:2] @ across == pytest.approx(expected, rel=1e-9)


def test_stiffness_on_a_joint_off_the_chain_is_refused(tmp_path):
    study = flexpin.load_study(_study(tmp_path, '["arm"]', 1e4))
    with pytest.raises(flexpin.FlexpinError, match="j9"):
        flexpin.analyze(flexpin.load_study(study.path, {"joints.stiffness_nm_rad.j9": 1e4}))


def test_no_flexible_link_and_no_spring_is_refused(tmp_path):
    path = _study(tmp_path, "[]", 1e4, tip_mass_kg=1.0)
    with pytest.raises(RobotError, match="no flexible link and no compliant joint"):
        flexpin.analyze(flexpin.load_study(path, {"joints.stiffness_nm_rad": {}}))


def test_rigid_link_with_tip_mass_on_a_root_spring_without_flexible_link(tmp_path):
    # an arm of rigid links on springs: the link and its tip mass turn on the base spring alone
    m, k = 2.0, 1e4
    result = flexpin.analyze(flexpin.load_study(_study(tmp_path, "[]", k, tip_mass_kg=m)))
    st = result.structure
    assert not st.links and st.frame.n_elements == 0 and st.K.shape[1:] == (1, 1)
    # the other masses are 1e-9 kg, the inertias 1e-12 kg m^2
    assert result.arm_frequencies_hz[0] == pytest.approx(np.sqrt(k / (m * L**2)) / (2 * np.pi), rel=1e-6)
    # quasi-static: the spring turns by phi = -tau / k and the end frame with it, about z
    phi = -result.rigid.tau[:, 0] / k
    lever = result.rigid.end_position_m - result.rigid.position_joint_m[:, 1]
    expected = phi[:, None] * np.cross([0.0, 0.0, 1.0], lever)
    np.testing.assert_allclose(result.deflection_m, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    assert result.equilibrium_residual < 1e-8


def test_two_rigid_links_on_two_springs_match_the_two_dof_eigenproblem(tmp_path):
    # the arm (tip mass m1 at L) on j1, the hand (m2 at c from j2) on j2; point masses, q2 at sample 0
    m1, m2, c, k1, k2 = 2.0, 0.7, 0.05, 1e4, 300.0
    path = _study(tmp_path, "[]", k1, tip_mass_kg=m1, hand_kg=m2)
    result = flexpin.analyze(flexpin.load_study(path, {"joints.stiffness_nm_rad.j2": k2}))
    q2 = result.q_rad[0, 1]
    lc = L * c * np.cos(q2)
    M = np.array([[m1 * L**2 + m2 * (L**2 + c**2 + 2 * lc), m2 * (c**2 + lc)], [m2 * (c**2 + lc), m2 * c**2]])
    K = np.diag([k1, k2])
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    np.testing.assert_allclose(result.arm_frequencies_hz[:2], np.sqrt(w2) / (2 * np.pi), rtol=1e-6)
    assert result.structure.K.shape[1:] == (2, 2)
    assert result.equilibrium_residual < 1e-8


@pytest.mark.parametrize(
    "flexible, springs",
    [
        (["l1", "l3"], ["q1", "q2", "q3"]),  # l2 rigid between springs: a rigid body on q2, q3 after it
        (["l1"], ["q2", "q3"]),  # rigid links past the last flexible one, on springs
        (["l2"], ["q1", "q3"]),  # a rigid link on the base spring before the first flexible one
    ],
)
def test_rigid_links_on_springs_keep_equilibrium_and_tend_to_the_rigid_joints(tmp_path, flexible, springs):
    from tests.helpers import three_link_study

    path = three_link_study(tmp_path, mass="section")
    over = {"links.flexible": flexible, "trajectory.samples": 12, "analysis.method": "quasistatic"}
    rigid = flexpin.analyze(flexpin.load_study(path, over))
    soft = flexpin.analyze(
        flexpin.load_study(path, {**over, "joints.stiffness_nm_rad": dict.fromkeys(springs, 2e3)})
    )
    stiff = flexpin.analyze(
        flexpin.load_study(path, {**over, "joints.stiffness_nm_rad": dict.fromkeys(springs, 1e9)})
    )
    for r in (rigid, soft, stiff):
        assert r.equilibrium_residual < 1e-9
    assert len(soft.structure.frame.springs) == len(springs)
    f_rigid, f_soft, f_stiff = (r.arm_frequencies_hz[0] for r in (rigid, soft, stiff))
    assert f_soft < 0.9 * f_rigid
    assert f_stiff == pytest.approx(f_rigid, rel=1e-3)
    d_rigid, d_soft = (np.abs(r.deflection_m).max() for r in (rigid, soft))
    assert d_soft > 1.1 * d_rigid
    np.testing.assert_allclose(stiff.deflection_m, rigid.deflection_m, atol=1e-3 * d_rigid)
