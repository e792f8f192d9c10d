"""Mass mode "urdf": beam and rigid rest add up to the URDF inertia; stiff links tend to rigid ones.

A URDF inertia whose centre of mass lies off the segment's middle (the UR5's upper arm) cannot be a
uniform beam of the link's whole mass plus a physical rest; the beam then carries the largest share of
the mass that leaves a positive semi-definite rest. Before, the rest's negative part was cut, which
added inertia: on the UR5 with a spring on its base joint and very stiff links the first mode came out
48.49 Hz against 51.38 Hz for rigid links (Pinocchio's joint-space inertia).
"""

import numpy as np
import pinocchio as pin
import pytest

import flexpin
from flexpin.analysis.pipeline import natural_frequencies
from flexpin.robot.beams import _line_matrix, beam_share
from tests.helpers import EXAMPLES

UR5 = EXAMPLES / "ur5_line.toml"


def _line(m: float, length: float) -> np.ndarray:
    """A line of mass m along x from the origin: no torsional inertia."""
    return pin.Inertia(
        m, np.array([length / 2, 0, 0]), np.diag([0.0, m * length**2 / 12, m * length**2 / 12])
    ).matrix()


def _min_eig(Y: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(0.5 * (Y + Y.T)).min())


def test_a_body_that_holds_the_line_gives_the_whole_mass_to_the_beam():
    line = _line(2.0, 0.4)
    assert beam_share(line + pin.Inertia(0.5, np.array([0.2, 0, 0]), np.eye(3) * 1e-4).matrix(), line) == 1.0
    assert beam_share(line + 1e-5 * np.diag([0, 0, 0, 1, 0, 0]), line) == 1.0  # a token torsional inertia


def test_an_offset_centre_of_mass_gives_the_beam_the_largest_share_that_leaves_a_physical_rest():
    line = _line(2.0, 0.4)
    body = pin.Inertia(2.0, np.array([0.3, 0, 0]), np.diag([1e-4, 0.02, 0.02])).matrix()  # CoM off the middle
    s = beam_share(body, line)
    assert 0.0 < s < 1.0
    scale = float(np.abs(body).max())
    assert _min_eig(body - s * line) > -1e-10 * scale  # the rest is a physical body (round-off)
    assert _min_eig(body - (s + 1e-3) * line) < -1e-9 * scale  # and no larger share would leave one


@pytest.fixture(scope="module")
def ur5_urdf_mass():
    return flexpin.load_study(UR5, {"links.mass": "urdf"})


def test_the_ur5_beams_and_rests_add_up_to_the_urdf_inertia_and_the_notes_say_so(ur5_urdf_mass):
    arm = flexpin.build_arm(ur5_urdf_mass)
    kinematic = pin.buildModelFromUrdf(str(arm.urdf_path))
    shares = {}
    for beam in arm.beams:
        urdf = kinematic.inertias[kinematic.getJointId(arm.model.names[beam.joint_id])].matrix()
        mass = urdf[0, 0]
        shares[beam.name] = beam.mass_per_length_kg_m * beam.length_m / mass
        line = _line_matrix(beam.mass_per_length_kg_m, beam)  # a LinkBeam has the segment's geometry
        assert _min_eig(urdf - line) > -1e-10 * np.abs(urdf).max()  # the rest, torsion aside, is physical
    assert shares["upper_arm_link"] == pytest.approx(0.288, abs=0.005)  # its centre of mass is 0.09 m off
    assert shares["forearm_link"] == pytest.approx(0.798, abs=0.005)
    notes = [n for n in arm.notes if n.startswith("links.mass = 'urdf'")]
    assert len(notes) == 1 and "('upper_arm_link' 28.8 %, 'forearm_link' 79.8 %)" in notes[0]


@pytest.mark.parametrize("joint", ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"])
def test_stiff_links_tend_to_rigid_links_on_a_spring(joint):
    """One joint spring, links 140 times stiffer than aluminium tubes (solid): the first mode within 0.3 % of
    the rigid-link arm's (sqrt(k / M_jj) of Pinocchio's joint-space inertia, checked in
    test_compliant_joints). Rayleigh: the flexible arm is the softer one."""
    spring = {"joints.stiffness_nm_rad": {joint: 1.2e5}, "links.mass": "urdf"}
    stiff = {**spring, "material.youngs_modulus_pa": 140 * 70e9, "section.wall_m": 0.039}
    flexible = natural_frequencies(flexpin.load_study(UR5, stiff))["arm_frequencies_hz"][0]
    rigid = natural_frequencies(flexpin.load_study(UR5, {**spring, "links.flexible": []}))[
        "arm_frequencies_hz"
    ][0]
    assert flexible <= rigid
    assert flexible == pytest.approx(rigid, rel=3e-3)
