"""The URDF checks before Pinocchio: numbers, inertias, mimic joints, counts, and urdfdom's stderr."""

import os
from pathlib import Path

import numpy as np
import pytest

from flexpin.errors import RobotError
from flexpin.robot import urdf as ue
from tests.helpers import ROOT

URDF = ROOT / "src" / "flexpin" / "data" / "two_link.urdf"


def _load(text: str):
    return ue.load_urdf(text.encode(), Path("arm.urdf"))


def test_captured_stderr_keeps_file_descriptor_2_quiet(capfd):
    with ue.captured_stderr() as lines:
        os.write(2, b"Error:   something\n         at line 566 in /project/urdfdom/x.cpp\n")
    assert lines[0].startswith("Error:")
    assert ue._first_error(lines) == "something"
    assert capfd.readouterr().err == ""


def test_urdfdom_error_becomes_one_line(capfd):
    xml = URDF.read_text().replace('type="revolute"', 'type="hinge"', 1)
    with pytest.raises(RobotError, match=r"Pinocchio cannot build 'arm.urdf': .*hinge"):
        ue.build_model(xml, "arm.urdf")
    assert capfd.readouterr().err == ""


@pytest.mark.parametrize(
    ("inertia", "pattern"),
    [
        ([[1.0, 0, 0], [0, -1.0, 0], [0, 0, 1.0]], "not positive semi-definite"),
        ([[0.1, 0, 0], [0, 0.1, 0], [0, 0, 1.0]], "triangle inequality"),
        ([[1.0, 0.5, 0], [0, 1.0, 0], [0, 0, 1.0]], "non-symmetric"),
    ],
)
def test_unphysical_inertia_is_refused_where_used(inertia, pattern):
    urdf = _load(URDF.read_text())
    urdf.robot.links[2].inertial.inertia = np.array(inertia)
    with pytest.raises(RobotError, match=pattern):
        ue.check_inertias(urdf, "arm.urdf", ["link3"], "urdf")
    ue.check_inertias(urdf, "arm.urdf", ["link2"], "section")  # link3's inertia is not used


def test_a_rounded_rod_inertia_passes():
    urdf = _load(URDF.read_text())
    urdf.robot.links[2].inertial.inertia = np.diag([1e-4, 0.006, 0.0062])
    ue.check_inertias(urdf, "arm.urdf", ["link3"], "urdf")


def test_a_mimic_joint_off_the_chain_is_welded_not_refused():
    text = URDF.read_text().replace(
        "</robot>",
        '<joint name="finger" type="revolute"><parent link="link2"/><child link="finger_link"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="j3"/></joint>'
        '<link name="finger_link"/></robot>',
    )
    urdf = _load(text)
    ue.freeze_off_chain(urdf, "tip")
    ue.check_chain(urdf, "arm.urdf", "tip")


def test_root_that_is_not_robot_is_named():
    with pytest.raises(RobotError, match="no <robot> element"):
        _load("<foo/>")
