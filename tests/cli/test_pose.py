"""``flexpin pose``: the end frame's position and orientation at a pose, the reach, the plane, the limits."""

import json
import re

import numpy as np
import pinocchio as pin
import pytest

from flexpin.cli import main
from flexpin.robot import build_arm
from flexpin.study import load_study
from flexpin.study import registry as reg


def test_pose_of_the_seed_arm_at_its_initial_configuration(capsys):
    """l2 = 0.3, l3 = 0.4: the tip at (l2 cos q2 + l3 cos(q2 + q3), ...); reach 0.7 m, inner 0.1 m."""
    assert main(["pose"]) == 0
    out = capsys.readouterr().out
    q2, q3 = 1.047, 4.703
    tip = [0.3 * np.cos(q2) + 0.4 * np.cos(q2 + q3), 0.3 * np.sin(q2) + 0.4 * np.sin(q2 + q3)]
    assert f"position_m: [{tip[0]:.6g}, {tip[1]:.6g}, 0]" in out
    assert "reach: 0.7 m from the first joint's origin [0, 0, 0] m, inner reach 0.1 m" in out
    assert "normal [0, 0, 1]" in out
    assert "(robot.initial_q_rad)" in out


def test_pose_at_given_angles_and_its_json(tmp_path, capsys):
    """--q 0,0 stretches the seed arm along x; the JSON holds the same pose (FK at those angles)."""
    out = tmp_path / "pose.json"
    assert main(["pose", "--q", "0,0.5", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "at q = [0, 0.5] rad (--q)" in text
    pose = json.loads(out.read_text())
    assert pose["schema"] == "flexpin.pose/1" and pose["q_rad"] == [0.0, 0.5]
    assert pose["reach_m"] == pytest.approx(0.7)
    assert pose["position_m"] == pytest.approx([0.3 + 0.4 * np.cos(0.5), 0.4 * np.sin(0.5), 0.0])
    assert pose["rpy_rad"] == pytest.approx([0.0, 0.0, 0.5])
    R = np.array(pose["rotation"])
    assert np.allclose(R, pin.rpy.rpyToMatrix(0.0, 0.0, 0.5))
    assert pose["beyond_limits"] == []


@pytest.mark.parametrize(
    ("q", "pattern"),
    [
        ("0,0,0", r"--q has 3 values, the arm has 2 moving joints"),
        ("0,x", r"--q expects comma-separated numbers \(rad\), got '0,x'"),
        ("0,nan", r"--q expects finite numbers"),
    ],
)
def test_bad_angles_are_one_line_exit_2(q, pattern, capsys):
    assert main(["pose", "--q", q]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert re.search(pattern, err), err


def _erd_study(tmp_path, robot):
    try:
        reg.share_dir()
    except Exception:  # noqa: BLE001 - any failure means the wheel is not usable here
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")
    path = tmp_path / "s.toml"
    path.write_text(
        f'[robot]\n{robot}\n[trajectory]\nkind = "line"\nstart_m = [0, 0, 0]\nend_m = [0.1, 0, 0]\n'
    )
    return path


def test_pose_of_a_real_arm_with_a_shared_name_and_limits_that_bite(tmp_path, capsys):
    """Z1's gripperStator is noted; the double pendulum's [0, 0] limits are flagged, until replaced."""
    z1 = _erd_study(tmp_path, 'urdf = "example-robot-data:z1"\nend_frame = "gripperStator"')
    assert main(["pose", str(z1), "--q", "0,1,-1,0,0,0"]) == 0
    out = capsys.readouterr().out
    assert "note: robot.end_frame 'gripperStator' names 2 frames" in out
    arm = build_arm(load_study(z1))
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, np.array([0, 1, -1, 0, 0, 0.0]))
    p = data.oMf[arm.end_frame_id].translation
    assert f"position_m: [{p[0]:.6g}, {p[1] + 0.0:.6g}, {p[2]:.6g}]" in out
    pendulum = _erd_study(tmp_path, 'urdf = "example-robot-data:double_pendulum"\nend_frame = "link2"')
    assert main(["pose", str(pendulum), "--q", "0.5,0.5"]) == 0
    out = capsys.readouterr().out
    assert "warning: joint 'joint1' at 0.5 is outside its limits [0, 0]" in out
    widened = ["--set", "robot.joint_limits_rad={joint1 = [-3, 3], joint2 = [-3, 3]}"]
    assert main(["pose", str(pendulum), "--q", "0.5,0.5", *widened]) == 0
    out = capsys.readouterr().out
    assert "outside its limits" not in out and "limited to [-3, 3] rad (the model had [0, 0])" in out
