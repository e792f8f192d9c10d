"""flexpin.compensate: the compensated joint trajectory, run as a joint file, follows the required path."""

import numpy as np
import pytest

import flexpin
from flexpin.errors import NotConverged, UsageError
from tests.helpers import EXAMPLES

FAST = {"trajectory.samples": 16, "analysis.in_plane_only": True, "links.elements": 4}


def joint_file_study(tmp_path, comp, example):
    """A copy of the example whose trajectory is the compensated joint file."""
    (tmp_path / "traj.csv").write_text(comp.csv_text())
    text = (EXAMPLES / example).read_text().replace('"../robots/', f'"{EXAMPLES.parent}/robots/')
    head, _, rest = text.partition("[trajectory]")
    tail = rest[rest.index("\n[") :]
    table = '[trajectory]\nkind = "joint_file"\nfile = "traj.csv"\n'
    table += "periodic = true\n" if comp.periodic else "hold_s = 0.0\n"
    (tmp_path / "c.toml").write_text(head + table + tail)
    return tmp_path / "c.toml"


@pytest.fixture(scope="module")
def circle():
    return flexpin.compensate(flexpin.load_study(EXAMPLES / "seed_circle.toml", FAST))


def test_seed_circle_error_falls_below_one_percent_monotonically(circle):
    assert 3.5e-3 < circle.error_before_m < 4.5e-3
    assert circle.error_after_m < 0.01 * circle.error_before_m <= circle.tolerance_m * 1.0000001
    assert 1 <= circle.iterations <= 6
    assert np.all(np.diff(circle.residual_history_m) < 0)
    assert set(circle.correction_rad) == {"j2", "j3"} and all(
        0 < x < 0.02 for x in circle.correction_rad.values()
    )


def test_the_joint_file_run_follows_the_required_path_within_the_residual(circle, tmp_path):
    study = flexpin.load_study(joint_file_study(tmp_path, circle, "seed_circle.toml"), FAST)
    result = flexpin.analyze(study)
    error = np.linalg.norm(result.flexible_path_m - circle.required_path_m, axis=1).max()
    assert error == pytest.approx(circle.error_after_m, rel=1e-6)
    assert error <= circle.tolerance_m


def test_the_rates_are_the_derivatives_of_the_angles(circle):
    """The correction's Fourier rates: the joint file's spline through the angles alone agrees."""
    t, q = circle.time_s, circle.q_rad
    central = (np.roll(q, -1, axis=0) - np.roll(q, 1, axis=0)) / (2 * (t[1] - t[0]))
    assert np.abs(central - circle.v_rad_s).max() < 0.1 * np.abs(circle.v_rad_s).max()


def test_the_csv_header_names_the_joints_then_rates_then_accelerations(circle):
    lines = circle.csv_text().splitlines()
    assert lines[0] == "t_s,j2,j3,j2_v,j3_v,j2_a,j3_a"
    assert len(lines) == 1 + circle.time_s.size
    data = circle.to_json_dict()
    assert data["schema"] == "flexpin.compensate/1" and data["iterations"] == circle.iterations
    assert data["residual_history_m"][0] == data["error_before_m"]


@pytest.mark.slow
def test_ur5_orientation_held_corrects_the_six_d_error():
    study = flexpin.load_study(EXAMPLES / "ur5_line.toml", {"trajectory.samples": 16, "links.elements": 4})
    comp = flexpin.compensate(study)
    assert comp.error_after_m < 0.01 * comp.error_before_m
    assert comp.iterations <= 6 and np.all(np.diff(comp.residual_history_m) < 0)
    assert comp.tolerance_rad is not None
    rot = comp.rotation_history_rad
    assert rot[-1] < 0.01 * rot[0] and np.all(np.diff(rot) < 0)


@pytest.mark.parametrize(
    "kwargs, words",
    [({"max_iterations": 0}, "max_iterations"), ({"tolerance_m": -1.0}, "tolerance_m")],
)
def test_bad_arguments_are_usage_errors(kwargs, words):
    with pytest.raises(UsageError, match=words):
        flexpin.compensate(flexpin.load_study(EXAMPLES / "seed_circle.toml"), **kwargs)


def test_running_out_of_iterations_says_so(circle):
    study = flexpin.load_study(EXAMPLES / "seed_circle.toml", FAST)
    with pytest.raises(NotConverged, match="not converged in 1 iterations"):
        flexpin.compensate(study, max_iterations=1)


@pytest.mark.slow
def test_near_resonance_fails_naming_the_harmonic_and_the_mode():
    """The seed circle at 3000 cpm: its first harmonic (50 Hz) meets the second in-plane mode (49 Hz)."""
    study = flexpin.load_study(EXAMPLES / "seed_circle.toml", {**FAST, "trajectory.speed_cpm": 3000.0})
    with pytest.raises(NotConverged, match=r"residual grows .* harmonic 1 of the motion .* arm mode \d"):
        flexpin.compensate(study)


@pytest.mark.slow
def test_a_move_compensated_runs_as_a_joint_file_and_follows_the_move(tmp_path):
    """The seed move: the error falls monotonically; the CSV with its hold replays the last iterate."""
    fast = {"links.elements": 4, "analysis.in_plane_only": True, "trajectory.output_step_s": 0.002}
    fast["trajectory.hold_s"] = 0.1
    comp = flexpin.compensate(flexpin.load_study(EXAMPLES / "seed_move.toml", fast), tolerance_m=2e-5)
    assert not comp.periodic and comp.error_after_m < 2e-5 < 0.1 * comp.error_before_m
    assert np.all(np.diff(comp.residual_history_m) < 0)
    replay = {k: v for k, v in fast.items() if k != "trajectory.hold_s"}  # the file holds its hold
    study = flexpin.load_study(joint_file_study(tmp_path, comp, "seed_move.toml"), replay)
    result = flexpin.analyze(study)
    assert result.motion == "move" and result.time_s.size == comp.time_s.size
    error = np.linalg.norm(result.flexible_path_m - comp.required_path_m, axis=1).max()
    assert error == pytest.approx(comp.error_after_m, rel=1e-6)


def test_a_payload_that_follows_the_motion_keeps_its_turning_points_at_rest():
    """The seed line's payload switches where the end point rests: the corrected end point rests there."""
    from flexpin.compensation import _Problem

    study = flexpin.load_study(EXAMPLES / "seed_line.toml", FAST)
    base = flexpin.analyze(study)
    problem = _Problem(study, base, flexpin.AnalysisCache())
    assert problem.at_rest.size == 2  # the two turning points of one period
    t = problem.t
    qc = problem.q0 + 1e-3 * np.column_stack([np.sin(2 * np.pi * t / t.size / (t[1] - t[0]))] * 2)
    v, _ = problem.motion(qc)
    for k in problem.at_rest:
        J = problem._jacobian(qc[k])[:3]
        assert np.linalg.norm(J @ v[k]) < 1e-12
    moving = np.setdiff1d(np.arange(t.size), problem.at_rest)
    assert np.abs(v[moving] - problem.v0[moving]).max() > 1e-4  # elsewhere the correction moves


def test_the_seed_line_reaches_one_percent_within_six_iterations():
    """The switching payload couples the harmonics: Broyden stalls, the finite-difference Newton finishes."""
    comp = flexpin.compensate(flexpin.load_study(EXAMPLES / "seed_line.toml", FAST))
    assert comp.error_after_m < 0.01 * comp.error_before_m
    assert comp.iterations <= 6
    assert np.all(np.diff(comp.residual_history_m) < 0)
