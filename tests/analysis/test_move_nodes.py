"""A move's matrices at nodes (every few samples, one in the final rest) against every sample's.

The loads act at every output sample; K, M and the damping are built at nodes and interpolated between
them (first spaced by :func:`flexpin.analysis.moves.move_nodes`, narrowed while the stiffness check at
the middle samples fails). With a node at every sample the analysis is the one that builds the arm at
every sample, so the nodes' answer is checked against it.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexpin
import flexpin.analysis.pipeline as pipeline
from flexpin.analysis.moves import check_samples, move_nodes, rigid_joints, stiffness_miss, uniform_nodes
from flexpin.elastic.whole_arm import build_structure
from flexpin.motion.dynamics import rigid_motion
from flexpin.study import load_study
from tests.helpers import EXAMPLES, aluminium_tube

KEYS = ("max_deflection_during_move_m", "residual_vibration_m")


def _every_sample(study, monkeypatch):
    """The analysis with a node at every output sample."""
    with monkeypatch.context() as m:
        m.setattr(pipeline, "MOVE_STIFFNESS_MISS", 0.0)  # no spacing passes: a node at every sample
        return flexpin.analyze(study)


def _agree(nodes, every, tol):
    size = np.linalg.norm(every.deflection_m, axis=1).max()
    assert np.abs(nodes.deflection_m - every.deflection_m).max() < tol * size
    for key in KEYS:
        assert getattr(nodes, key) == pytest.approx(getattr(every, key), rel=tol * size / getattr(every, key))
    np.testing.assert_array_equal(nodes.tau_nm, every.tau_nm)


def test_seed_move_at_its_nodes_is_the_move_at_every_sample(monkeypatch):
    """Seed arm, 0.25 s quintic move + 0.25 s hold at 1 ms: nodes every 3rd sample while it moves (it turns
    at up to 6 rad/s) and one built in the hold, 85 built of 501; every sample's deflection within 1e-4 of
    its largest (measured 8.8e-6)."""
    study = load_study(EXAMPLES / "seed_move.toml")
    r = flexpin.analyze(study)
    nodes = move_nodes(r.rigid)
    assert nodes.built < 100 and nodes.nodes[-1] == r.time_s.size - 1
    assert np.all(np.diff(nodes.nodes[: nodes.still_from]) <= 3)
    assert r.time_s[nodes.nodes[nodes.still_from]] >= 0.25  # the nodes after it lie in the hold
    _agree(r, _every_sample(study, monkeypatch), 1e-4)


def test_the_stiffness_check_weighs_the_interpolation_by_the_response():
    """At the seed move's nodes (every 3rd sample) the interpolated K changes the quasi-static deflection
    at the middle samples by 7.4e-5 (below the 1e-4 allowed); at every 6th by about 16 times that."""
    r = flexpin.analyze(load_study(EXAMPLES / "seed_move.toml"))
    spatial = r.model == "spatial"
    misses = []
    for m in (3, 6):
        nodes = uniform_nodes(r.time_s.size, m, r.rigid.still_from())
        structure = build_structure(r.arm, r.rigid.take(nodes.nodes[: nodes.built]), spatial=spatial)
        checks = check_samples(nodes, pipeline.MOVE_CHECKS)
        assert 0 < checks.size <= pipeline.MOVE_CHECKS and not np.isin(checks, nodes.nodes).any()
        at = build_structure(r.arm, r.rigid.take(checks), spatial=spatial)
        misses.append(stiffness_miss(structure, nodes, at, checks))
    assert misses[0] < pipeline.MOVE_STIFFNESS_MISS < misses[1]
    assert 8.0 < misses[1] / misses[0] < 40.0


def test_a_trapezoid_at_its_nodes_is_the_move_at_every_sample(monkeypatch):
    study = load_study(EXAMPLES / "seed_move.toml", {"trajectory.law": "trapezoid"})
    _agree(flexpin.analyze(study), _every_sample(study, monkeypatch), 1e-4)


def test_ur5_move_with_a_payload_body_at_its_nodes_is_the_move_at_every_sample(monkeypatch):
    """UR5, 1 s move + 0.5 s hold, 2 kg body, gravity: within 1e-4 (measured 1.2e-6)."""
    study = load_study(EXAMPLES / "ur5_move.toml", {"trajectory.output_step_s": 0.002})
    _agree(flexpin.analyze(study), _every_sample(study, monkeypatch), 1e-4)


def test_a_slow_small_move_is_refined_by_its_stiffness_check(monkeypatch):
    """A 0.05 rad move over 2 s at 2 ms: the first guess (a 0.02 rad turn between nodes) spaces its nodes
    213 samples apart; the stiffness check narrows them, and the answer is every sample's."""
    study = load_study(
        EXAMPLES / "seed_move.toml",
        {
            "trajectory.q_end_rad": [1.0970321, 4.7102931],
            "trajectory.move_s": 2.0,
            "trajectory.hold_s": 0.1,
            "trajectory.output_step_s": 0.002,
        },
    )
    calls = []
    real = pipeline.stiffness_miss

    def spy(*args):
        calls.append(real(*args))
        return calls[-1]

    monkeypatch.setattr(pipeline, "stiffness_miss", spy)
    r = flexpin.analyze(study)
    assert len(move_nodes(r.rigid).nodes) <= 8
    assert len(calls) >= 2 and calls[0] > pipeline.MOVE_STIFFNESS_MISS >= calls[-1]
    monkeypatch.undo()
    _agree(r, _every_sample(study, monkeypatch), 1e-4)


def test_the_final_rest_is_computed_once_and_is_the_same_motion():
    """The hold's samples are the same; the rigid stage computes the first of them and repeats it. The
    result's rigid motion equals RNEA at every sample, bit for bit."""
    study = load_study(EXAMPLES / "seed_move.toml", {"trajectory.output_step_s": 0.002})
    r = flexpin.analyze(study)
    still = r.rigid.still_from()
    assert r.time_s[still] == pytest.approx(0.25, abs=0.002) and still < r.time_s.size - 10
    direct = rigid_motion(r.arm, r.path, rigid_joints(r.rigid))
    for name in ("q", "v", "a", "tau", "wrench_in_joint", "omega_world", "acceleration_origin_world"):
        np.testing.assert_array_equal(getattr(r.rigid, name), getattr(direct, name), err_msg=name)
    np.testing.assert_array_equal(r.rigid.time_s, r.time_s)


def test_a_move_ending_in_motion_has_nodes_to_its_last_sample():
    """No final rest (the joint file stops while moving): no rest node; the last node is the last sample."""
    n = 50
    rigid = flexpin.analyze(
        load_study(EXAMPLES / "seed_move.toml", {"trajectory.hold_s": 0.0, "trajectory.output_step_s": 0.005})
    ).rigid
    assert rigid.still_from() >= rigid.time_s.size - 1
    own = move_nodes(rigid)
    assert own.still_from is None and own.built == len(own.nodes) and own.nodes[-1] == rigid.time_s.size - 1
    nodes = uniform_nodes(n, 7, n - 1)
    assert nodes.still_from is None and nodes.built == len(nodes.nodes)
    assert nodes.nodes[-1] == n - 1 and list(nodes.nodes[:3]) == [0, 7, 14]


#: The UR5 with a rigid link between its flexible links (a master-slave tie) and a spring whose axis the
#: joints before it turn (a hinge): constraints that change from sample to sample.
TIES = {
    "links.flexible": ["upper_arm_link", "wrist_2_link"],
    "joints.stiffness_nm_rad": {"wrist_1_joint": 1.2e5},
}


def test_a_move_with_rigid_links_and_a_hinged_spring_keeps_its_static_end(monkeypatch):
    """A rigid link between flexible ones (a master-slave tie) and a spring whose axis turns (a hinge):
    the move's static end deflection is the quasi-static deflection of its last pose, and the nodes'
    answer is every sample's."""
    over = {**TIES, "trajectory.output_step_s": 0.005}
    study = load_study(EXAMPLES / "ur5_move.toml", over)
    r = flexpin.analyze(study)
    assert r.structure.rigid_links and r.structure.frame.springs
    quasi = flexpin.analyze(
        load_study(EXAMPLES / "ur5_move.toml", {**over, "analysis.method": "quasistatic"})
    )
    end = quasi.deflection_m[-1]
    np.testing.assert_allclose(r.static_end_deflection_m, end, rtol=0, atol=1e-9 * np.linalg.norm(end))
    assert r.equilibrium_residual < 1e-8
    _agree(r, _every_sample(study, monkeypatch), 1e-4)


def test_the_structure_at_some_samples_is_the_arm_built_there():
    """A move builds the arm once, its loads at every sample; its nodes' matrices are assembled from that
    build (``ArmStructure.at``). With a rigid link (a master-slave tie) and a hinged spring (per-sample
    constraints) it equals the arm built at those samples, to rounding."""
    study = load_study(EXAMPLES / "ur5_move.toml", {**TIES, "trajectory.output_step_s": 0.01})
    r = flexpin.analyze(study)
    loads = r.structure
    assert loads.K.shape[0] == 0 and loads.constraint is not None  # a loads-only build, constrained
    samples = np.array([0, 7, 31, 60, len(r.time_s) - 1])
    at = loads.at(samples)
    built = build_structure(
        r.arm, r.rigid.take(samples), dict(study.joint_stiffness_nm_rad), spatial=r.model == "spatial"
    )
    for name in ("K", "M"):
        a, b = getattr(at, name), getattr(built, name)
        assert a.shape == b.shape and np.abs(a - b).max() <= 1e-12 * np.abs(b).max()
    for name in ("F", "element_axes", "body_masses", "end_offset_m", "cut_loads", "spring_axes"):
        np.testing.assert_allclose(getattr(at, name), getattr(built, name), rtol=0, atol=1e-12)
    np.testing.assert_allclose(at.constraint.C, built.constraint.C, rtol=0, atol=1e-12)


UR3_FAST = f"""[robot]
urdf = "example-robot-data:ur3"
end_frame = "tool0"
gravity_m_s2 = [0.0, 0.0, -9.81]
{aluminium_tube()}
[links]
elements = 4
[trajectory]
kind = "joint"
q_start_rad = [-1.885, -1.885, -0.9425, -1.885, -1.885, -1.885]
q_end_rad = [1.885, 1.885, 0.9425, 1.885, 1.885, 1.885]
move_s = 0.8
hold_s = 0.05
output_step_s = 0.003
[payload]
kind = "none"
mass_kg = 0.5
"""


@pytest.mark.slow
def test_a_fast_arm_is_warned_when_its_output_step_is_too_coarse(tmp_path):
    """A UR3 with all six links flexible, its joints turning at up to 8.8 rad/s (links at up to 31 rad/s,
    0.155 rad per 5 ms sample): a node at every sample, and between two samples the interpolated K
    changes the quasi-static deflection by 4.3e-2 (above 1e-2): a warning names the output step. At
    2 ms that is 1.1e-3 (order 4) and there is none."""
    path = tmp_path / "ur3.toml"
    path.write_text(UR3_FAST)

    def between(step):
        r = flexpin.analyze(load_study(path, {"trajectory.output_step_s": step}))
        return [w for w in r.warnings if "between two output samples" in w]

    coarse = between(0.005)
    assert len(coarse) == 1 and "trajectory.output_step_s (now 0.005 s)" in coarse[0]
    assert not between(0.002)
