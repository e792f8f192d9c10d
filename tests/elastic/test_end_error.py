"""The whole end-point error: its 3-D size, its split in the path frame, the end frame's rotation.

Invariants on every example study and every arm of the tests (quasi-static, few samples):
``max_abs_deflection_m`` is the largest norm of ``deflection_m``; the path-frame split recombines to
it row by row; its in-plane normal column is ``deviation_m``. Physics: the end rotation of the L arm
held still under a tip load equals the cantilever slopes ``P L^2 / 2EI`` plus the first link's twist.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import flexpin
from flexpin.elastic.deflection import deviation, path_frame
from flexpin.errors import RobotError
from flexpin.study.registry import share_dir
from tests.helpers import DATA, EXAMPLES, l_arm_study, three_link_study

FAST = {"analysis.method": "quasistatic", "trajectory.samples": 8}


def _has_robot_data() -> bool:
    try:
        share_dir()
    except RobotError:
        return False
    return True


STUDIES = sorted(p.name for p in EXAMPLES.glob("*.toml"))


def _load(case: str, tmp_path: Path) -> flexpin.Study:
    if case == "three_link":
        return flexpin.load_study(three_link_study(tmp_path), FAST)
    if case == "l_arm":
        return flexpin.load_study(l_arm_study(tmp_path, DATA), {"analysis.spatial": True})
    if case == "embedded seed":
        return flexpin.load_study(None, FAST)
    text = (EXAMPLES / case).read_text()
    if "example-robot-data:" in text and not _has_robot_data():
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")
    if "move" in case:  # a motion in time: sampled by its output step
        return flexpin.load_study(
            EXAMPLES / case, {"analysis.method": "quasistatic", "trajectory.output_step_s": 0.02}
        )
    return flexpin.load_study(EXAMPLES / case, FAST)


def _check_split(r: flexpin.Result) -> None:
    assert r.deflection_m is not None and r.deflection_path_m is not None
    norms = np.linalg.norm(r.deflection_m, axis=1)
    assert r.max_abs_deflection_m == pytest.approx(norms.max(), rel=1e-12)
    assert np.linalg.norm(r.deflection_path_m, axis=1) == pytest.approx(norms, rel=1e-9, abs=1e-18)
    if r.study["trajectory"]["kind"] in ("joint", "joint_file", "joint_array"):  # no path plane: |deflection|
        assert r.deviation_m == pytest.approx(norms, rel=1e-12, abs=1e-18)
    else:
        assert r.deflection_path_m[:, 1] == pytest.approx(r.deviation_m, rel=1e-9, abs=1e-15)
    assert r.max_abs_deflection_m >= (r.max_abs_deviation_m or 0.0) * (1 - 1e-12)
    assert r.end_rotation_rad is not None and r.end_rotation_rad.shape == (r.time_s.size, 3)
    assert np.all(np.isfinite(r.deflection_path_m)) and np.all(np.isfinite(r.end_rotation_rad))


@pytest.mark.parametrize("case", [*STUDIES, "embedded seed", "three_link", "l_arm"])
def test_the_whole_error_is_the_largest_norm_and_the_split_recombines(case, tmp_path):
    result = flexpin.analyze(_load(case, tmp_path))
    _check_split(result)
    data = result.to_json_dict()
    assert list(data).index("max_abs_deflection_m") < list(data).index("max_abs_deviation_m")
    assert np.shape(data["deflection_path_m"]) == (result.time_s.size, 3)


def test_end_rotation_of_the_l_arm_is_the_cantilever_slopes_and_the_twist(tmp_path):
    """Tip load -P z, no gravity: link2 (along y) turns by -P L2^2 / 2EI about x; link1 (along x) by
    P L1^2 / 2EI about y (its slope under the shear P) and by -P L2 L1 / GJ about x (the torque P L2)."""
    from tests.helpers import L1_M, L2_M, PAYLOAD_N, TUBE_D_M, TUBE_WALL_M

    over = {"analysis.spatial": True, "robot.gravity_m_s2": [0.0, 0.0, 0.0]}
    r = flexpin.analyze(flexpin.load_study(l_arm_study(tmp_path, DATA), over))
    E, nu, P = 70e9, 0.33, PAYLOAD_N
    D, d = TUBE_D_M, TUBE_D_M - 2 * TUBE_WALL_M
    EI = E * math.pi * (D**4 - d**4) / 64
    GJ = E / (2 * (1 + nu)) * 2 * math.pi * (D**4 - d**4) / 64
    expected = np.array([-P * L2_M**2 / (2 * EI) - P * L2_M * L1_M / GJ, P * L1_M**2 / (2 * EI), 0.0])
    assert r.end_rotation_rad is not None
    for row in r.end_rotation_rad:
        assert row == pytest.approx(expected, rel=1e-6, abs=1e-9 * np.abs(expected).max())


def test_path_frame_is_orthonormal_and_never_nan():
    normal = np.array([0.0, 0.0, 2.0])  # not unit: normalised
    direction = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [np.nan, 0.0, 0.0], [0.0, 1.0, 0.0]])
    frame = path_frame(direction, normal)
    assert np.all(np.isfinite(frame))
    for R in frame:
        assert np.abs(R @ R.T - np.eye(3)).max() < 1e-12
        assert abs(np.linalg.det(R)) == pytest.approx(1.0)
    # radial (1, 0, 0) on a counter-clockwise circle about z: along the path is +y (the velocity)
    assert frame[0] == pytest.approx(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]))
    # at rest (no direction): the fallback in-plane axis closest to world x
    assert frame[1, 1] == pytest.approx([1.0, 0.0, 0.0])
    assert frame[2, 1] == pytest.approx([1.0, 0.0, 0.0])


def test_deviation_keeps_its_definition_and_the_split_recombines():
    rng = np.random.default_rng(3)
    d = rng.normal(size=(6, 3)) * 1e-4
    angle = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    radial = np.stack([np.cos(angle), np.sin(angle), np.zeros(6)], axis=1)
    dev = deviation(np.zeros((6, 3)), d, radial, np.array([0.0, 0.0, 1.0]))
    assert dev.deviation_m == pytest.approx(np.einsum("ij,ij->i", d, radial))
    assert dev.deflection_path_m[:, 2] == pytest.approx(d[:, 2])
    assert np.linalg.norm(dev.deflection_path_m, axis=1) == pytest.approx(np.linalg.norm(d, axis=1))
    assert dev.max_abs_deflection_m == pytest.approx(np.linalg.norm(d, axis=1).max())


def test_the_split_and_the_end_rotation_follow_a_moved_base():
    """The UR5 on a rotated, shifted base (a ``pin.Model`` built in code): the path-frame split and the
    3-D error are the same numbers, the end rotation turns with the base."""
    from flexpin.robot import build_arm
    from tests.helpers import BASE, moved_model, moved_study

    if not _has_robot_data():
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")
    study, moved = moved_study(EXAMPLES / "ur5_line.toml", overrides=FAST)
    base = flexpin.analyze(study)
    shifted = flexpin.analyze(moved, arm=build_arm(moved, model=moved_model(base.arm.model, BASE)))
    _check_split(shifted)
    scale = base.max_abs_deflection_m
    assert scale is not None and scale > 1e-6
    assert shifted.max_abs_deflection_m == pytest.approx(scale, rel=1e-7)
    assert np.abs(shifted.deflection_path_m - base.deflection_path_m).max() < 1e-7 * scale
    turn = np.abs(base.end_rotation_rad).max()
    assert np.abs(shifted.end_rotation_rad - base.end_rotation_rad @ BASE.rotation.T).max() < 1e-7 * turn
