"""Real descriptions a new user meets, one test per case, on example-robot-data arms not in the examples.

Unitree Z1 (a link and a joint named ``gripperStator``), Kinova Jaco 2 (continuous joints), the double
pendulum (``[0, 0]`` joint limits, continuous variant), xArm7 (a limit replaced so that it bites),
SO-100 (a point out of reach), Panda (a mimic finger on the chain), and Pinocchio's sample manipulator
built in code (no URDF at all).
"""

import numpy as np
import pinocchio as pin
import pytest

from flexpin.analysis import analyze
from flexpin.errors import FrameNotFound, RobotError, StudyError, Unreachable
from flexpin.motion.pose import arm_pose
from flexpin.robot import build_arm
from flexpin.robot.joints import angles_from_q, q_from_angles
from flexpin.study import load_study
from flexpin.study import registry as reg
from tests.helpers import aluminium_tube


@pytest.fixture(autouse=True)
def _example_robot_data():
    try:
        reg.share_dir()
    except Exception:  # noqa: BLE001 - any failure means the wheel is not usable here
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")


QUICK = """
[analysis]
method = "quasistatic"
"""


def study_file(tmp_path, robot, trajectory, extra=""):
    path = tmp_path / "study.toml"
    path.write_text(f"[robot]\n{robot}\n{aluminium_tube()}\n[trajectory]\n{trajectory}\n{QUICK}\n{extra}")
    return path


def circle_at(point, radius=0.03, normal=(0.0, 0.0, 1.0), start=(1.0, 0.0, 0.0), samples=8):
    """A circle through ``point`` (its start), centred ``radius`` away along ``-start``."""
    center = np.asarray(point) - radius * np.asarray(start)
    return (
        f'kind = "circle"\ncenter_m = {center.tolist()}\nradius_m = {radius}\nnormal = {list(normal)}\n'
        f"start_direction = {list(start)}\nspeed_cpm = 30\nsamples = {samples}"
    )


Z1 = (
    'urdf = "example-robot-data:z1"\nend_frame = "gripperStator"\n'
    "initial_q_rad = [0.0, 1.0, -1.0, 0.0, 0.0, 0.0]"
)


def test_a_name_that_is_a_link_and_a_joint_resolves_to_the_body_frame_and_says_so(tmp_path):
    """Z1: ``gripperStator`` is a fixed joint and its child link; the body frame is used, with a note."""
    path = study_file(tmp_path, Z1, circle_at([0.199094, 0.0, 0.455015], normal=(1, 0, 0), start=(0, 1, 0)))
    study = load_study(path, {"links.flexible": ["link02", "link03"]})
    arm = build_arm(study)
    frame = arm.model.frames[arm.end_frame_id]
    assert frame.name == "gripperStator" and frame.type == pin.FrameType.BODY
    assert any("names 2 frames" in n and "BODY" in n for n in arm.notes)
    res = analyze(study)
    assert any("gripperStator" in w for w in res.warnings)
    assert res.equilibrium_residual < 1e-6
    assert np.isfinite(res.max_abs_deviation_m) and res.max_abs_deviation_m > 0


KINOVA = (
    'urdf = "example-robot-data:kinova"\nend_frame = "j2s6s200_end_effector"\n'
    "initial_q_rad = [0.0, 2.9, 1.3, -2.07, 1.4, 0.0]\ngravity_m_s2 = [0.0, 0.0, -9.81]"
)


def test_continuous_joints_take_and_report_one_angle_per_joint(tmp_path):
    """Kinova: joints 1, 4, 6 are continuous (nq = 9, nv = 6); the study and the result hold 6 angles."""
    path = study_file(tmp_path, KINOVA, circle_at([-0.218394, -0.164382, 0.541445], start=(0, -1, 0)))
    study = load_study(path, {"links.flexible": ["j2s6s200_link_2", "j2s6s200_link_3"]})
    res = analyze(study)
    model = res.arm.model
    assert (model.nq, model.nv) == (9, 6)
    assert res.q_rad.shape == (8, 6)
    assert len(res.study["robot"]["initial_q_rad"]) == 6
    data = model.createData()
    for k, angles in enumerate(res.q_rad):  # the angles are the configuration the IK found
        pin.framesForwardKinematics(model, data, q_from_angles(model, angles))
        assert np.linalg.norm(data.oMf[res.arm.end_frame_id].translation - res.rigid_path_m[k]) < 1e-9
    assert abs(res.q_rad[0, 0] - 0.0) < 0.5  # an angle, not a cosine near 1
    with pytest.raises(StudyError, match=r"robot.initial_q_rad has 9 values, the arm has 6 moving joints"):
        build_arm(load_study(path, {"robot.initial_q_rad": [1.0, 0.0, 2.9, 1.3, 1.0, 0.0, 1.4, 1.0, 0.0]}))


def test_angles_round_trip_through_the_cos_sin_form():
    """double pendulum (continuous): q_from_angles and angles_from_q invert each other, unwrapped."""
    path, _ = reg.resolve_urdf("example-robot-data:double_pendulum_continuous")
    model = pin.buildModelFromUrdf(str(path))
    angles = np.array([[0.5, -2.0], [3.0, -3.0], [3.3, -3.3], [3.6, -4.0]])
    Q = np.array([q_from_angles(model, a) for a in angles])
    assert Q.shape == (4, 4) and np.allclose(Q[0], [np.cos(0.5), np.sin(0.5), np.cos(-2.0), np.sin(-2.0)])
    assert np.allclose(angles_from_q(model, Q), angles)  # unwrapped across +-pi along the samples
    assert np.allclose(angles_from_q(model, q_from_angles(model, [7.0, 0.0])), [7.0 - 2 * np.pi, 0.0])


PENDULUM = 'urdf = "example-robot-data:double_pendulum"\nend_frame = "link2"\ninitial_q_rad = [0.5, 0.5]'
PENDULUM_PATH = circle_at([0.0290872, 0.0, 0.1], radius=0.01, normal=(1, 0, 0), start=(0, 1, 0))


def test_joint_limits_rad_replaces_the_urdf_limits(tmp_path):
    """The double pendulum ships lower = upper = 0: every pose is outside them until they are replaced."""
    path = study_file(tmp_path, PENDULUM, PENDULUM_PATH)
    arm = build_arm(load_study(path))
    assert arm_pose(arm, [0.5, 0.5]).beyond_limits  # [0, 0] from the URDF
    limits = {"joint1": [-3.0, 3.0], "joint2": [-2.5, 2.5]}
    arm = build_arm(load_study(path, {"robot.joint_limits_rad": limits}))
    assert arm.model.lowerPositionLimit.tolist() == [-3.0, -2.5]
    assert arm.model.upperPositionLimit.tolist() == [3.0, 2.5]
    assert arm_pose(arm, [0.5, 0.5]).beyond_limits == ()
    assert any("joint1" in n and "[-3, 3]" in n and "[0, 0]" in n for n in arm.notes)
    with pytest.raises(FrameNotFound, match=r"robot.joint_limits_rad.joint9: unknown joint 'joint9'"):
        build_arm(load_study(path, {"robot.joint_limits_rad": {"joint9": [-1.0, 1.0]}}))
    with pytest.raises(StudyError, match=r"robot.joint_limits_rad.joint1 must be \[lower, upper\]"):
        load_study(path, {"robot.joint_limits_rad": {"joint1": [1.0, -1.0]}})


XARM = (
    'urdf = "example-robot-data:xarm7"\nend_frame = "link_eef"\n'
    "initial_q_rad = [0.0, 0.3, 0.0, 0.8, 0.0, 0.5, 0.0]"
)


def test_a_replaced_limit_is_the_one_the_ik_checks(tmp_path):
    """xArm7: a path that turns joint1 passes with the URDF limits and stops at a narrowed one."""
    arm = build_arm(
        load_study(study_file(tmp_path, XARM, 'kind = "line"\nstart_m = [0, 0, 0]\nend_m = [1, 0, 0]'))
    )
    p = arm_pose(arm, [0.0, 0.3, 0.0, 0.8, 0.0, 0.5, 0.0]).position_m
    trajectory = circle_at(p, radius=0.05, start=(0, -1, 0))
    path = study_file(tmp_path, XARM, trajectory, extra='[links]\nflexible = ["link2", "link4"]')
    ok = analyze(load_study(path))
    assert np.ptp(ok.q_rad[:, 0]) > 0.05  # joint1 turns
    narrowed = {"robot.joint_limits_rad": {"joint1": [-0.01, 0.01]}}
    with pytest.raises(Unreachable, match=r"joint 'joint1'"):
        analyze(load_study(path, narrowed))


SO100 = 'urdf = "example-robot-data:so100"\nend_frame = "gripper"\ninitial_q_rad = [0.0, 1.0, -1.0, 0.5, 0.0]'


def test_an_out_of_reach_point_says_out_of_reach_with_the_point_distance_and_reach(tmp_path):
    """SO-100: a point beyond the links' reach, and one inside it that the arm's offsets keep it from."""
    path = study_file(tmp_path, SO100, 'kind = "line"\nstart_m = [0.9, 0.0, 0.1]\nend_m = [0.9, 0.1, 0.1]')
    study = load_study(path, {"trajectory.normal": [0.0, 0.0, 1.0]})
    arm = build_arm(study)
    reach = arm_pose(arm).reach_m
    with pytest.raises(Unreachable) as far:
        analyze(study)
    text = str(far.value)
    assert "out of reach" in text and "(0.9, 0, 0.1) m" in text and f"{reach:.6g}" in text
    assert "max_iterations" not in text and "singular" not in text
    # inside the sum of the link lengths, yet behind the base where the offsets keep the arm from it
    pose = arm_pose(arm, [0.0, 1.0, -1.0, 0.5, 0.0])
    close = pose.base_m + np.array([0.0, 0.0, -0.9 * reach])
    line = {"trajectory.start_m": close.tolist(), "trajectory.end_m": (close + [0.0, 0.05, 0.0]).tolist()}
    with pytest.raises(Unreachable) as near:
        analyze(load_study(path, {**line, "trajectory.normal": [1.0, 0.0, 0.0]}))
    text = str(near.value)
    assert "out of reach" in text and "max_iterations" not in text and "singular" not in text


def test_the_off_plane_error_names_the_plane(tmp_path):
    """Double pendulum (a planar arm about x): a path off its plane x = 0.0290872 m says which plane."""
    path = study_file(
        tmp_path, PENDULUM, circle_at([0.05, 0.0, 0.1], radius=0.01, normal=(1, 0, 0), start=(0, 1, 0))
    )
    with pytest.raises(
        Unreachable,
        match=r"off the plane of the planar arm \(the plane through \(0.0290872, .*\) m "
        r"with normal \(1, 0, 0\)\)",
    ):
        analyze(load_study(path))


def test_a_mimic_joint_on_the_chain_is_refused(tmp_path):
    """Panda: finger joint 2 mimics finger joint 1; ending the chain on its finger is refused, named."""
    robot = 'urdf = "example-robot-data:panda"\nend_frame = "panda_rightfinger"'
    path = study_file(tmp_path, robot, 'kind = "line"\nstart_m = [0.3, 0, 0.5]\nend_m = [0.4, 0, 0.5]')
    with pytest.raises(RobotError, match=r"'panda_finger_joint2' mimics joint 'panda_finger_joint1'"):
        build_arm(load_study(path))


SAMPLE = """
end_frame = "effector_body"
initial_q_rad = [0.0, 0.3, 0.0, 1.2, 0.0, 0.3]
gravity_m_s2 = [0.0, 0.0, -9.81]
"""


def test_a_model_built_in_code_works_without_a_urdf(tmp_path):
    """pin.buildSampleModelManipulator: joints hang on joint frames; the beams follow model.parents."""
    model = pin.buildSampleModelManipulator()
    path = study_file(
        tmp_path, SAMPLE, 'kind = "line"\nstart_m = [0.5, -0.05, 0.9]\nend_m = [0.5, 0.05, 0.9]'
    )
    study = load_study(path, {"links.mass": "urdf", "trajectory.normal": [1.0, 0.0, 0.0]})
    assert "urdf" not in study.raw["robot"]
    arm = build_arm(study, model=model)
    assert [(b.name, b.joint_id, b.child_joint_id) for b in arm.beams] == [
        ("upperarm_body", 3, 4),
        ("lowerarm_body", 4, 5),
    ]
    for b in arm.beams:  # from the joint's origin to the child joint's placement
        assert np.allclose(
            b.end_in_joint_m - b.start_in_joint_m, model.jointPlacements[b.child_joint_id].translation
        )
    res = analyze(study, arm=model)  # a pin.Model is accepted as the arm
    assert res.equilibrium_residual < 1e-6
    assert res.max_abs_deviation_m > 0 and np.isfinite(res.max_abs_deviation_m)
    with pytest.raises(StudyError, match=r"robot.urdf is required .* unless a pinocchio.Model is given"):
        build_arm(study)
