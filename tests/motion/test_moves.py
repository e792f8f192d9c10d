"""The move laws, joint tables and their interpolation (motion.moves, study.joint_file)."""

from __future__ import annotations

import numpy as np
import pytest

from flexpin.errors import StudyError, UsageError
from flexpin.motion.moves import JointTrajectory, _TableMotion, law
from flexpin.study.joint_file import parse_joint_file
from flexpin.study.spec import JointTable


@pytest.mark.parametrize(
    "name,b", [("quintic", 0.25), ("trapezoid", 0.25), ("trapezoid", 0.1), ("trapezoid", 0.5)]
)
def test_law_rates_are_the_exact_derivatives(name, b):
    u = np.linspace(0.003, 0.997, 400)
    h = 1e-6
    s, ds, dds = law(name, u, b)
    sp, dsp, _ = law(name, u + h, b)
    sm, dsm, _ = law(name, u - h, b)
    np.testing.assert_allclose(ds, (sp - sm) / (2 * h), atol=1e-7)
    near_kink = (
        np.min(np.abs(u[:, None] - np.array([b, 1 - b])[None]), axis=1) < 2 * h
        if name == "trapezoid"
        else np.zeros(u.size, bool)
    )
    np.testing.assert_allclose(dds[~near_kink], ((dsp - dsm) / (2 * h))[~near_kink], atol=1e-5)


@pytest.mark.parametrize("name", ["quintic", "trapezoid"])
def test_law_goes_rest_to_rest(name):
    s, ds, _ = law(name, np.array([0.0, 1.0]), 0.25)
    np.testing.assert_allclose(s, [0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(ds, [0.0, 0.0], atol=1e-15)
    # the trapezoid cruises at V = 1 / (1 - b) and reaches it at u = b
    if name == "trapezoid":
        _, ds_mid, _ = law(name, np.array([0.25, 0.5]), 0.25)
        np.testing.assert_allclose(ds_mid, [1 / 0.75, 1 / 0.75])


@pytest.mark.parametrize("b", [0.25, 0.1, 0.5])
def test_trapezoid_acceleration_at_its_steps_is_the_mean_of_both_sides(b):
    """At u = b and 1 - b (and within rounding of them) s'' is the mean of its two sides; elsewhere exact."""
    V = 1 / (1 - b)
    u = np.array([b, 1 - b, b * (1 + 1e-12), b - 1e-3, b + 1e-3, 1 - b + 1e-3])
    _, ds, dds = law("trapezoid", u, b)
    if b == 0.5:  # one step, from V / b to -V / b
        np.testing.assert_allclose(dds[:3], [0.0, 0.0, 0.0], atol=1e-12)
    else:
        np.testing.assert_allclose(dds[:3], [V / (2 * b), -V / (2 * b), V / (2 * b)], rtol=1e-15)
        np.testing.assert_allclose(dds[3:], [V / b, 0.0, -V / b], rtol=1e-15)
    np.testing.assert_allclose(ds[:2], [V, V], rtol=1e-12)  # the rate is continuous there


def test_a_segment_end_of_a_waypoint_move_has_the_mean_acceleration():
    """Where a trapezoid segment ends and the next (or the hold) begins, a is the mean of both sides."""
    from flexpin.motion.moves import _law_angles
    from flexpin.study.spec import MoveSpec

    move = MoveSpec("trapezoid", 0.25, (0.5, 1.0), 0.5, 1e-3, poses_rad=np.array([[0.0], [1.0], [3.0]]))
    t = np.array([0.5, 0.5 + 1e-17, 1.5 - 1e-16, 1.5, 0.25 + 1e-3])
    _, v, a = _law_angles(move, t)
    A1, A2 = (1 / 0.75) / 0.25 * 1.0 / 0.5**2, (1 / 0.75) / 0.25 * 2.0 / 1.0**2  # V / b * step / d^2
    np.testing.assert_allclose(a[:, 0], [(A2 - A1) / 2, (A2 - A1) / 2, -A2 / 2, -A2 / 2, 0.0], atol=1e-12)
    np.testing.assert_allclose(v[[0, 3], 0], [0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("name", ["quintic", "trapezoid"])
def test_a_waypoint_move_passes_its_poses_at_the_sample_instants(name):
    """Segments of 0.1 and 0.2 s sampled every 1 ms: the sample at 0.1 s (k * 0.001, rounded) is the
    middle pose, with the mean of both segments' accelerations; the path has no jump anywhere.
    (Segment starts taken as end - duration rounded past the sample: it fell in no segment and took the
    last pose, a 0.11 m jump of the end point.)"""
    from flexpin.motion.moves import _law_angles
    from flexpin.study.spec import MoveSpec

    poses = np.array([[1.0, 4.7], [1.8, 4.1], [1.4, 4.4]])
    move = MoveSpec(name, 0.25, (0.1, 0.2), 0.1, 1e-3, poses_rad=poses)
    t = np.arange(401) * 1e-3
    q, _, a = _law_angles(move, t)
    np.testing.assert_allclose(q[100], poses[1], atol=1e-12)
    assert np.abs(np.diff(q, axis=0)).max() < 0.02
    if name == "trapezoid":
        V = 1 / 0.75 / 0.25
        sides = (-V * (poses[1] - poses[0]) / 0.1**2, V * (poses[2] - poses[1]) / 0.2**2)
        np.testing.assert_allclose(a[100], (sides[0] + sides[1]) / 2, rtol=1e-12)


def _smooth(t):
    w = 2 * np.pi * 1.3
    q = np.stack([0.4 * np.sin(w * t) + 0.1 * t**2, 0.2 * np.cos(0.5 * w * t)], axis=1)
    v = np.stack([0.4 * w * np.cos(w * t) + 0.2 * t, -0.1 * w * np.sin(0.5 * w * t)], axis=1)
    a = np.stack([-0.4 * w**2 * np.sin(w * t) + 0.2, -0.05 * w**2 * np.cos(0.5 * w * t)], axis=1)
    return q, v, a


def test_spline_of_a_sampled_smooth_motion_reproduces_its_rates():
    """Without rate columns: the C2 spline's v to ~1e-6 and a to ~1e-3 of their size at a 1 ms spacing."""
    t = np.arange(0, 1.0001, 1e-3)
    q, v, a = _smooth(t)
    motion = _TableMotion(JointTable("f", ("a", "b"), t, q), np.array([0, 1]), periodic=False)
    tm = np.linspace(0.05, 0.95, 301) + 3e-4  # between the rows, away from the free ends
    qs, vs, as_ = motion.at(tm)
    q_ref, v_ref, a_ref = _smooth(tm)
    assert np.abs(qs - q_ref).max() < 1e-9
    assert np.abs(vs - v_ref).max() < 1e-6 * np.abs(v_ref).max()
    assert np.abs(as_ - a_ref).max() < 1e-3 * np.abs(a_ref).max()


def test_rate_columns_are_kept_exactly_at_the_rows():
    t = np.arange(0, 0.5, 0.01)
    q, v, a = _smooth(t)
    motion = _TableMotion(JointTable("f", ("a", "b"), t, q, v, a), np.array([0, 1]), periodic=False)
    qs, vs, as_ = motion.at(t)
    np.testing.assert_allclose(qs, q, atol=1e-12)
    np.testing.assert_allclose(vs, v, atol=1e-10)
    np.testing.assert_allclose(as_, a, atol=1e-8)
    # after the last row the last pose is held at rest
    q_after, v_after, a_after = motion.at(np.array([t[-1] + 0.1]))
    np.testing.assert_allclose(q_after[0], q[-1], atol=1e-12)
    assert not v_after.any() and not a_after.any()


def _csv(rows, header="t_s,j2,j3"):
    return (header + "\n" + "\n".join(",".join(str(x) for x in r) for r in rows) + "\n").encode()


def test_joint_file_parses_names_rates_and_lines():
    data = b"# a comment\nt_s,j2,j3,j2_v,j3_v\n0,1,2,0,0\n\n0.1,1.1,2.1,0.5,0.5\n"
    table = parse_joint_file(data, "m.csv")
    assert table.names == ("j2", "j3")
    assert table.v is not None and table.a is None
    assert table.lines == (3, 5)


@pytest.mark.parametrize(
    "data,words",
    [
        (_csv([[0, 1, 2], [0.1, 1, 2], [0.1, 1, 2]]), ["line 4", "'t_s'", "repeats"]),
        (_csv([[0, 1, 2], [0.2, 1, 2], [0.1, 1, 2]]), ["line 4", "is before"]),
        (_csv([[0, 1, 2], [0.1, "nan", 2]]), ["line 3", "'j2'", "finite"]),
        (_csv([[0, 1, 2], [0.1, "x", 2]]), ["line 3", "'j2'", "not a number"]),
        (_csv([[0, 1, 2], [0.1, 1]]), ["line 3", "2 values"]),
        (_csv([[0, 1]], header="time,j2"), ["'t_s'"]),
        (_csv([[0, 1, 2, 0]], header="t_s,j2,j3,j2_v"), ["every joint or none"]),
        (b"\xff\xfe", ["UTF-8"]),
        # numbers float() takes but a CSV does not write; values beyond what a study accepts
        (_csv([[0, 1, 2], [0.1, "1_0", 2]]), ["line 3", "'j2'", "'1_0' is not a plain decimal number"]),
        (_csv([[0, 1, 2], [0.1, "\uff11.5", 2]]), ["line 3", "not a plain decimal number"]),
        (_csv([[0, 1, 2], [0.1, 1e300, 2]]), ["line 3", "'j2': 1e+300 is outside [-1000, 1000] rad"]),
        (_csv([[0, 1, 2, 0, 0], [0.1, 1, 2, 0, 2e6]], header="t_s,j2,j3,j2_v,j3_v"), ["'j3_v'", "[-1e+06"]),
        (_csv([[0, 1, 2], [1e-300, 1, 2]]), ["line 3", "'t_s'", "1e-07 s apart"]),
        (_csv([[0, 1, 2], [2e5, 1, 2]]), ["line 3", "'t_s': 200000 is outside [0, 100000] s"]),
    ],
)
def test_bad_joint_files_name_file_line_and_column(data, words):
    with pytest.raises(StudyError) as err:
        parse_joint_file(data, "m.csv")
    text = str(err.value)
    assert "m.csv" in text
    for w in words:
        assert w in text, text


@pytest.mark.parametrize(
    "kwargs,words",
    [
        ({"time_s": [0, 1], "q": [[0, 0], [np.nan, 0]]}, "non-finite"),
        ({"time_s": [0, 0], "q": [[0, 0], [0, 0]]}, "strictly increase"),
        ({"time_s": [1, 2], "q": [[0, 0], [0, 0]]}, "start at 0"),
        ({"time_s": [0, 1], "q": [0, 0]}, "(n=2"),
        ({"time_s": [0, 1], "q": [[0, 0], [0, 0]], "a": [[0, 0], [0, 0]]}, "needs v"),
        ({"time_s": [0, 1], "q": [[0, 0], [0, 0]], "hold_s": -1.0}, "hold_s"),
        ({"time_s": None, "q": None}, "time_s must be an array of numbers, got None"),
        (
            {"time_s": [0, 1e-9, 1], "q": [[0, 0]] * 3},
            "row 1 at 1.0000000000000001e-09 s: rows at least 1e-07",
        ),
        (
            {"time_s": [0, 1], "q": [[0, 0], [1e300, 0]]},
            r"q\[1, 0\] = 1e\+300 is outside \[-1000, 1000\] rad",
        ),
        (
            {"time_s": [0, 1], "q": [[0, 0], [0, 0]], "names": "j2j3"},
            "names must be a sequence of joint names",
        ),
        ({"time_s": [0, 1], "q": [[0, 0], [0, 0]], "names": ("j2", "j2")}, "names a joint twice"),
        ({"time_s": [0, 1], "q": [[1j, 0], [0, 0]]}, "q must be an array of real numbers"),
    ],
)
def test_joint_trajectory_refuses_bad_arrays(kwargs, words):
    with pytest.raises(UsageError, match=words.replace("(", r"\(")):
        JointTrajectory(**kwargs)


def test_a_table_shorter_than_8_output_steps_is_refused(tmp_path):
    """A 4 ms table at 5 ms output reported 0.00048 mm (and 2.5 mm at 0.1 ms): refused as a move's
    segment is, from a file and from arrays alike."""
    import flexpin
    from flexpin.study import load_study
    from tests.helpers import EXAMPLES

    t = np.linspace(0.0, 0.004, 41)
    q = np.column_stack([1.0 + 10 * t, 4.7 - 10 * t])
    study = load_study(EXAMPLES / "seed_move.toml")
    with pytest.raises(UsageError, match=r"motion of 0.004 s spans 0.8 output steps of 0.005 s"):
        flexpin.analyze(study, motion=JointTrajectory(t, q, output_step_s=0.005))
    (tmp_path / "m.csv").write_text(
        "t_s,j2,j3\n" + "".join(f"{a:.17g},{b:.17g},{c:.17g}\n" for a, b, c in zip(t, *q.T, strict=True))
    )
    keys = {"trajectory.kind": "joint_file", "trajectory.file": str(tmp_path / "m.csv")}
    MOVE_KEYS = ("trajectory.q_start_rad", "trajectory.q_end_rad", "trajectory.law", "trajectory.move_s")
    with pytest.raises(
        StudyError, match=r"output_step_s: the table's motion of 0.004 s spans 4 output steps"
    ):
        load_study(EXAMPLES / "seed_move.toml", keys, unset=MOVE_KEYS)
    # rows 1e-7 s apart as decimals write them (0.1000001 - 0.1 rounds below 1e-7): accepted
    table = parse_joint_file(_csv([[0, 1, 2], [0.1, 1, 2], ["0.1000001", 1, 2]]), "m.csv")
    assert table.time_s[-1] == 0.1000001


def test_joint_trajectory_columns_must_be_the_arms_joints():
    """The seed arm has 2 moving joints: one column, three, or rates of the wrong width are refused
    (too few raised IndexError, too many were silently dropped)."""
    from flexpin.robot import build_arm
    from flexpin.study import load_study
    from tests.helpers import EXAMPLES

    arm = build_arm(load_study(EXAMPLES / "seed_move.toml"))
    t = np.linspace(0.0, 0.1, 11)
    q = np.column_stack([1.0 + t, 4.7 - t])
    JointTrajectory(t, q).table(arm)  # the arm's joints: accepted
    for bad, words in [
        (JointTrajectory(t, q[:, :1]), "q has 1 columns for the 2 moving joints (j2, j3)"),
        (JointTrajectory(t, np.column_stack([q, t])), "q has 3 columns for the 2 moving joints"),
        (JointTrajectory(t, q, v=np.ones((11, 3))), "v has 3 columns for the 2 joints of q"),
        (JointTrajectory(t, q, names=("j2",)), "q has 2 columns for the 1 names"),
    ]:
        with pytest.raises(UsageError, match=words.replace("(", r"\(").replace(")", r"\)")):
            bad.table(arm)


def test_a_periodic_table_must_wrap_from_its_last_row_to_its_first():
    from flexpin.study.joint_file import wrap_problem

    t = np.arange(64) / 64
    cycle = np.column_stack([np.sin(2 * np.pi * t), 0.3 * np.cos(2 * np.pi * t)])
    assert wrap_problem(cycle, ("a", "b")) == ""
    move = np.column_stack([t, 0.5 * t])  # a ramp: 1/64 a row, back by 63/64 at the wrap
    assert "column 'a' steps by 0.9844 from the last row back to the first" in wrap_problem(move, ("a", "b"))
    closed = np.vstack([cycle, cycle[:1]])  # the first row repeated at the end: a halt at the wrap
    assert "last row repeats its first" in wrap_problem(closed, ("a", "b"))
    t65 = np.arange(65) / 64  # the same, written as sin(2 pi t) at t = 1: -2.4e-16, not 0
    closing = np.column_stack([np.sin(2 * np.pi * t65), 0.3 * np.cos(2 * np.pi * t65)])
    assert closing[-1, 0] != closing[0, 0] and "last row repeats its first" in wrap_problem(
        closing, ("a", "b")
    )
    still = np.vstack([np.zeros((3, 2)), cycle, np.zeros((3, 2))])  # at rest about the wrap: a cycle
    assert wrap_problem(still, ("a", "b")) == ""
    u = np.arange(64) / 64  # a dwell ending at the wrap: still over u in [0.75, 1), moving from u = 0 on
    dwell = np.where(u < 0.75, 1 - np.cos(2 * np.pi * u / 0.75), 0.0)[:, None] * [1.0, 0.5]
    assert dwell[-1].tolist() == dwell[0].tolist() and wrap_problem(dwell, ("a", "b")) == ""


def test_configurations_of_an_arm_with_continuous_joints_are_taken_without_names(tmp_path):
    """The continuous double pendulum: nq = 4 values (cos, sin a joint) or nv = 2 angles a row."""
    from flexpin.robot import build_arm
    from flexpin.study import load_study

    study = tmp_path / "dp.toml"
    study.write_text(
        '[robot]\nurdf = "example-robot-data:double_pendulum_continuous"\nend_frame = "link2"\n'
        '[links]\nflexible = ["link1"]\n'
        '[trajectory]\nkind = "joint"\nq_start_rad = [0, 0]\nq_end_rad = [1, 1]\n'
    )
    arm = build_arm(load_study(study))
    t = np.linspace(0.0, 0.1, 11)
    angles = np.column_stack([3.0 + t, 0.5 - t])
    configs = np.column_stack(
        [np.cos(angles[:, 0]), np.sin(angles[:, 0]), np.cos(angles[:, 1]), np.sin(angles[:, 1])]
    )
    np.testing.assert_allclose(JointTrajectory(t, configs).table(arm).q, angles, atol=1e-12)
    named = JointTrajectory(t, configs, names=("joint1", "joint2"))
    with pytest.raises(UsageError, match=r"4 columns are Pinocchio configurations: give them without names"):
        named.table(arm)
