"""Self-checks that refuse and plausibility warnings: equilibrium, finiteness, the planar model, the URDF's
joint limits and the links' safety factors, each on a model built to fail it."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import flexpin
from flexpin.analysis.pipeline import RESIDUAL_LIMIT, _check_finite_result
from flexpin.errors import ModelError, RobotError, StudyError
from flexpin.robot import build_arm
from flexpin.study import registry as reg
from tests.helpers import EXAMPLES, ROOT

SEED = EXAMPLES / "seed_circle.toml"


def _heavier_arm(study):
    """The study's arm with link3's beam 1 % heavier than the Pinocchio link inertia says."""
    arm = build_arm(study)
    beams = list(arm.beams)
    beams[1] = replace(beams[1], mass_per_length_kg_m=beams[1].mass_per_length_kg_m * 1.01)
    return replace(arm, beams=tuple(beams))


def test_equilibrium_residual_above_the_limit_is_refused_naming_sample_joint_and_cause():
    study = flexpin.load_study(SEED, {"trajectory.samples": 16})
    with pytest.raises(ModelError) as err:
        flexpin.analyze(study, arm=_heavier_arm(study))
    text = str(err.value)
    assert "equilibrium residual" in text and "at sample " in text and "the cut past joint 'j2'" in text
    assert "likely cause" in text and "analysis.allow_residual" in text


def test_allow_residual_turns_the_refusal_into_a_warning():
    study = flexpin.load_study(SEED, {"trajectory.samples": 16, "analysis.allow_residual": True})
    result = flexpin.analyze(study, arm=_heavier_arm(study))
    assert result.equilibrium_residual > RESIDUAL_LIMIT
    assert any("equilibrium residual" in w and "allow_residual" in w for w in result.warnings)


@pytest.mark.parametrize("name", ["seed_circle", "seed_line", "seed_inp", "ur5_line", "panda_circle"])
def test_examples_pass_the_equilibrium_check(name):
    study = flexpin.load_study(EXAMPLES / f"{name}.toml", {"trajectory.samples": 16})
    assert flexpin.analyze(study).equilibrium_residual < 1e-9


def test_geometric_stiffness_keeps_the_equilibrium_check_at_round_off():
    # the check holds for the linear statics; K_G's second-order forces are not RNEA's
    study = flexpin.load_study(SEED, {"analysis.geometric_stiffness": True, "trajectory.samples": 16})
    assert flexpin.analyze(study).equilibrium_residual < 1e-9


@pytest.mark.parametrize("field", ["deviation_m", "deflection_m", "arm_frequencies_hz"])
def test_a_non_finite_number_anywhere_in_a_result_is_refused(field):
    result = flexpin.analyze(flexpin.load_study(SEED, {"trajectory.samples": 8}))
    values = np.array(getattr(result, field), dtype=float)
    values.flat[values.size // 2] = np.nan
    with pytest.raises(ModelError, match=f"non-finite number in {field}\\["):
        _check_finite_result(replace(result, **{field: values}))


def test_a_non_finite_link_value_is_refused():
    result = flexpin.analyze(flexpin.load_study(SEED, {"trajectory.samples": 8}))
    links = {k: dict(v) for k, v in result.links.items()}
    links["link2"]["max_stress_pa"] = float("inf")
    with pytest.raises(ModelError, match="links.link2.max_stress_pa"):
        _check_finite_result(replace(result, links=links))


def _double_pendulum(tmp_path: Path) -> Path:
    """example-robot-data's simple double pendulum (joint limits opened: it ships [0, 0])."""
    urdf, _ = reg.resolve_urdf(
        "example-robot-data:double_pendulum_description/urdf/double_pendulum_simple.urdf"
    )
    text = urdf.read_text().replace('lower="0"', 'lower="-6.3"').replace('upper="0"', 'upper="6.3"')
    (tmp_path / "dp.urdf").write_text(text)
    study = tmp_path / "dp.toml"
    study.write_text(
        """
[robot]
urdf = "dp.urdf"
end_frame = "link3"
initial_q_rad = [0.3, 0.6]
[links]
flexible = ["link1", "link2"]
elements = 6
[section]
shape = "square"
area_m2 = 1e-4
[trajectory]
kind = "circle"
center_m = [0.0375, 0.1, 0.15]
radius_m = 0.02
normal = [1.0, 0.0, 0.0]
start_direction = [0.0, 1.0, 0.0]
speed_cpm = 60
samples = 16
[payload]
kind = "none"
[analysis]
method = "quasistatic"
"""
    )
    return study


def test_double_pendulum_runs_the_spatial_model_and_says_why(tmp_path):
    try:
        reg.share_dir()
    except RobotError:
        pytest.skip("example-robot-data is not installed")
    study = flexpin.load_study(_double_pendulum(tmp_path))
    assert study.robot.urdf_path.exists()
    result = flexpin.analyze(study)
    assert result.arm.plane_normal is not None  # parallel joint axes: a planar arm by its joints
    assert result.model == "spatial" and not result.structure.planar
    assert "beams off its plane" in result.model_reason  # link1 runs 12.5 mm along the joint axis
    assert result.to_json_dict()["model"] == "spatial"
    assert result.equilibrium_residual < 1e-9


def test_a_planar_arm_whose_out_of_plane_modes_are_lower_runs_spatial():
    result = flexpin.analyze(flexpin.load_study(SEED, {"trajectory.samples": 16}))
    assert result.model == "spatial" and "out-of-plane mode" in result.model_reason


def test_a_planar_arm_stiff_out_of_its_plane_runs_planar():
    # a section tall out of the plane (beam z is the plane normal): out-of-plane modes are the higher
    section = {"shape": "rectangle", "width_m": 0.01, "height_m": 0.05}
    study = flexpin.load_study(SEED, {"trajectory.samples": 16, "section": section})
    result = flexpin.analyze(study)
    assert result.model == "planar" and result.model_reason is None and result.structure.planar


def test_in_plane_only_runs_the_planar_model_and_says_so():
    quick = {"trajectory.samples": 16, "analysis.method": "quasistatic"}
    auto = flexpin.analyze(flexpin.load_study(SEED, quick))
    planar = flexpin.analyze(flexpin.load_study(SEED, {**quick, "analysis.in_plane_only": True}))
    assert auto.model == "spatial" and planar.model == "planar" and planar.structure.planar
    assert "in_plane_only" in planar.model_reason
    # the in-plane response is the same; only the spatial model sees the lower out-of-plane mode
    np.testing.assert_allclose(planar.deviation_m, auto.deviation_m, rtol=1e-8, atol=1e-12)
    assert planar.arm_frequencies_hz[0] == pytest.approx(auto.arm_frequencies_hz[1], rel=1e-6)
    assert auto.arm_frequencies_hz[0] < 0.9 * planar.arm_frequencies_hz[0]


def test_in_plane_only_is_refused_with_the_spatial_model_or_on_a_spatial_arm():
    with pytest.raises(StudyError, match="exclude each other"):
        flexpin.load_study(SEED, {"analysis.in_plane_only": True, "analysis.spatial": True})
    study = flexpin.load_study(EXAMPLES / "ur5_line.toml", {"analysis.in_plane_only": True})
    with pytest.raises(StudyError, match="not planar"):
        flexpin.analyze(study)


def _weak_seed(tmp_path: Path, effort: float, velocity: float) -> Path:
    text = (ROOT / "robots" / "two_link.urdf").read_text()
    text = text.replace('effort="1000" velocity="100"', f'effort="{effort}" velocity="{velocity}"')
    (tmp_path / "two_link.urdf").write_text(text)
    study = tmp_path / "seed.toml"
    study.write_text(SEED.read_text().replace('"../robots/two_link.urdf"', '"two_link.urdf"'))
    return study


def test_torque_and_velocity_beyond_the_urdf_limits_warn_naming_joint_sample_value_and_limit(tmp_path):
    study = flexpin.load_study(_weak_seed(tmp_path, 1.0, 0.5), {"trajectory.samples": 16})
    result = flexpin.analyze(study)
    torque = [w for w in result.warnings if "|torque|" in w]
    velocity = [w for w in result.warnings if "|velocity|" in w]
    assert {w.split(":")[0] for w in torque} == {"joint j2", "joint j3"}
    assert velocity and all("limit of 0.5 rad/s" in w and "sample" in w and "t = " in w for w in velocity)
    k = int(np.argmax(np.abs(result.tau_nm[:, 0])))
    assert f"(sample {k})" in next(w for w in torque if w.startswith("joint j2"))
    quiet = flexpin.analyze(
        flexpin.load_study(study.path, {"trajectory.samples": 16, "robot.check_limits": False})
    )
    assert not any("URDF" in w for w in quiet.warnings)


def test_limits_within_range_or_zero_give_no_warning(tmp_path):
    for effort, velocity in ((1000.0, 100.0), (0.0, 0.0)):  # 0: not given (as some URDFs ship them)
        study = flexpin.load_study(_weak_seed(tmp_path, effort, velocity), {"trajectory.samples": 16})
        assert not any("URDF" in w for w in flexpin.analyze(study).warnings)


def test_yield_strength_gives_each_link_its_safety_factor_and_warns_below_the_minimum():
    base = flexpin.analyze(flexpin.load_study(SEED, {"trajectory.samples": 16}))
    stress = {k: v["max_stress_pa"] for k, v in base.links.items()}
    assert all("safety_factor" not in v for v in base.links.values())
    strength = 1.5 * max(stress.values())
    result = flexpin.analyze(
        flexpin.load_study(SEED, {"trajectory.samples": 16, "material.yield_strength_pa": strength})
    )
    for name, row in result.links.items():
        assert row["safety_factor"] == pytest.approx(strength / stress[name], rel=1e-12)
        assert 0.0 <= row["max_stress_at_m"] <= row["length_m"]
        assert 0.0 <= row["max_stress_time_s"] < result.time_s[-1] + result.time_s[1]
    assert not any("safety factor" in w for w in result.warnings)  # >= 1.5 everywhere
    strict = flexpin.analyze(
        flexpin.load_study(
            SEED,
            {
                "trajectory.samples": 16,
                "material.yield_strength_pa": strength,
                "analysis.min_safety_factor": 2.0,
            },
        )
    )
    low = [w for w in strict.warnings if "low safety factor" in w]
    worst = min(stress, key=lambda k: strength / stress[k])
    assert any(f"link {worst}" in w and "MPa" in w and "from its root" in w for w in low)


def test_per_link_yield_strength_and_a_minimum_without_yield():
    over = {"trajectory.samples": 16, "links.link3.material": {"yield_strength_pa": 1e3}}
    result = flexpin.analyze(flexpin.load_study(SEED, over))
    assert "safety_factor" in result.links["link3"] and "safety_factor" not in result.links["link2"]
    assert any("link link3" in w for w in result.warnings if "low safety factor" in w)
    with pytest.raises(StudyError, match="material.yield_strength_pa"):
        flexpin.analyze(
            flexpin.load_study(SEED, {"trajectory.samples": 16, "analysis.min_safety_factor": 1.0})
        )


def test_yield_strength_is_range_checked():
    with pytest.raises(StudyError, match="material.yield_strength_pa"):
        flexpin.load_study(SEED, {"material.yield_strength_pa": -1.0})
