"""Moves from rest (kinds joint, joint_file, move; JointTrajectory) against each other and physics."""

from __future__ import annotations

import json

import numpy as np
import pytest

import flexpin
from flexpin.errors import StudyError, UsageError
from flexpin.io import json_text
from flexpin.study import load_study, with_overrides
from tests.contract import contract_errors
from tests.helpers import EXAMPLES

#: A quick version of the seed arm's move: coarser output, 4 elements per link.
QUICK = {"trajectory.output_step_s": 0.002, "links.elements": 4}


@pytest.fixture(scope="module")
def seed_move():
    return load_study(EXAMPLES / "seed_move.toml")


def _write_csv(path, result, names, rows=None):
    rows = slice(None) if rows is None else rows
    header = ["t_s", *names, *(f"{n}_v" for n in names), *(f"{n}_a" for n in names)]
    table = np.column_stack(
        [result.time_s[rows], result.q_rad[rows], result.v_rad_s[rows], result.a_rad_s2[rows]]
    )
    path.write_text(
        ",".join(header) + "\n" + "\n".join(",".join(f"{x:.17g}" for x in r) for r in table) + "\n"
    )


def _task_move(end_m=(0.396, 0.159, 0.0), move_s=0.1, **more):
    """Overrides for the seed arm's straight end-point move from its first pose (kind "move")."""
    return {
        "trajectory.kind": "move",
        "trajectory.start_m": [0.496, 0.059, 0.0],
        "trajectory.end_m": list(end_m),
        "trajectory.move_s": move_s,
        "robot.initial_q_rad": [1.047, 4.703],
        **more,
    }


def test_move_result_keeps_the_contract_and_its_metrics_hold(seed_move):
    r = flexpin.analyze(with_overrides(seed_move, QUICK))
    data = json.loads(json_text(r.to_json_dict()))
    assert not contract_errors(data)
    assert data["motion"] == "move" and "settling_time_s" in data
    size = np.linalg.norm(r.deflection_m, axis=1)
    during = r.time_s <= r.move_end_s + 1e-12
    assert r.max_deflection_during_move_m == pytest.approx(size[during].max())
    assert r.residual_vibration_m == pytest.approx(size[~during].max())  # no gravity: static end is 0
    np.testing.assert_allclose(r.deviation_m, size)  # a joint motion: deviation is |deflection|
    # starts at rest and undeformed (no gravity, no payload), ends where the move says
    assert size[0] < 1e-12
    np.testing.assert_allclose(r.q_rad[-1], [1.8470321, 4.1102931], atol=1e-12)
    assert len(r.arm_frequencies_end_hz) >= 3
    assert r.arm_frequencies_end_hz[0] != pytest.approx(r.arm_frequencies_hz[0], rel=1e-3)


def test_a_move_without_a_hold_has_no_residual_vibration(seed_move):
    """No sample after the move: the residual vibration is unknown (null), not 0, like the settling time."""
    r = flexpin.analyze(with_overrides(seed_move, {**QUICK, "trajectory.hold_s": 0.0}))
    assert r.time_s[-1] == pytest.approx(r.move_end_s)
    assert r.residual_vibration_m is None and r.settling_time_s is None
    from flexpin.cli import _move_lines

    lines = _move_lines(seed_move, r)
    assert "residual vibration after it: n/a (no sample after the move)" in lines[1]
    assert "settled: n/a (no sample after the move)" in lines[2]
    data = json.loads(json_text(r.to_json_dict()))
    assert data["residual_vibration_m"] is None and not contract_errors(data)


def test_joint_file_of_a_move_gives_the_move(seed_move, tmp_path):
    move = with_overrides(seed_move, {**QUICK, "trajectory.law": "trapezoid"})
    r = flexpin.analyze(move)
    _write_csv(tmp_path / "m.csv", r, r.joint_names, rows=r.time_s <= r.move_end_s + 1e-12)  # the move
    study = tmp_path / "file.toml"
    text = (
        (EXAMPLES / "seed_move.toml")
        .read_text()
        .replace('"../robots', f'"{(EXAMPLES.parent / "robots").as_posix()}')
    )
    study.write_text(text)
    f = load_study(
        study,
        {
            "trajectory.kind": "joint_file",
            "trajectory.file": str(tmp_path / "m.csv"),
            "trajectory.hold_s": 0.25,
            **QUICK,
        },
    )
    rf = flexpin.analyze(f)
    assert rf.time_s.size == r.time_s.size
    for key in ("max_deflection_during_move_m", "residual_vibration_m", "max_abs_deflection_m"):
        assert getattr(rf, key) == pytest.approx(getattr(r, key), rel=1e-6), key
    np.testing.assert_allclose(rf.deflection_m, r.deflection_m, rtol=0, atol=1e-6 * r.max_abs_deflection_m)


def test_a_table_warns_when_it_does_not_start_or_end_at_rest(seed_move):
    """The seed move's angles every 2 ms: the spline's rates at its ends are about 1e-6 of the peak, not
    motion (they warned before); cut at mid-move, the table ends moving and the arm stops suddenly."""
    r = flexpin.analyze(with_overrides(seed_move, QUICK))
    during = r.time_s <= r.move_end_s + 1e-12
    half = r.time_s <= r.move_end_s / 2 + 1e-12
    warnings = {}
    for name, rows in (("whole", during), ("half", half)):
        motion = flexpin.JointTrajectory(r.time_s[rows], r.q_rad[rows], hold_s=0.05, output_step_s=0.002)
        warnings[name] = flexpin.analyze(with_overrides(seed_move, QUICK), motion=motion).warnings
    assert not [w for w in warnings["whole"] if "at rest" in w]
    (ends,) = [w for w in warnings["half"] if "does not end at rest" in w]
    assert "at its last row, t = 0.124 s" in ends
    # judged at the table's last row (0.25 s, at rest), not at the last output sample before it (0.24 s
    # at 30 ms output, still moving)
    coarse = flexpin.JointTrajectory(r.time_s[during], r.q_rad[during], hold_s=0.05, output_step_s=0.03)
    assert not [
        w for w in flexpin.analyze(with_overrides(seed_move, QUICK), motion=coarse).warnings if "at rest" in w
    ]
    assert not [w for w in warnings["half"] if "does not start at rest" in w]
    motion = flexpin.JointTrajectory(r.time_s[half], r.q_rad[half], hold_s=0.0, output_step_s=0.002)
    unheld = flexpin.analyze(with_overrides(seed_move, QUICK), motion=motion).warnings
    assert not [w for w in unheld if "at rest" in w]  # no hold: the analysis ends moving, nothing stops


def test_joint_trajectory_api_gives_the_joint_file(seed_move):
    move = with_overrides(seed_move, QUICK)
    r = flexpin.analyze(move)
    k = r.time_s <= r.move_end_s + 1e-12
    motion = flexpin.JointTrajectory(
        r.time_s[k], r.q_rad[k], r.v_rad_s[k], r.a_rad_s2[k], hold_s=0.25, output_step_s=0.002
    )
    ra = flexpin.analyze(move, motion=motion)
    assert ra.study["trajectory"]["kind"] == "joint_array"
    assert ra.max_deflection_during_move_m == pytest.approx(r.max_deflection_during_move_m, rel=1e-6)
    assert ra.residual_vibration_m == pytest.approx(r.residual_vibration_m, rel=1e-6)
    # a move from rest needs a method that marches it: the seed circle's periodic one is refused
    circle = load_study(EXAMPLES / "seed_circle.toml")
    with pytest.raises(UsageError, match="periodic"):
        flexpin.analyze(circle, motion=motion)


def test_task_space_move_agrees_with_its_joint_motion(seed_move):
    """A straight end-point move solved by IK, and the same joint motion given directly, agree."""
    task = with_overrides(seed_move, _task_move(move_s=0.25, **QUICK))
    rt = flexpin.analyze(task)
    np.testing.assert_allclose(rt.rigid_path_m[0], [0.496, 0.059, 0.0], atol=1e-7)
    np.testing.assert_allclose(rt.rigid_path_m[-1], [0.396, 0.159, 0.0], atol=1e-7)
    # the end point moves on the straight line, at rest at both ends
    d = rt.rigid_path_m - rt.rigid_path_m[0]
    line = np.array([-0.1, 0.1, 0.0]) / np.sqrt(0.02)
    assert np.abs(d - np.outer(d @ line, line)).max() < 1e-7
    assert np.abs(rt.v_rad_s[0]).max() < 1e-9 and np.abs(rt.v_rad_s[-1]).max() < 1e-9
    motion = flexpin.JointTrajectory(
        rt.time_s, rt.q_rad, rt.v_rad_s, rt.a_rad_s2, hold_s=0.0, output_step_s=0.002
    )
    rj = flexpin.analyze(task, motion=motion)
    np.testing.assert_allclose(rj.deflection_m, rt.deflection_m, atol=1e-6 * rt.max_abs_deflection_m)
    np.testing.assert_allclose(rj.tau_nm, rt.tau_nm, atol=1e-8)


def test_very_slow_move_is_quasi_static_and_a_held_pose_is_static(seed_move):
    slow = {
        **QUICK,
        "robot.gravity_m_s2": [0.0, -9.81, 0.0],
        "trajectory.move_s": 20.0,
        "trajectory.hold_s": 0.5,
        "trajectory.output_step_s": 0.01,
    }
    rt = flexpin.analyze(with_overrides(seed_move, slow))
    rq = flexpin.analyze(with_overrides(seed_move, {**slow, "analysis.method": "quasistatic"}))
    size = np.linalg.norm(rq.deflection_m, axis=1)
    assert size.min() > 1e-5  # gravity sags the arm all along
    err = np.linalg.norm(rt.deflection_m - rq.deflection_m, axis=1) / size
    assert err.max() < 0.01, err.max()
    # at rest at the start: the static sag exactly (the march starts in static equilibrium)
    assert err[0] < 1e-9
    # the hold at the last pose: the vibration about the static deflection is small
    assert rt.residual_vibration_m < 0.01 * size[-1]


def test_move_errors_are_clear(seed_move):
    with pytest.raises(StudyError, match="'periodic': a 'joint' motion"):
        with_overrides(seed_move, {"analysis.method": "periodic"})
    with pytest.raises(StudyError, match="analysis.cycles applies to periodic"):
        with_overrides(seed_move, {"analysis.cycles": 3})
    with pytest.raises(StudyError, match="lists 2 durations for the 1 segment"):
        with_overrides(seed_move, {"trajectory.move_s": [0.1, 0.2]})
    with pytest.raises(StudyError, match="blend_fraction"):
        with_overrides(seed_move, {"trajectory.law": "trapezoid", "trajectory.blend_fraction": 0.6})
    with pytest.raises(
        StudyError, match=r"the move of 0.0001 s \(trajectory.move_s\) spans 0.1 output steps"
    ):
        with_overrides(seed_move, {"trajectory.move_s": 1e-4})  # within one output step: nothing loads it
    with pytest.raises(StudyError, match=r"the move of 0.25 s .* spans 2.5 output steps; .* at least 8"):
        with_overrides(seed_move, {"trajectory.output_step_s": 0.1})
    with pytest.raises(StudyError, match=r"accelerates for 0.00025 s, 0.25 output steps of 0.001 s"):
        with_overrides(seed_move, {"trajectory.law": "trapezoid", "trajectory.blend_fraction": 1e-3})
    with pytest.raises(StudyError, match=r"q_start_rad has 3 joint values and trajectory.q_end_rad 2"):
        with_overrides(seed_move, {"trajectory.q_start_rad": [0, 0, 0]})
    with pytest.raises(StudyError, match=r"trajectory.q_start_rad holds no joint values"):
        with_overrides(seed_move, {"trajectory.q_start_rad": [], "trajectory.q_end_rad": []})
    with pytest.raises(StudyError, match=r"waypoints_rad pose 0 has 2 joint values and .* pose 2 1"):
        load_study(
            EXAMPLES / "seed_move.toml",
            {"trajectory.waypoints_rad": [[0, 0], [1, 1], [2]]},
            unset=("trajectory.q_start_rad", "trajectory.q_end_rad"),
        )
    with pytest.raises(StudyError, match="3 joint values, the arm has 2"):
        flexpin.analyze(
            with_overrides(
                seed_move, {"trajectory.q_start_rad": [0, 0, 0], "trajectory.q_end_rad": [1, 1, 1]}
            )
        )
    with pytest.raises(StudyError, match="settle_tolerance_m applies to a move"):
        load_study(EXAMPLES / "seed_circle.toml", {"analysis.settle_tolerance_m": 1e-4})


def test_an_output_step_too_coarse_for_the_move_is_refused_or_warned(seed_move):
    """The seed arm's move three times as far: the stiffness interpolated between samples 30 ms apart
    is off by more than the quasi-static deflection itself: refused (such moves grew to 1e44 mm with
    exit 0). The seed move at 16 ms (0.067) and 5 ms runs, warned; a task-space move is checked alike,
    by IK at the middle instants."""
    coarse = {"links.elements": 4, "trajectory.hold_s": 0.1}
    far = {**coarse, "trajectory.q_end_rad": [3.447, 2.91], "trajectory.output_step_s": 0.03}
    with pytest.raises(StudyError, match=r"output_step_s = 0.03 s is too coarse .* turn by up to 0.538 rad"):
        flexpin.analyze(with_overrides(seed_move, far))
    warned = flexpin.analyze(with_overrides(seed_move, {**coarse, "trajectory.output_step_s": 0.016}))
    assert any(
        "between two output samples" in w and "by up to 0.067 of its size" in w for w in warned.warnings
    )
    assert any("rings with a period of 1.48 output steps" in w and "entirely" in w for w in warned.warnings)
    sampled = flexpin.analyze(with_overrides(seed_move, {**coarse, "trajectory.output_step_s": 0.005}))
    assert [w for w in sampled.warnings if "rings with a period of 4.74 output steps" in w and "21%" in w]
    task = _task_move(**coarse)
    fast = flexpin.analyze(with_overrides(seed_move, {**task, "trajectory.output_step_s": 0.01}))
    assert any("turn by up to 0.0849 rad between two output samples" in w for w in fast.warnings)
    fine = flexpin.analyze(with_overrides(seed_move, {**task, "trajectory.output_step_s": 0.002}))
    assert not fine.warnings


def test_a_task_space_move_with_a_long_hold_is_the_move_with_a_short_one(seed_move):
    """The hold's IK solutions differed by an ulp, so the rest was not seen as one: every sample became
    a node, the Ritz basis came from the hold's unloaded samples and the move reported 0 mm."""
    task = _task_move((0.3, 0.3, 0.0), 0.25, **QUICK)
    short, long = (
        flexpin.analyze(with_overrides(seed_move, {**task, "trajectory.hold_s": h})) for h in (0.1, 2.0)
    )
    assert short.max_deflection_during_move_m > 1e-4
    assert long.max_deflection_during_move_m == pytest.approx(short.max_deflection_during_move_m, rel=1e-9)
    assert np.all(long.q_rad[-1] == long.q_rad[200])  # the hold: one IK solution


def test_a_task_space_move_whose_ik_fails_between_samples_says_where(seed_move, monkeypatch):
    """IK at the middle instants that fails (near a singularity between two samples) refuses the output
    step, naming the samples it lies between (not an index of the middle instants) and the cause: the
    result would be garbage (a seed move stepping over its folded singularity: 2.7e8 mm)."""
    from flexpin.analysis import pipeline
    from flexpin.errors import Singular

    solve = pipeline.solve_ik

    def failing_between(arm, path, options, initial_q, guesses=None):
        if guesses is None:
            return solve(arm, path, options, initial_q)
        raise Singular("sample 2: point (0, 0, 0) m is at (or too near) a singular configuration", 2)

    monkeypatch.setattr(pipeline, "solve_ik", failing_between)
    task = _task_move(**{"links.elements": 4, "trajectory.hold_s": 0.1, "trajectory.output_step_s": 0.01})
    with pytest.raises(StudyError, match=r"0.01 s: between output samples 2 and 3 \(at t = 0.025 s\) point"):
        flexpin.analyze(with_overrides(seed_move, task))


def test_a_continuous_joints_wrapped_angles_in_a_table_are_unwrapped(tmp_path):
    """The continuous double pendulum's joint1 moving from 3.0 to 3.4 rad, written wrapped into
    (-pi, pi] as a robot log would: the same result as unwrapped (it was interpolated straight through
    the 2 pi jump: hundreds of mm). A periodic table in which it turns is refused, naming it."""
    study = tmp_path / "dp.toml"
    study.write_text(
        """
[robot]
urdf = "example-robot-data:double_pendulum_continuous"
end_frame = "link2"
[section]
shape = "square"
area_m2 = 1e-4
[links]
flexible = ["link1"]
elements = 4
[trajectory]
kind = "joint"
q_start_rad = [3.0, 0.5]
q_end_rad = [3.4, -0.5]
move_s = 0.5
hold_s = 0.1
output_step_s = 0.002
"""
    )
    move = flexpin.analyze(load_study(study))
    during = move.time_s <= move.move_end_s + 1e-12
    t, angles = move.time_s[during], move.q_rad[during]
    assert angles[:, 0].max() > np.pi  # crosses pi
    wrapped = angles.copy()
    wrapped[:, 0] = np.angle(np.exp(1j * angles[:, 0]))
    results = []
    for name, q in (("unwrapped", angles), ("wrapped", wrapped)):
        path = tmp_path / f"{name}.csv"
        path.write_text(
            "t_s,joint1,joint2\n"
            + "".join(f"{a:.17g},{b:.17g},{c:.17g}\n" for a, b, c in zip(t, *q.T, strict=True))
        )
        keys = {"trajectory.kind": "joint_file", "trajectory.file": str(path)}
        unset = ("trajectory.q_start_rad", "trajectory.q_end_rad", "trajectory.move_s")
        results.append(flexpin.analyze(load_study(study, keys, unset=unset)))
    assert results[1].max_abs_deflection_m == pytest.approx(results[0].max_abs_deflection_m, rel=1e-9)
    assert results[0].max_abs_deflection_m == pytest.approx(
        move.max_abs_deflection_m, rel=0.05
    )  # spline: a off by h jerk at the ends
    turning = tmp_path / "turning.csv"
    rows = np.arange(32) / 32
    turning.write_text(
        "t_s,joint1,joint2\n" + "".join(f"{x},{np.angle(np.exp(2j * np.pi * x)):.17g},0\n" for x in rows)
    )
    periodic = {"trajectory.kind": "joint_file", "trajectory.file": str(turning), "trajectory.periodic": True}
    with pytest.raises(StudyError, match=r"column 'joint1', a continuous joint, turns by 0.969 turns"):
        flexpin.analyze(
            load_study(
                study,
                periodic,
                unset=(
                    "trajectory.q_start_rad",
                    "trajectory.q_end_rad",
                    "trajectory.move_s",
                    "trajectory.hold_s",
                    "trajectory.output_step_s",
                ),
            )
        )


def test_a_periodic_file_with_rounded_times_runs_and_an_uneven_one_is_refused(tmp_path):
    """12 rows a second with times to 4 decimals (steps 0.0833 and 0.0834) is uniform; a row 1 % off
    its instant is not."""
    rows = np.arange(12)
    q = np.column_stack(
        [1.0 + 0.1 * np.sin(2 * np.pi * rows / 12), 4.7 + 0.1 * np.cos(2 * np.pi * rows / 12)]
    )
    keys = {"trajectory.kind": "joint_file", "trajectory.periodic": True, "payload.kind": "tangential"}
    for name, shift, ok in (("rounded", 0.0, True), ("uneven", 0.01 / 12, False)):
        t = np.round(rows / 12, 4) + np.where(rows == 5, shift, 0.0)
        path = tmp_path / f"{name}.csv"
        path.write_text(
            "t_s,j2,j3\n" + "".join(f"{a:.4f},{b:.17g},{c:.17g}\n" for a, b, c in zip(t, *q.T, strict=True))
        )
        if ok:
            study = load_study(EXAMPLES / "seed_circle.toml", {**keys, "trajectory.file": str(path)})
            assert study.trajectory.period_s == pytest.approx(1.0, rel=1e-4)
        else:
            with pytest.raises(StudyError, match="must be sampled uniformly"):
                load_study(EXAMPLES / "seed_circle.toml", {**keys, "trajectory.file": str(path)})


def test_joint_file_columns_and_limits_are_checked(seed_move, tmp_path):
    base = {"trajectory.kind": "joint_file", "trajectory.file": str(tmp_path / "m.csv"), **QUICK}
    (tmp_path / "m.csv").write_text("t_s,j2,jX\n0,1,2\n0.1,1.1,2.1\n")
    with pytest.raises(StudyError, match=r"column 'jX' names no moving joint"):
        flexpin.analyze(with_overrides(seed_move, base))
    (tmp_path / "m.csv").write_text("t_s,J2,j3\n0,1,2\n0.1,1.1,2.1\n")
    with pytest.raises(StudyError, match=r"column 'J2' names no moving joint .*; did you mean 'j2'\?"):
        flexpin.analyze(with_overrides(seed_move, base))
    (tmp_path / "m.csv").write_text("t_s,j2\n0,1\n0.1,1.1\n")
    with pytest.raises(StudyError, match=r"no column for joint 'j3'"):
        flexpin.analyze(with_overrides(seed_move, base))
    (tmp_path / "m.csv").write_text("t_s,j2,j3\n0,1,2\n0.1,1.1,2.1\n0.2,1.2,2.2\n")
    (tmp_path / "p.csv").write_text("t_s,j2,j3\n" + "".join(f"{k / 10},{1 + k / 10},2\n" for k in range(6)))
    periodic = {
        "trajectory.kind": "joint_file",
        "trajectory.file": str(tmp_path / "p.csv"),
        "trajectory.periodic": True,
    }
    with pytest.raises(StudyError, match=r"p.csv: a periodic joint file, but column 'j2' steps by 0.5 from"):
        load_study(EXAMPLES / "seed_circle.toml", periodic)  # a ramp: not one period of a cycle
    limited = {**base, "robot.joint_limits_rad": {"j3": [0.0, 2.15]}}
    with pytest.raises(StudyError, match=r"m.csv, line 4, column 'j3': 2.2 is beyond the joint's limit"):
        flexpin.analyze(with_overrides(seed_move, limited))


def test_periodic_joint_file_runs_the_periodic_solver(tmp_path):
    """One period of the seed circle's joint motion, as a periodic joint file, gives the circle's error."""
    circle = load_study(EXAMPLES / "seed_circle.toml", {"links.elements": 4})
    rc = flexpin.analyze(circle)
    _write_csv(tmp_path / "c.csv", rc, rc.joint_names)
    rf = flexpin.analyze(
        with_overrides(
            circle,
            {
                "trajectory.kind": "joint_file",
                "trajectory.file": str(tmp_path / "c.csv"),
                "trajectory.periodic": True,
                "payload.kind": "tangential",
            },
        )
    )
    assert rf.motion == "periodic" and rf.time_s.size == rc.time_s.size
    assert rf.study["trajectory"]["speed_cpm"] == pytest.approx(600.0)
    assert rf.max_abs_deflection_m == pytest.approx(rc.max_abs_deflection_m, rel=1e-3)
    np.testing.assert_allclose(rf.tau_nm, rc.tau_nm, rtol=0, atol=1e-6 * np.abs(rc.tau_nm).max())


def test_trapezoid_move_converges_at_second_order_in_the_output_step(seed_move):
    """The trapezoid's acceleration steps (at 50, 200 and 250 ms, on every grid here) take the mean of
    both sides: the deflection at the common instants converges at second order in the output step
    (the difference shrinks 3.8 times a halving; with one side's value, 2.1 times, first order)."""
    base = {"trajectory.law": "trapezoid", "trajectory.blend_fraction": 0.2, "links.elements": 4}
    runs = {
        k: flexpin.analyze(
            with_overrides(
                seed_move, {**base, "trajectory.output_step_s": 0.002 / k, "trajectory.hold_s": 0.1}
            )
        ).deflection_m[::k]
        for k in (1, 2, 4)
    }
    n = min(len(d) for d in runs.values())
    coarse, fine = (float(np.abs(runs[k][:n] - runs[2 * k][:n]).max()) for k in (1, 2))
    assert coarse / fine > 3.2, (coarse, fine)


@pytest.mark.slow
def test_fast_move_converges_in_elements_and_time_step(seed_move):
    """The seed arm's fast moves: < 0.5 % change when the elements double and when the step halves."""
    for law in ("quintic", "trapezoid"):
        base = with_overrides(seed_move, {"trajectory.law": law})
        r0 = flexpin.analyze(base)
        h = (r0.time_s[1] - r0.time_s[0]) / (r0.steps / r0.time_s.size)
        r_el = flexpin.analyze(with_overrides(base, {"links.elements": 16}))
        r_dt = flexpin.analyze(with_overrides(base, {"analysis.time_step_s": h / 2}))
        for r in (r_el, r_dt):
            for key in ("max_deflection_during_move_m", "residual_vibration_m"):
                assert getattr(r, key) == pytest.approx(getattr(r0, key), rel=5e-3), (law, key)


def test_held_pose_with_a_payload_body_under_gravity_is_the_static_deflection(seed_move):
    """No motion, a 2 kg body at the end under gravity: the arm stays in its static sag (1 %)."""
    held = {
        **QUICK,
        "robot.gravity_m_s2": [0.0, -9.81, 0.0],
        "trajectory.q_end_rad": [1.0470321, 4.7102931],
        "trajectory.move_s": 0.05,
        "trajectory.hold_s": 0.1,
        "payload.mass_kg": 2.0,
    }
    rt = flexpin.analyze(with_overrides(seed_move, held))
    rq = flexpin.analyze(with_overrides(seed_move, {**held, "analysis.method": "quasistatic"}))
    sag = np.linalg.norm(rq.deflection_m, axis=1)
    assert sag.min() > 1e-4 and np.ptp(sag) < 1e-12  # the static sag, the same at every instant
    np.testing.assert_allclose(rt.deflection_m, rq.deflection_m, rtol=0, atol=0.01 * sag.max())
    np.testing.assert_allclose(rt.static_end_deflection_m, rq.deflection_m[-1], rtol=1e-9)
    assert rt.residual_vibration_m < 0.01 * sag.max() and rt.settling_time_s == 0.0
    assert rt.equilibrium_residual < 1e-8


def test_a_link_spinning_at_a_constant_rate_keeps_its_balance_and_is_told_it_starts_moving():
    """Joints that carry forces but no moments: the residuals are measured against force x size."""
    study = load_study(
        EXAMPLES / "spinup" / "beam8_w6.toml", {"trajectory.output_step_s": 0.01, "links.elements": 4}
    )
    t = np.linspace(0.0, 0.5, 51)  # (at 20 ms the stiffness between the samples would not hold: refused)
    motion = flexpin.JointTrajectory(
        t, (6.0 * t)[:, None], np.full((51, 1), 6.0), np.zeros((51, 1)), hold_s=0.0, output_step_s=0.01
    )
    r = flexpin.analyze(study, motion=motion)
    assert r.equilibrium_residual < 1e-8
    assert any("does not start at rest" in w for w in r.warnings)
