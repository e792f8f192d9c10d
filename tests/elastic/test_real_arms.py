"""Real arms in 3D, end to end: the spatial whole-arm KED on the L arm, the UR5 and the Panda.

Physics checked: the L arm held still under gravity against its hand result (bending of both links plus
torsion of the first); the equilibrium at the joint cuts in 3D with gravity; the planar seed through the
spatial model; invariance under a moved base; convergence in the element count.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import flexpin
from flexpin.analysis import analyze
from flexpin.elastic import elastic_response
from flexpin.errors import RobotError
from flexpin.robot import build_arm

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
DATA = Path(__file__).resolve().parents[1] / "data"
# few output samples and a coarse solver grid keep the real-arm runs at a few seconds each
FAST = {"trajectory.samples": 16, "analysis.steps_per_period": 256}


def test_l_arm_held_still_bends_both_links_and_twists_the_first(tmp_path):
    """Tip deflection -(d1 + d2 + |phi| L2): link2 a cantilever, link1 bent by V and twisted by T.

    Link2 (along y) carries w L2 and P: d2 = w L2^4 / 8EI + P L2^3 / 3EI. At the elbow it hands link1
    (along x) the shear V = w L2 + P and the torque T = w L2^2 / 2 + P L2 about x:
    d1 = w L1^4 / 8EI + V L1^3 / 3EI, phi = T L1 / GJ, which swings the tip down by |phi| L2. Link1's
    bending slope turns link2 about its own axis and does not move the tip.
    """
    from tests.helpers import L1_M, L2_M, PAYLOAD_N, TUBE_D_M, TUBE_WALL_M, l_arm_study

    path = l_arm_study(tmp_path, DATA)
    with pytest.raises(RobotError, match="analysis.spatial = true"):
        analyze(flexpin.load_study(path))
    r = analyze(flexpin.load_study(path, {"analysis.spatial": True}))
    E, rho, nu = 70e9, 2700.0, 0.33
    G = E / (2 * (1 + nu))
    D, d = TUBE_D_M, TUBE_D_M - 2 * TUBE_WALL_M
    A, I_m4 = math.pi * (D**2 - d**2) / 4, math.pi * (D**4 - d**4) / 64
    EI, GJ, w, P = E * I_m4, G * 2 * I_m4, rho * A * 9.81, PAYLOAD_N
    d2 = w * L2_M**4 / (8 * EI) + P * L2_M**3 / (3 * EI)
    V, T = w * L2_M + P, w * L2_M**2 / 2 + P * L2_M
    d1 = w * L1_M**4 / (8 * EI) + V * L1_M**3 / (3 * EI)
    phi = T * L1_M / GJ
    expected = -(d1 + d2 + phi * L2_M)
    assert r.deflection_m[:, 2] == pytest.approx(np.full(r.time_s.size, expected), rel=1e-6)
    assert np.abs(r.deflection_m[:, :2]).max() < 1e-6 * abs(expected)
    assert r.equilibrium_residual < 1e-10
    assert r.structure is not None and not r.structure.planar


def test_planar_seed_through_the_spatial_model_equals_the_planar_result():
    # a section tall out of the plane: its out-of-plane modes are the higher, the planar model runs
    section = {"shape": "rectangle", "width_m": 0.01, "height_m": 0.05}
    over = {"analysis.steps_per_period": 128, "analysis.modes": 12, "section": section}
    planar = flexpin.analyze(flexpin.load_study(None, over))
    spatial = flexpin.analyze(flexpin.load_study(None, {**over, "analysis.spatial": True}))
    assert planar.structure.planar and not spatial.structure.planar
    scale = np.abs(planar.deviation_m).max()
    assert np.abs(spatial.deviation_m - planar.deviation_m).max() < 1e-9 * scale
    np.testing.assert_allclose(spatial.deflection_m, planar.deflection_m, rtol=0, atol=1e-9 * scale)
    for name, link in planar.links.items():  # the Ritz bases differ at their cut-off (1e-10)
        assert spatial.links[name]["max_stress_pa"] == pytest.approx(link["max_stress_pa"], rel=1e-7)
    # the full (unreduced) models agree on the stresses to round-off
    full = [
        elastic_response(r.structure, r.rigid, r.path.period_s, reduced=False, steps=r.steps)
        for r in (planar, spatial)
    ]
    peak = full[0].stress_pa.max()
    assert np.abs(full[1].stress_pa - full[0].stress_pa).max() < 1e-9 * peak
    # every in-plane mode is a mode of the spatial model (which adds the out-of-plane ones)
    for f in planar.arm_frequencies_hz[:4]:  # (the tall section's eigenproblem: 1e-8)
        assert np.min(np.abs(spatial.arm_frequencies_hz - f)) < 1e-8 * f
    assert spatial.equilibrium_residual < 1e-10


class _Analyses(dict):
    """The UR5 and Panda examples by (case, elements per link), analysed when first asked for."""

    def __missing__(self, key):
        case, n = key
        study = flexpin.load_study(EXAMPLES / f"{case}.toml", {**FAST, "links.elements": n})
        self[key] = flexpin.analyze(study)
        return self[key]


@pytest.fixture(scope="module")
def converged():
    """The UR5 and Panda examples at 8 and 16 elements (periodic, coarse solver grid)."""
    return _Analyses()


@pytest.mark.slow
@pytest.mark.parametrize("case", ["ur5_line", "panda_circle"])
def test_real_arms_converge_and_hold_equilibrium_with_gravity(converged, case):
    coarse, fine = converged[case, 8], converged[case, 16]
    change = abs(fine.max_abs_deviation_m - coarse.max_abs_deviation_m) / fine.max_abs_deviation_m
    assert change < 0.02
    assert coarse.max_abs_deviation_m > 1e-6  # the arms do deflect visibly
    assert coarse.equilibrium_residual < 1e-10
    assert fine.equilibrium_residual < 1e-9  # round-off grows with the stiffness's condition (n^4)
    for r in (coarse, fine):
        assert not r.structure.planar
        assert np.linalg.norm(r.study["robot"]["gravity_m_s2"]) > 9.0


def test_panda_rigid_links_are_rigid_bodies_between_the_beams(converged):
    r = converged["panda_circle", 8]
    st = r.structure
    assert len(st.rigid_links) == 1  # panda_link3 between link2 and link4 (offset 0.0825 m)
    master, slave = st.rigid_links[0].master, st.rigid_links[0].slave
    assert master == st.links[0].nodes[-1] and slave == st.links[1].nodes[0]
    # the slave follows the master as a rigid body: u_s = u_m + theta_m x r, theta_s = theta_m
    e = r.elastic
    offset = st.node_positions_m[:, slave] - st.node_positions_m[:, master]
    moved = e.translation_m[:, master] + np.cross(e.rotation_rad[:, master], offset)
    scale = np.abs(e.translation_m).max()
    assert np.abs(e.translation_m[:, slave] - moved).max() < 1e-12 * scale
    assert (
        np.abs(e.rotation_rad[:, slave] - e.rotation_rad[:, master]).max()
        < 1e-12 * np.abs(e.rotation_rad).max()
    )


@pytest.mark.parametrize("case", ["ur5_line", "panda_circle"])
def test_real_arms_reduced_model_is_within_a_ten_thousandth_of_the_full_one(converged, case):
    """The Ritz reduction with mode-acceleration recovery on the spatial arms with rigid links and
    gravity (measured at the examples' own resolution: deviation 6e-9 / 2e-9, stresses 4e-8 / 5e-8)."""
    r = converged[case, 8]
    a = r.study["analysis"]
    full = elastic_response(
        r.structure, r.rigid, r.path.period_s, a["method"], a["damping_ratio"], reduced=False, steps=r.steps
    )
    assert (
        np.abs(r.elastic.end_deflection_m - full.end_deflection_m).max()
        < 1e-4 * np.abs(full.end_deflection_m).max()
    )
    assert np.abs(r.elastic.stress_pa - full.stress_pa).max() < 1e-4 * full.stress_pa.max()


@pytest.mark.parametrize("case", ["ur5_line", "panda_circle"])
def test_deviation_is_invariant_under_a_moved_base(case):
    """Robot, path, orientation, gravity and payload rotated and shifted alike: the same deviation."""
    from tests.helpers import BASE, moved_model, moved_study

    over = {"trajectory.samples": 8, "analysis.method": "quasistatic"}
    study, moved = moved_study(EXAMPLES / f"{case}.toml", overrides=over)
    base = analyze(study)
    arm = build_arm(moved, model=moved_model(base.arm.model, BASE))
    shifted = analyze(moved, arm=arm)
    scale = np.abs(base.deviation_m).max()
    assert scale > 1e-6
    assert np.abs(shifted.deviation_m - base.deviation_m).max() < 1e-7 * scale
    R = BASE.rotation
    assert np.abs(shifted.deflection_m - base.deflection_m @ R.T).max() < 1e-7 * scale
    assert shifted.equilibrium_residual < 1e-10
