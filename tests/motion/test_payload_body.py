"""The payload body in the rigid model: RNEA with it equals ``pin.rnea`` on a model given it by hand.

The body (mass, CoM in the end frame, inertia about the CoM in end-frame axes) is placed by hand here:
``frame.placement.act(pin.Inertia(m, c, I))`` added to the end frame's parent joint, and the torques and
joint wrenches of ``pin.rnea`` on that model (with the payload force as the external force) are what
flexpin's rigid stage must give, to 1e-12.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import flexpin
from flexpin.analysis import analyze_rigid
from flexpin.robot import build_arm
from tests.helpers import EXAMPLES

#: An off-axis centre of mass and a full inertia (positive definite, triangle inequalities hold).
COM = [0.03, -0.02, 0.05]
SIX = [0.02, 0.03, 0.025, 0.004, -0.003, 0.002]


def _by_hand(study_without, mass, com, six):
    """The arm's model without the body, with the body added to the end frame's joint by hand."""
    arm = build_arm(study_without)
    model = pin.Model(arm.model)
    frame = model.frames[arm.end_frame_id]
    ixx, iyy, izz, ixy, ixz, iyz = six
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    body = frame.placement.act(pin.Inertia(mass, np.array(com), inertia))
    model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + body
    return model, frame


def _reference(model, frame, rigid):
    """``pin.rnea`` per sample with the payload force at the end frame as the external force."""
    data = model.createData()
    j = frame.parentJoint
    tau, f = np.zeros_like(rigid.tau), np.zeros_like(rigid.wrench_in_joint)
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    for k in range(rigid.q.shape[0]):
        pin.forwardKinematics(model, data, rigid.q[k])
        pin.updateFramePlacements(model, data)
        R, o = data.oMi[j].rotation, data.oMi[j].translation
        p = data.oMf[model.getFrameId(frame.name)].translation
        F, M = rigid.payload_force_n[k], rigid.payload_moment_nm[k]
        fext[j] = pin.Force(R.T @ F, R.T @ (M + np.cross(p - o, F)))
        tau[k] = pin.rnea(model, data, rigid.q[k], rigid.v[k], rigid.a[k], fext)
        for i in range(1, model.njoints):
            f[k, i] = data.f[i].vector
    return tau, f


@pytest.mark.parametrize(
    ("case", "over"),
    [
        ("seed_circle", {"robot.gravity_m_s2": [0.0, -9.81, 0.0]}),
        ("ur5_line", {"trajectory.samples": 8}),
    ],
)
@pytest.mark.parametrize("mode", ["section", "urdf"])
def test_rnea_with_the_payload_body_equals_pin_rnea_on_the_model_given_it_by_hand(case, over, mode):
    mass = 2.0
    over = {**over, "links.mass": mode}
    body = {"payload.mass_kg": mass, "payload.com_m": COM, "payload.inertia_kg_m2": SIX}
    study = flexpin.load_study(EXAMPLES / f"{case}.toml", {**over, **body})
    r = analyze_rigid(study)
    rigid = r.rigid
    model, frame = _by_hand(flexpin.load_study(EXAMPLES / f"{case}.toml", over), mass, COM, SIX)
    tau, f = _reference(model, frame, rigid)
    scale_t, scale_f = np.abs(tau).max(), np.abs(f).max()
    assert np.abs(rigid.tau - tau).max() < 1e-12 * scale_t
    assert np.abs(rigid.wrench_in_joint - f).max() < 1e-12 * scale_f
    # the body changes the torques (the comparison is not vacuous) and the free-body check holds
    plain = analyze_rigid(flexpin.load_study(EXAMPLES / f"{case}.toml", over))
    assert np.abs(plain.rigid.tau - rigid.tau).max() > 1e-3 * scale_t
    assert rigid.equilibrium_residual < 1e-10


def test_the_arm_carries_the_body_in_the_end_joint_and_not_in_the_beam_remainder():
    over = {"payload.mass_kg": 2.0, "payload.com_m": COM, "payload.inertia_kg_m2": SIX}
    arm = build_arm(flexpin.load_study(EXAMPLES / "seed_circle.toml", over))
    plain = build_arm(flexpin.load_study(EXAMPLES / "seed_circle.toml"))
    j = arm.payload_joint
    assert arm.payload_mass_kg == 2.0 and plain.payload_mass_kg == 0.0
    assert arm.model.inertias[j].mass == pytest.approx(plain.model.inertias[j].mass + 2.0, rel=1e-14)
    for b, p in zip(arm.beams, plain.beams, strict=True):
        np.testing.assert_array_equal(b.remainder_inertia_in_joint, p.remainder_inertia_in_joint)
    assert arm.digest != plain.digest and arm.kinematic_digest == plain.kinematic_digest
    assert "payload_body=2 kg" in repr(arm)
