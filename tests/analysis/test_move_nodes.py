"""A move's matrices at nodes (every few samples, one in the final rest) against every sample's.

The loads act at every output sample; K, M and the damping are built at the nodes of
:func:`flexpin.analysis.moves.move_nodes` and interpolated between them. With a node at every sample
the analysis is the one that builds the arm at every sample, so the nodes' answer is checked against it.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexpin
import flexpin.analysis.moves as moves
from flexpin.analysis.moves import move_nodes, uniform_nodes
from flexpin.motion.dynamics import rigid_motion
from flexpin.study import load_study, with_overrides
from tests.helpers import EXAMPLES

KEYS = ("max_deflection_during_move_m", "residual_vibration_m")


def _every_sample(study, monkeypatch):
    """The analysis with a node at every output sample."""
    with monkeypatch.context() as m:
        m.setattr(moves, "NODE_TURN_RAD", 1e-12)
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
    nodes = move_nodes(r.rigid, r.structure)
    assert nodes.built < 100 and nodes.nodes[-1] == r.time_s.size - 1
    assert np.all(np.diff(nodes.nodes[: nodes.still_from]) <= 3)
    assert r.time_s[nodes.nodes[nodes.still_from]] >= 0.25  # the nodes after it lie in the hold
    _agree(r, _every_sample(study, monkeypatch), 1e-4)


def test_a_trapezoid_keeps_a_node_at_every_moving_sample(monkeypatch):
    """The trapezoid's acceleration steps: its frames are not smooth enough for cubic interpolation across
    them (the check refines to every sample while it moves), and the answer is every sample's."""
    study = load_study(EXAMPLES / "seed_move.toml", {"trajectory.law": "trapezoid"})
    r = flexpin.analyze(study)
    nodes = move_nodes(r.rigid, r.structure)
    assert np.all(np.diff(nodes.nodes[: nodes.still_from]) == 1) and nodes.built < r.time_s.size
    _agree(r, _every_sample(study, monkeypatch), 1e-9)


def test_ur5_move_with_a_payload_body_at_its_nodes_is_the_move_at_every_sample(monkeypatch):
    """UR5, 1 s move + 0.5 s hold, 2 kg body, gravity: within 1e-4 (measured 1.2e-6)."""
    study = load_study(EXAMPLES / "ur5_move.toml", {"trajectory.output_step_s": 0.002})
    _agree(flexpin.analyze(study), _every_sample(study, monkeypatch), 1e-4)


def test_a_slow_small_move_is_refined_by_its_interpolation_check(monkeypatch):
    """A 0.05 rad move over 2 s turns the links by less than the node turn over the whole move, so the turn
    alone would leave two nodes (linear interpolation); the frames' interpolation check refines them."""
    study = load_study(
        EXAMPLES / "seed_move.toml",
        {
            "trajectory.q_end_rad": [1.0970321, 4.7102931],
            "trajectory.move_s": 2.0,
            "trajectory.hold_s": 0.1,
            "trajectory.output_step_s": 0.002,
        },
    )
    r = flexpin.analyze(study)
    coarse = uniform_nodes(r.time_s.size, r.time_s.size - 1, r.rigid.still_from())
    assert len(coarse.nodes) <= 4
    assert moves._interpolation_leak(r.structure, coarse) > moves.NODE_LEAK
    nodes = move_nodes(r.rigid, r.structure)
    assert len(nodes.nodes) > 4 and moves._interpolation_leak(r.structure, nodes) <= moves.NODE_LEAK
    _agree(r, _every_sample(study, monkeypatch), 1e-4)


def test_the_final_rest_is_computed_once_and_is_the_same_motion():
    """The hold's samples are the same; the rigid stage computes the first of them and repeats it. The
    result's rigid motion equals RNEA at every sample, bit for bit."""
    study = load_study(EXAMPLES / "seed_move.toml", {"trajectory.output_step_s": 0.002})
    r = flexpin.analyze(study)
    still = r.rigid.still_from()
    assert r.time_s[still] == pytest.approx(0.25, abs=0.002) and still < r.time_s.size - 10
    from flexpin.analysis.moves import rigid_joints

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
    nodes = uniform_nodes(n, 7, n - 1)
    assert nodes.still_from is None and nodes.built == len(nodes.nodes)
    assert nodes.nodes[-1] == n - 1 and list(nodes.nodes[:3]) == [0, 7, 14]
