"""Free-body check of every link: inertial load, root wrench, child wrenches and payload balance."""

import numpy as np
import pytest

from flexpin.analysis import analyze_rigid as analyze
from flexpin.study import load_study
from tests.helpers import EXAMPLES, three_link_study


@pytest.mark.parametrize("case", ["seed_circle", "seed_line"])
@pytest.mark.parametrize("mass", ["section", "urdf"])
def test_seed_free_body_residual(case, mass):
    res = analyze(load_study(EXAMPLES / f"{case}.toml", {"links.mass": mass}))
    assert res.equilibrium_residual < 1e-10


@pytest.mark.parametrize("mass", ["section", "urdf"])
def test_three_link_free_body_residual_with_gravity(tmp_path, mass):
    res = analyze(load_study(three_link_study(tmp_path, mass)))
    assert len(res.arm.beams) == 3
    assert res.equilibrium_residual < 1e-10


def test_residual_detects_a_wrong_mass_model():
    """The check can fail: a beam whose mu disagrees with the model's inertia leaves an imbalance."""
    import dataclasses

    from flexpin.motion.dynamics import rigid_motion
    from flexpin.motion.ik import solve_ik

    res = analyze(load_study(EXAMPLES / "seed_circle.toml", {"links.mass": "section"}))
    arm = res.arm
    bad = dataclasses.replace(arm.beams[1], mass_per_length_kg_m=arm.beams[1].mass_per_length_kg_m * 1.01)
    arm2 = dataclasses.replace(arm, beams=(arm.beams[0], bad))
    joints = solve_ik(arm2, res.path, load_study().ik, res.q_rad[0])
    assert rigid_motion(arm2, res.path, joints).equilibrium_residual > 1e-4


def test_section_mode_rebuilds_inertia():
    res = analyze(load_study(EXAMPLES / "seed_circle.toml", {"section.area_m2": 1050e-6}))
    for beam in res.arm.beams:
        inertia = res.arm.model.inertias[beam.joint_id]
        mu = 7800 * 1050e-6
        assert inertia.mass == pytest.approx(mu * beam.length_m, rel=1e-12)
        np.testing.assert_allclose(inertia.lever, [beam.length_m / 2, 0, 0], atol=1e-15)
        assert inertia.inertia[2, 2] == pytest.approx(mu * beam.length_m**3 / 12, rel=1e-12)
        assert np.abs(beam.remainder_inertia_in_joint).max() == 0.0


def test_structure_check_from_recovered_end_forces_equals_the_solved_one():
    """The quasi-static check may reuse the response's end forces: the same residual as solving again."""
    import flexpin
    from flexpin import fem
    from flexpin.elastic import equilibrium_residual

    res = flexpin.analyze(load_study(EXAMPLES / "seed_circle.toml", {"analysis.method": "quasistatic"}))
    s = res.structure
    u = fem.quasistatic_series(s.K, s.F).u
    ends = fem.end_forces(s.frame, s.frame_dofs(u), s.element_axes, s.element_loads)
    solved = equilibrium_residual(s, res.rigid)
    reused = equilibrium_residual(s, res.rigid, u_static=u, end_forces=ends)
    assert solved < 1e-9 and reused == pytest.approx(solved, rel=1e-6, abs=1e-15)
    assert equilibrium_residual(s, res.rigid, end_forces=0.9 * ends) > 1e-2  # the forces are used
