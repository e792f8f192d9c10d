"""The fast paths give the same answers: Ritz reduction, reused rigid stages, executors, interpolation."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import flexpin
from flexpin.analysis import AnalysisCache
from flexpin.elastic import elastic_response
from flexpin.sweep import Vary, make_executor, run_sweep

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.mark.parametrize(("case", "bound"), [("seed_circle", 2e-4), ("seed_line", 1e-3)])
def test_ritz_reduction_is_within_the_bound_of_the_full_model(case, bound):
    """Load-dependent Ritz vectors with mode-acceleration recovery against the full model.

    Measured (largest difference over all samples and elements over the largest value): circle
    deviation 1.9e-6 and stresses 2.5e-5; line (abrupt payload) 1.5e-5 and 4.8e-4; the transient
    (last period of 20 from rest) 2.1e-6 and 3.5e-5.
    """
    study = flexpin.load_study(EXAMPLES / f"{case}.toml")
    r = flexpin.analyze(study)
    a = study.analysis
    args = (r.structure, r.rigid, r.path.period_s, a.method, a.damping_ratio, a.modes, a.cycles)
    full = elastic_response(*args, reduced=False, steps=r.steps)
    reduced = elastic_response(*args, reduced=True, steps=r.steps)
    dev_full = np.einsum("ij,ij->i", full.end_deflection_m, r.path.deviation_direction)
    dev_red = np.einsum("ij,ij->i", reduced.end_deflection_m, r.path.deviation_direction)
    assert np.abs(dev_red - dev_full).max() < bound * np.abs(dev_full).max()
    assert np.abs(reduced.stress_pa - full.stress_pa).max() < bound * full.stress_pa.max()
    transient = elastic_response(*args[:3], "transient", *args[4:], reduced=True, steps=r.steps)
    transient_full = elastic_response(*args[:3], "transient", *args[4:], reduced=False, steps=r.steps)
    assert (
        np.abs(transient.end_deflection_m - transient_full.end_deflection_m).max()
        < 1e-3 * np.abs(full.end_deflection_m).max()
    )
    assert np.abs(transient.stress_pa - transient_full.stress_pa).max() < 1e-3 * full.stress_pa.max()


def test_joint_motion_is_reused_across_sections_and_rnea_runs_on_the_new_arm():
    cache = AnalysisCache()
    base = {"links.mass": "urdf", "analysis.method": "quasistatic"}
    a = flexpin.analyze(flexpin.load_study(None, base), cache=cache)
    b = flexpin.analyze(flexpin.load_study(None, {**base, "section.area_m2": 800e-6}), cache=cache)
    np.testing.assert_array_equal(b.tau_nm, a.tau_nm)  # mass mode urdf: the area changes the stiffness only
    assert b.max_abs_deviation_m < a.max_abs_deviation_m
    over = {"analysis.method": "quasistatic", "section.area_m2": 800e-6}
    c = flexpin.analyze(flexpin.load_study(None, over), cache=cache)
    d = flexpin.analyze(flexpin.load_study(None, {"analysis.method": "quasistatic"}), cache=cache)
    np.testing.assert_array_equal(c.q_rad, d.q_rad)  # the same joint motion ...
    assert not np.allclose(c.tau_nm, d.tau_nm)  # ... mass mode section: the masses change
    assert cache.misses["ik"] == 1 and cache.misses["link kinematics"] == 1  # one IK, one forward pass
    assert cache.misses["rnea"] == 4  # every arm has its own RNEA
    alone = flexpin.analyze(flexpin.load_study(None, {"analysis.method": "quasistatic"}))  # no reuse
    for name in ("tau", "wrench_in_joint", "acceleration_origin_world", "end_position_m"):
        np.testing.assert_array_equal(getattr(alone.rigid, name), getattr(d.rigid, name))
    assert alone.equilibrium_residual == d.equilibrium_residual


def test_a_plain_analysis_reuses_nothing():
    study = flexpin.load_study(None, {"analysis.method": "quasistatic"})
    a, b = flexpin.analyze(study), flexpin.analyze(study)
    assert (
        a.arm is not b.arm
        and a.rigid is not b.rigid
        and a.structure.frame.topology is not b.structure.frame.topology
    )
    np.testing.assert_array_equal(a.deviation_m, b.deviation_m)


def _small_sweep(**kw):
    return run_sweep(
        EXAMPLES / "seed_circle.toml",
        [Vary("section.area_m2", (500e-6, 800e-6, 1100e-6))],
        {"analysis.method": "quasistatic"},
        **kw,
    )


def test_process_pool_sweep_equals_the_serial_one():
    serial = _small_sweep()
    pooled = _small_sweep(workers=2)
    assert pooled == serial


@pytest.mark.slow
def test_dask_local_cluster_sweep_equals_the_serial_one():
    pytest.importorskip("dask.distributed")
    executor, closer = make_executor(2, "local")
    try:
        dask = _small_sweep(executor=executor)
    finally:
        closer.close()
    assert dask == _small_sweep()


def test_arm_is_reused_until_its_tables_or_urdf_change(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text((Path(__file__).resolve().parents[2] / "robots" / "two_link.urdf").read_text())
    over = {"robot.urdf": str(urdf), "analysis.method": "quasistatic"}
    cache = AnalysisCache()
    a = flexpin.analyze(flexpin.load_study(None, over), cache=cache)
    b = flexpin.analyze(flexpin.load_study(None, {**over, "trajectory.speed_cpm": 300.0}), cache=cache)
    assert b.arm is a.arm  # the path and speed do not touch the arm
    c = flexpin.analyze(flexpin.load_study(None, {**over, "section.area_m2": 800e-6}), cache=cache)
    assert c.arm is not a.arm  # mass mode section: the area sets the link inertias ...
    assert cache.misses["kinematic arm"] == 1  # ... on the same kinematic arm
    urdf.write_text(
        urdf.read_text().replace('<?xml version="1.0"?>', '<?xml version="1.0"?>\n<!-- edited -->')
    )
    d = flexpin.analyze(flexpin.load_study(None, over), cache=cache)
    assert cache.misses["kinematic arm"] == 2  # same path, new bytes: read again ...
    assert d.arm is a.arm  # ... to the same arm (a comment changes no content)
    urdf.write_text(urdf.read_text().replace('<origin xyz="0.3 0 0"', '<origin xyz="0.32 0 0"'))
    e = flexpin.analyze(flexpin.load_study(None, over), cache=cache)
    assert e.arm is not a.arm and e.arm.beams[0].length_m == pytest.approx(0.32)  # a longer link
    assert not np.allclose(e.tau_nm, a.tau_nm)


@pytest.mark.parametrize("mass", ["section", "urdf"])
def test_resectioned_arm_is_the_rebuilt_arm_bit_for_bit(mass):
    from flexpin.robot import build_arm

    over = {"links.mass": mass, "section.shape": "circle"}
    cache = AnalysisCache()
    a = flexpin.analysis.arm_of(flexpin.load_study(None, over), cache)
    new = {**over, "section.area_m2": 900e-6, "material.density_kg_m3": 2700.0, "links.elements": 5}
    study = flexpin.load_study(None, new)
    fresh, swapped = build_arm(study), flexpin.analysis.arm_of(study, cache)
    assert cache.misses["kinematic arm"] == 1 and cache.misses["arm"] == 2  # the URDF was read once
    for j in range(1, fresh.model.njoints):
        np.testing.assert_array_equal(swapped.model.inertias[j].matrix(), fresh.model.inertias[j].matrix())
    for b_new, b_fresh in zip(swapped.beams, fresh.beams, strict=True):
        for f in dataclasses.fields(b_fresh):
            x, y = getattr(b_new, f.name), getattr(b_fresh, f.name)
            assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y, f.name
    changed = not np.array_equal(a.model.inertias[1].matrix(), fresh.model.inertias[1].matrix())
    assert changed == (mass == "section")  # mode urdf keeps the URDF's inertias


@pytest.mark.parametrize(
    "case, method",
    [
        ("seed_circle", "periodic"),
        ("seed_circle", "transient"),
        pytest.param("panda_circle", "periodic", marks=pytest.mark.slow),
    ],
)
def test_interpolating_between_output_samples_is_within_a_thousandth_of_every_step(case, method, monkeypatch):
    """Smooth motions are solved at every step from matrices interpolated between the output samples;
    against the rigid stages and the structure computed at every step, the deviation agrees."""
    study = flexpin.load_study(EXAMPLES / f"{case}.toml", {"analysis.method": method})
    coarse = flexpin.analyze(study)
    assert coarse.stride == 1 and coarse.steps > coarse.time_s.size  # interpolated in time
    monkeypatch.setattr(flexpin.analysis.pipeline, "resolves_in_time", lambda structure: False)
    every = flexpin.analyze(study)
    assert every.stride * every.time_s.size == every.steps == coarse.steps
    scale = np.abs(every.deviation_m).max()
    assert np.abs(coarse.deviation_m - every.deviation_m).max() < 1e-3 * scale
    np.testing.assert_allclose(coarse.arm_frequencies_hz, every.arm_frequencies_hz, rtol=1e-6)
    for name, link in every.links.items():  # peaks over the solver's steps, not only the output samples
        for key in ("max_stress_pa", "max_tip_deflection_m"):
            assert coarse.links[name][key] == pytest.approx(link[key], rel=1e-3)


def test_abrupt_loads_are_solved_on_the_rigid_motion_at_every_step():
    line = flexpin.analyze(flexpin.load_study(EXAMPLES / "seed_line.toml"))
    assert line.stride > 1 and line.stride * line.time_s.size == line.steps  # the switching payload


def test_fast_cross_product_is_numpys_bit_for_bit():
    from flexpin.base.arrays import cross

    rng = np.random.default_rng(5)
    a, b = rng.normal(size=(7, 4, 3)), rng.normal(size=(4, 3))
    np.testing.assert_array_equal(cross(a, b), np.cross(a, b))
    np.testing.assert_array_equal(cross(a[0, 0], b[1]), np.cross(a[0, 0], b[1]))


def test_user_model_arm_is_resectioned_like_a_rebuild():
    import pinocchio as pin

    from flexpin.robot import beam_specs, build_arm, kinematic_arm, section_arm

    study = flexpin.load_study(None, {})
    model, _, _ = pin.buildModelsFromUrdf(str(study.urdf_path))
    wider = flexpin.load_study(None, {"section.area_m2": 900e-6})
    kinematic = kinematic_arm(study, model=model)
    swapped = section_arm(kinematic, beam_specs(wider, [s.name for s in kinematic.segments]))
    fresh = build_arm(wider, model=model)
    for j in range(1, fresh.model.njoints):
        np.testing.assert_array_equal(swapped.model.inertias[j].matrix(), fresh.model.inertias[j].matrix())
    assert [b.mass_per_length_kg_m for b in swapped.beams] == [b.mass_per_length_kg_m for b in fresh.beams]


def test_elastic_response_takes_the_arm_modes_it_is_given():
    study = flexpin.load_study(EXAMPLES / "seed_circle.toml")
    r = flexpin.analyze(study)
    a = study.analysis
    args = (r.structure, r.rigid, r.path.period_s, a.method, a.damping_ratio, a.modes, a.cycles)
    own = elastic_response(*args, steps=r.steps)
    K0, M0 = r.structure.K[0], r.structure.M[0]
    given = elastic_response(*args, steps=r.steps, arm_modes=flexpin.fem.modes(K0, M0, a.modes))
    np.testing.assert_array_equal(given.arm_frequencies_hz, own.arm_frequencies_hz)
    np.testing.assert_array_equal(given.end_deflection_m, own.end_deflection_m)
