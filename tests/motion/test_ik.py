"""IK: FK(IK(x)) = x, and joint rates/accelerations against finite differences of q(t)."""

import numpy as np
import pytest

from flexpin.analysis import analyze_rigid as analyze
from flexpin.motion.ik import SINGULAR_RATIO, _damped_steps, _singular_value_ratios, solve_ik
from flexpin.motion.path import sample_path
from flexpin.robot import build_arm
from flexpin.study import load_study
from tests.helpers import EXAMPLES, three_link_study


@pytest.mark.parametrize("case", ["seed_circle", "seed_line"])
def test_rates_match_finite_differences(case):
    study = load_study(EXAMPLES / f"{case}.toml")
    arm = build_arm(study)
    n = 4000
    path = sample_path(study.trajectory, study.payload, n)
    j = solve_ik(arm, path, study.ik, study.initial_q_rad)
    h = path.period_s / n
    q = np.unwrap(j.q, axis=0)
    v_fd = (np.roll(q, -1, 0) - np.roll(q, 1, 0))[1:-1] / (2 * h)
    a_fd = (np.roll(j.v, -1, 0) - np.roll(j.v, 1, 0))[1:-1] / (2 * h)
    assert np.abs(v_fd - j.v[1:-1]).max() < 1e-5 * np.abs(j.v).max()
    assert np.abs(a_fd - j.a[1:-1]).max() < 1e-5 * np.abs(j.a).max()


def test_fk_of_ik_is_the_path_on_random_points():
    study = load_study(EXAMPLES / "seed_circle.toml")
    rng = np.random.default_rng(7)
    r = rng.uniform(0.15, 0.65, 8)
    phi = rng.uniform(0, 2 * np.pi, 8)
    pts = np.column_stack([r * np.cos(phi), r * np.sin(phi), np.zeros(8)])
    study = load_study(
        EXAMPLES / "seed_circle.toml",
        {"trajectory": {"kind": "waypoints", "points_m": pts.tolist(), "samples": 64}},
    )
    res = analyze(study)
    assert np.abs(res.rigid_path_m - res.path.position_m).max() < 1e-10


def test_ik_iterates_past_the_seed_tolerance():
    """With a loose step tolerance the residual still ends below 1e-10 m."""
    res = analyze(load_study(EXAMPLES / "seed_line.toml", {"ik.tolerance_rad": 0.5, "ik.min_iterations": 0}))
    assert np.abs(res.rigid_path_m - res.path.position_m).max() < 1e-10


def test_three_link_redundant_arm_tracks_the_path(tmp_path):
    res = analyze(load_study(three_link_study(tmp_path)))
    assert res.arm.plane_normal is not None
    assert np.abs(res.rigid_path_m - res.path.position_m).max() < 1e-10


@pytest.mark.parametrize("min_iterations", [0, 5, 9])
def test_every_sample_gets_the_minimum_iterations(min_iterations):
    """The minimum count holds per sample and extra converged steps leave q unchanged (round-off)."""
    study = load_study(EXAMPLES / "seed_circle.toml", {"ik.min_iterations": min_iterations})
    arm = build_arm(study)
    path = sample_path(study.trajectory, study.payload, 64)
    j = solve_ik(arm, path, study.ik, study.initial_q_rad)
    assert j.iterations.min() >= min_iterations
    loose = load_study(EXAMPLES / "seed_circle.toml", {"ik.min_iterations": 0}).ik
    plain = solve_ik(arm, path, loose, study.initial_q_rad)
    assert np.abs(j.q - plain.q).max() < 1e-13
    assert np.abs(j.a - plain.a).max() < 1e-10 * np.abs(plain.a).max()


@pytest.mark.parametrize("example", ["seed_circle.toml", "ur5_line.toml"])
def test_handing_samples_on_to_the_batched_steps_keeps_the_solution(example, monkeypatch):
    """Path order leaves a sample once Newton contracts there; without that hand-off, the same q."""
    import flexpin.motion.ik as ik

    study = load_study(EXAMPLES / example, {"ik.min_iterations": 0})
    arm = build_arm(study)
    path = sample_path(study.trajectory, study.payload, 32)
    handed = solve_ik(arm, path, study.ik, study.initial_q_rad)
    monkeypatch.setattr(ik, "HANDOFF_RAD", 0.0)  # every sample to the step tolerance in path order
    full = solve_ik(arm, path, study.ik, study.initial_q_rad)
    assert np.abs(handed.q - full.q).max() < 1e-12
    assert np.abs(handed.a - full.a).max() < 1e-10 * np.abs(full.a).max()


def test_polishing_from_guesses_matches_the_sequential_solution():
    study = load_study(EXAMPLES / "seed_line.toml")
    arm = build_arm(study)
    path = sample_path(study.trajectory, study.payload, 128)
    seq = solve_ik(arm, path, study.ik, study.initial_q_rad)
    rng = np.random.default_rng(3)
    guesses = seq.q + rng.normal(0.0, 1e-3, seq.q.shape)
    pol = solve_ik(arm, path, study.ik, study.initial_q_rad, guesses=guesses)
    assert np.abs(pol.q - seq.q).max() < 1e-10  # both meet the 1e-12 m residual
    assert np.abs(pol.v - seq.v).max() < 1e-10 * np.abs(seq.v).max()
    assert pol.iterations.max() < seq.iterations.max() + 5


def test_a_step_tolerance_never_met_still_accepts_converged_samples():
    """Steps stay above 1e-30 rad (bar an exact 0): samples run to max_iterations, accepted by residual."""
    study = load_study(EXAMPLES / "seed_circle.toml")
    arm = build_arm(study)
    path = sample_path(study.trajectory, study.payload, 16)
    plain = solve_ik(arm, path, study.ik, study.initial_q_rad)
    strict = load_study(EXAMPLES / "seed_circle.toml", {"ik.tolerance_rad": 1e-30}).ik
    j = solve_ik(arm, path, strict, study.initial_q_rad)
    assert (j.iterations == strict.max_iterations).sum() > len(j.iterations) // 2
    assert np.abs(j.q - plain.q).max() < 1e-13


def test_singular_value_ratios_are_the_svd_ones_near_the_limit():
    rng = np.random.default_rng(5)
    U, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    V, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    ratios = [1.0, 0.3, 1e-3, 3e-6, 1.5e-6, 1e-6, 5e-7, 1e-9, 0.0]
    A = np.array([U @ np.diag([2.0, 1.0, 2.0 * r]) @ V.T for r in ratios] + [np.zeros((3, 3))])
    sv = np.linalg.svd(A, compute_uv=False)
    exact = np.divide(sv[:, -1], sv[:, 0], out=np.zeros(len(A)), where=sv[:, 0] > 0)
    got = _singular_value_ratios(A)
    near = exact < 2 * SINGULAR_RATIO
    assert np.array_equal(got[near], exact[near])  # the SVD's own values decide and are reported
    assert np.allclose(got[~near], exact[~near], rtol=1e-8)


def test_damped_steps_give_nan_for_an_exactly_singular_system():
    M = np.array([[[1.0, 1.0, 0.0], [1.0, 1.0, 0.0]], [[2.0, 0.0, 1.0], [0.0, 1.0, 1.0]]])
    G = np.swapaxes(M, 1, 2) @ M  # first: A singular and r = 0; second: regular
    dq = _damped_steps(G)
    assert np.isnan(dq[0]).all()
    A, r = M[1, :, :2], M[1, :, 2]
    assert np.allclose(dq[1], np.linalg.solve(A.T @ A + (r @ r) * np.eye(2), A.T @ r), rtol=1e-14)


def test_a_near_singular_path_is_warned_naming_sample_point_and_ratio():
    """The seed circle moved out to 0.99999 of full reach: one warning names the worst sample."""
    from flexpin.analysis import analyze as analyze_full
    from flexpin.motion.ik import CONDITIONING_WARNING_RATIO

    study = load_study(
        EXAMPLES / "seed_circle.toml",
        {"trajectory.center_m": [0.599993, 0.0, 0.0], "robot.initial_q_rad": [0.0, 0.3]},
    )
    res = analyze_full(study)
    near = [w for w in res.warnings if w.startswith("near-singular path")]
    assert len(near) == 1
    assert "at sample 0, point (0.699993, 0, 0) m" in near[0]
    ratio = float(near[0].split("sigma_min / sigma_max = ")[1].split(" ")[0])
    assert 0 < ratio < CONDITIONING_WARNING_RATIO
    resonances = [w for w in res.warnings if w.startswith("resonance")]
    modes = [w.split("arm mode ")[1].split(" ")[0] for w in resonances]
    assert len(modes) == len(set(modes)) <= len(res.arm_frequencies_hz)  # one warning per mode at most
    assert any("harmonics " in w and " to " in w for w in resonances)


def test_a_well_conditioned_path_has_no_conditioning_warning():
    res = analyze(load_study(EXAMPLES / "seed_circle.toml"))
    assert not [w for w in res.warnings if "near-singular" in w]


def test_a_move_from_an_exactly_singular_start_is_refused_as_singular(tmp_path):
    """The double pendulum's link2 frame lies on joint2's axis: its Jacobian has an exact zero column, and
    at the reached start point the damped step's system (damped by the task residual, zero there) is
    singular. The refusal names the sample, as a periodic path's does, instead of failing inside numpy."""
    from flexpin.analysis import analyze as analyze_full
    from flexpin.errors import Singular

    study = tmp_path / "pendulum.toml"
    study.write_text(
        """
[robot]
urdf = "example-robot-data:double_pendulum"
end_frame = "link2"
initial_q_rad = [0.3, 0.5]
[links]
flexible = ["link1"]
[trajectory]
kind = "move"
start_m = [0.0290872, -0.029552020666133955, 0.1305336489125606]
end_m = [0.0290872, -0.056273539816368096, 0.10302014249251987]
move_s = 0.2
hold_s = 0.05
"""
    )
    with pytest.raises(Singular, match=r"sample 0: point .* m is at .*singular configuration"):
        analyze_full(load_study(study))


def test_newton_that_more_steps_do_not_help_is_not_told_to_take_more(monkeypatch):
    """When the steps past a failure do not reach the point either, the message says so and gives the
    conditioning there, not "raise ik.max_iterations" (which then does not help)."""
    from flexpin.errors import IKNotConverged
    from flexpin.motion import ik

    monkeypatch.setattr(ik, "DIAGNOSIS_STEPS", 0)  # the steps past the failure reach nothing
    study = load_study(EXAMPLES / "seed_line.toml", {"ik.max_iterations": 1, "ik.min_iterations": 0})
    with pytest.raises(IKNotConverged) as err:
        analyze(study)
    text = str(err.value)
    assert "nor in 0 more (the arm's conditioning there, sigma_min / sigma_max = " in text
    assert "raise ik.max_iterations" not in text
