"""Real arms, rigid side: UR5 and Panda (example-robot-data) torques against pin.rnea called directly,
FK(IK) with the orientation held, finite-difference rates of a redundant arm, posture, joint limits."""

import numpy as np
import pinocchio as pin
import pytest

from flexpin.analysis import analyze_rigid as analyze
from flexpin.errors import RobotError, Singular, StudyError, Unreachable
from flexpin.motion.ik import solve_ik
from flexpin.motion.path import TaskPath, sample_path
from flexpin.motion.task import posture_rows
from flexpin.robot import build_arm
from flexpin.study import load_study
from flexpin.study import registry as reg
from tests.helpers import DATA, EXAMPLES, three_link_study

ARMS = {"ur5_line": (), "panda_circle": ("panda_finger_joint1", "panda_finger_joint2")}


def direct_model(study, locked):
    """The robot as Pinocchio builds it from the untouched URDF, fingers locked at zero."""
    model = pin.buildModelFromUrdf(str(study.urdf_path))
    if locked:
        model = pin.buildReducedModel(model, [model.getJointId(j) for j in locked], pin.neutral(model))
    model.gravity = pin.Motion(np.array(study.gravity_m_s2), np.zeros(3))
    return model


@pytest.mark.parametrize("case", list(ARMS))
def test_rigid_torques_equal_rnea_called_directly(case):
    """tau = rnea(q, v, a) - J^T [F; M], J the end frame's LOCAL_WORLD_ALIGNED Jacobian (URDF inertias)."""
    study = load_study(EXAMPLES / f"{case}.toml", {"links.mass": "urdf"})
    res = analyze(study)
    model = direct_model(study, ARMS[case])
    data = model.createData()
    fid = model.getFrameId(study.end_frame)
    for k in range(res.time_s.size):
        q, v, a = res.q_rad[k], res.v_rad_s[k], res.a_rad_s2[k]
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        w = np.concatenate([res.path.payload_force_n[k], res.path.payload_moment_nm[k]])
        tau = pin.rnea(model, data, q, v, a) - J.T @ w
        assert np.abs(tau - res.tau_nm[k]).max() < 1e-9 * np.abs(tau).max()
    assert np.abs(res.tau_nm).max() > 1.0  # gravity and payload load the arm


@pytest.mark.parametrize("case", list(ARMS))
def test_fk_of_ik_holds_position_and_orientation(case):
    res = analyze(load_study(EXAMPLES / f"{case}.toml"))
    arm, path = res.arm, res.path
    data = arm.model.createData()
    R_held = path.rotation_world
    if R_held is None:
        pin.framesForwardKinematics(arm.model, data, np.array(res.study["robot"]["initial_q_rad"]))
        R_held = data.oMf[arm.end_frame_id].rotation.copy()
    for k, q in enumerate(res.q_rad):
        pin.framesForwardKinematics(arm.model, data, q)
        oMf = data.oMf[arm.end_frame_id]
        assert np.linalg.norm(oMf.translation - path.position_m[k]) < 1e-10
        assert np.linalg.norm(pin.log3(R_held.T @ oMf.rotation)) < 1e-10
    assert res.arm.frozen_joints == ARMS[case]


@pytest.mark.parametrize("case", list(ARMS))
def test_rates_are_the_time_derivatives_of_q(case):
    """Central differences of q(t) and v(t) match v and a: O(h^2) = 1e-5 relative at 1200 samples."""
    study = load_study(EXAMPLES / f"{case}.toml")
    arm = build_arm(study)
    n = 1200
    path = sample_path(study.trajectory, study.payload, n)
    j = solve_ik(arm, path, study.ik, study.initial_q_rad)
    h = path.period_s / n
    v_fd = (np.roll(j.q, -1, 0) - np.roll(j.q, 1, 0)) / (2 * h)
    a_fd = (np.roll(j.v, -1, 0) - np.roll(j.v, 1, 0)) / (2 * h)
    assert np.abs(v_fd - j.v).max() < 1e-4 * np.abs(j.v).max()
    assert np.abs(a_fd - j.a).max() < 1e-4 * np.abs(j.a).max()


def twice(path):
    """The same task path over two periods."""
    t = np.concatenate([path.time_s, path.time_s + path.period_s])
    fields = [np.vstack([x, x]) for x in (path.position_m, path.velocity_m_s, path.acceleration_m_s2)]
    loads = [
        np.vstack([x, x]) for x in (path.payload_force_n, path.payload_moment_nm, path.deviation_direction)
    ]
    return TaskPath(path.kind, t, path.period_s, *fields, *loads, path.orientation, path.rotation_world)


def test_redundant_posture_keeps_null_space_coordinates_and_periodicity():
    """Panda (7 joints, 6 task rows): Z (q - q0) = 0 at every sample and q after one period = q(0)."""
    study = load_study(EXAMPLES / "panda_circle.toml")
    arm = build_arm(study)
    path = twice(sample_path(study.trajectory, study.payload, 24))
    j = solve_ik(arm, path, study.ik, study.initial_q_rad)
    q0 = np.array(study.initial_q_rad)
    data = arm.model.createData()
    J0 = pin.computeFrameJacobian(arm.model, data, q0, arm.end_frame_id, pin.LOCAL_WORLD_ALIGNED)
    Z = posture_rows(J0)
    assert Z.shape == (1, 7)
    assert np.abs((j.q - q0) @ Z.T).max() < 1e-10
    assert np.abs(j.q[24:] - j.q[:24]).max() < 1e-10
    assert np.abs(j.q - q0).max() > 0.1  # the arm does move


def test_planar_redundant_arm_posture(tmp_path):
    res = analyze(load_study(three_link_study(tmp_path)))
    q0 = np.array(res.study["robot"]["initial_q_rad"])
    data = res.arm.model.createData()
    J0 = pin.computeFrameJacobian(res.arm.model, data, q0, res.arm.end_frame_id, pin.LOCAL_WORLD_ALIGNED)
    Z = posture_rows(J0[:2])
    assert np.abs((res.q_rad - q0) @ Z.T).max() < 1e-10


def test_joint_limit_error_names_joint_sample_and_limit(tmp_path):
    text = (DATA / "three_link.urdf").read_text()
    narrow = text.replace('lower="-6.3" upper="6.3"', 'lower="-1.0" upper="0.3"', 1)
    assert narrow != text
    urdf = tmp_path / "narrow.urdf"
    urdf.write_text(narrow)
    free = analyze(load_study(three_link_study(tmp_path)))
    first = int(np.argmax((free.q_rad[:, 0] > 0.3 + 1e-9) | (free.q_rad[:, 0] < -1.0 - 1e-9)))
    assert free.q_rad[first, 0] > 0.3  # the path does need q1 beyond 0.3 rad
    study = load_study(three_link_study(tmp_path), {"robot.urdf": str(urdf)})
    with pytest.raises(Unreachable, match=r"joint 'q1' at [0-9.]+ rad, beyond its limit \[-1, 0\.3\]") as err:
        analyze(study)
    assert err.value.sample == first and f"sample {first}:" in str(err.value)


def test_fixed_orientation_needs_enough_joints(seed_files):
    with pytest.raises(Singular, match="3 rows .* only 2 joints"):
        analyze(load_study(seed_files["circle"], {"trajectory.orientation": "fixed"}))


def test_fixed_orientation_on_a_planar_redundant_arm(tmp_path):
    """3R planar arm, 3 task rows (x, y, angle): the tool angle stays at its initial value."""
    res = analyze(load_study(three_link_study(tmp_path), {"trajectory.orientation": "fixed"}))
    assert np.abs(res.rigid_path_m - res.path.position_m).max() < 1e-10
    assert np.ptp(res.q_rad.sum(axis=1)) < 1e-10
    assert abs(res.q_rad[0].sum() - 1.9) < 1e-10


def test_orientation_rpy_needs_fixed(seed_files):
    with pytest.raises(StudyError, match="orientation_rpy_rad needs"):
        load_study(seed_files["circle"], {"trajectory.orientation_rpy_rad": [0.0, 0.0, 1.0]})


def test_registry_names_and_hints(monkeypatch):
    urdf, share = reg.resolve_urdf("example-robot-data:ur5")
    assert urdf.name == "ur5_robot.urdf" and (share / "example-robot-data" / "robots").is_dir()
    with pytest.raises(RobotError, match="did you mean example-robot-data:panda"):
        reg.resolve_urdf("example-robot-data:pandas")
    from importlib import metadata

    def missing(name):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(metadata, "distribution", missing)
    with pytest.raises(StudyError, match="pip install example-robot-data"):
        load_study(EXAMPLES / "ur5_line.toml")


def test_panda_links_and_frame_overrides():
    """Zero-length links stay rigid; from_frame/to_frame set the segment between two frames of a body."""
    study = load_study(
        EXAMPLES / "panda_circle.toml",
        {
            "links.flexible": ["panda_link2", "panda_link4", "panda_link7"],
            "links.panda_link7.from_frame": "panda_link8",
            "links.panda_link7.to_frame": "panda_hand_tcp",
        },
    )
    arm = build_arm(study)
    assert arm.rigid_links == ("panda_link1", "panda_link5")
    model = pin.buildModelFromUrdf(str(study.urdf_path))
    a = model.frames[model.getFrameId("panda_link8")].placement.translation
    b = model.frames[model.getFrameId("panda_hand_tcp")].placement.translation
    beam = arm.beams[-1]
    assert beam.name == "panda_link7"
    assert np.allclose(beam.start_in_joint_m, a) and np.allclose(beam.end_in_joint_m, b)
    assert abs(beam.length_m - np.linalg.norm(b - a)) < 1e-12 and beam.length_m > 0.1
    assert np.allclose(beam.rotation_beam_in_joint[:, 0], (b - a) / np.linalg.norm(b - a))
    with pytest.raises(StudyError, match="not on the body"):
        build_arm(load_study(EXAMPLES / "panda_circle.toml", {"links.panda_link4.to_frame": "panda_hand"}))


@pytest.mark.parametrize("case", list(ARMS))
@pytest.mark.parametrize("mode", ["urdf", "section"])
def test_arm_from_a_user_pin_model_equals_the_urdf_arm(case, mode):
    """build_arm(study, model=...) on pin.buildModelsFromUrdf gives the same inertias and beams."""
    study = load_study(EXAMPLES / f"{case}.toml", {"links.mass": mode})
    a1 = build_arm(study)
    dirs = [str(d) for d in study.package_dirs]
    model, _, visual = pin.buildModelsFromUrdf(str(study.urdf_path), package_dirs=dirs)
    nj0 = model.njoints
    a2 = build_arm(study, model=model, visual_model=visual)
    assert model.njoints == nj0  # the user's model is not changed
    assert a2.frozen_joints == a1.frozen_joints and a2.rigid_links == a1.rigid_links
    for j in range(a1.model.njoints):
        assert np.abs(a1.model.inertias[j].matrix() - a2.model.inertias[j].matrix()).max() < 1e-12
    for b1, b2 in zip(a1.beams, a2.beams, strict=True):
        assert (b1.name, b1.joint_id, b1.child_joint_id) == (b2.name, b2.joint_id, b2.child_joint_id)
        assert abs(b1.mass_per_length_kg_m - b2.mass_per_length_kg_m) < 1e-12
        assert np.abs(b1.remainder_inertia_in_joint - b2.remainder_inertia_in_joint).max() < 1e-12
    if mode == "section":  # the tube's mass rho A L, not the URDF's
        b = a2.beams[0]
        tube = b.material.density_kg_m3 * b.section.area_m2 * b.length_m
        assert abs(a2.model.inertias[b.joint_id].mass - tube) < 1e-12
        assert abs(model.inertias[b.joint_id].mass - tube) > 0.05
    assert a2.visual_model.ngeoms > 0


def test_model_path_refuses_length_edits():
    study = load_study(EXAMPLES / "ur5_line.toml", {"geometry.link_lengths_m": {"forearm_link": 0.5}})
    model = pin.buildModelFromUrdf(str(study.urdf_path))
    with pytest.raises(StudyError, match="cannot apply to a given pin.Model"):
        build_arm(study, model=model)


def test_with_pinocchio_example_and_joint_wrench_force():
    import importlib.util

    spec = importlib.util.spec_from_file_location("with_pinocchio", EXAMPLES / "with_pinocchio.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.main()
    assert out["tau_vs_user_rnea_nm"] < 1e-9 * out["max_tau_nm"]
    assert out["equilibrium_residual"] < 1e-10
    # the shoulder lift joint carries the arm's weight and the payload: its force is at least the payload
    assert np.linalg.norm(out["shoulder_force_n"]) > 29.43


def test_joint_wrench_force_reads_the_result(seed_files):
    from flexpin.analysis.wrenches import joint_wrench_force, joint_wrench_forces
    from flexpin.errors import FrameNotFound

    res = analyze(load_study(seed_files["circle"]))
    f = joint_wrench_force(res, "j3", 5)
    assert isinstance(f, pin.Force)
    assert np.array_equal(f.vector, res.joint_wrench["j3"][5])
    assert len(joint_wrench_forces(res.to_json_dict(), "j2")) == res.time_s.size
    with pytest.raises(FrameNotFound, match="did you mean 'j3'"):
        joint_wrench_force(res, "j33")


@pytest.mark.parametrize("case", list(ARMS))
def test_rigid_side_is_invariant_under_a_moved_base(case):
    """Robot, path, gravity and payload moved alike: the same q, tau and joint wrenches."""
    from flexpin.motion.dynamics import rigid_motion
    from tests.helpers import BASE, moved_model, moved_study

    study, moved = moved_study(EXAMPLES / f"{case}.toml")
    out = []
    for st, transform in ((study, None), (moved, BASE)):
        model = pin.buildModelFromUrdf(str(st.urdf_path))
        arm = build_arm(st, model=model if transform is None else moved_model(model, transform))
        path = sample_path(st.trajectory, st.payload, 16)
        joints = solve_ik(arm, path, st.ik, st.initial_q_rad)
        out.append((joints, rigid_motion(arm, path, joints)))
    (j1, r1), (j2, r2) = out
    assert np.abs(j1.q - j2.q).max() < 1e-9
    assert np.abs(r1.tau - r2.tau).max() < 1e-9 * np.abs(r1.tau).max()
    assert np.abs(r1.wrench_in_joint - r2.wrench_in_joint).max() < 1e-9 * np.abs(r1.wrench_in_joint).max()
    assert np.abs(r2.end_position_m - (r1.end_position_m @ BASE.rotation.T + BASE.translation)).max() < 1e-10


def test_l_arm_joint_wrenches_by_hand(tmp_path):
    """Statics of the L arm: the wrench through j1 carries both weights and the payload (by hand)."""
    from tests.helpers import L1_M, L2_M, PAYLOAD_N, TUBE_D_M, TUBE_WALL_M, l_arm_study

    res = analyze(load_study(l_arm_study(tmp_path, DATA)))
    mu = 2700.0 * np.pi / 4 * (TUBE_D_M**2 - (TUBE_D_M - 2 * TUBE_WALL_M) ** 2)
    W1, W2 = mu * 9.81 * L1_M, mu * 9.81 * L2_M
    f1 = res.joint_wrench["j1"][0]
    # force of the base on the arm: up, the whole weight; moment about the base: r x F of the loads
    mx = W2 * L2_M / 2 + PAYLOAD_N * L2_M
    my = -(W1 * L1_M / 2 + (W2 + PAYLOAD_N) * L1_M)
    expected = np.array([0.0, 0.0, W1 + W2 + PAYLOAD_N, mx, my, 0.0])
    assert np.abs(f1 - expected).max() < 1e-9 * np.abs(expected).max()
    assert np.abs(res.tau_nm).max() < 1e-9  # gravity along the joint axes: no motor torque
