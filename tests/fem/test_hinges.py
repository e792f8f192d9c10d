"""Hinges on per-sample axes: a ball spring made one-axis equals the one-axis spring about that axis."""

from __future__ import annotations

import numpy as np
import pytest

from flexpin.errors import ModelError
from flexpin.fem import (
    FrameStructure,
    Hinge,
    RigidLink,
    RotationalSpring,
    assemble,
    constraint_transform,
    expand,
    nodal_loads,
)
from tests.fem._helpers import square

K = 3e3  # [N m/rad]
AXES = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, -0.28, 0.96]])  # one per sample


def _frame(spring: RotationalSpring) -> FrameStructure:
    """A cantilever 0-1 along x, the spring between nodes 1 and 2, a beam 2-3 along y."""
    nodes = np.array([[0.0, 0, 0], [0.5, 0, 0], [0.5, 0, 0], [0.5, 0.4, 0]])
    return FrameStructure(nodes, np.array([[0, 1], [2, 3]]), square(), clamped=(0,), springs=(spring,))


def _load() -> np.ndarray:
    f = np.zeros((4, 6))
    f[3] = [3.0, -2.0, 40.0, 1.5, -4.0, 2.5]
    return f


def test_a_hinge_on_a_ball_spring_is_the_one_axis_spring_about_its_axis_at_each_sample():
    ball = _frame(RotationalSpring(1, 2, np.full(3, K)))
    T = constraint_transform(ball, (Hinge(1, 2),), AXES[:, None, :])
    K_ball, _ = assemble(ball)
    Kr = T.reduce(np.broadcast_to(K_ball.toarray(), (3, *K_ball.shape)).copy())
    Fr = T.reduce(np.broadcast_to(nodal_loads(ball, _load()), (3, ball.n_free)).copy())
    u = expand(ball, T.expand(np.linalg.solve(Kr, Fr[..., None])[..., 0]))
    assert T.extra == 1 and Kr.shape[1:] == (ball.n_free - 2, ball.n_free - 2)
    for n, axis in enumerate(AXES):
        one = _frame(RotationalSpring(1, 2, [K], axis))
        K_one, _ = assemble(one)
        ref = expand(one, np.linalg.solve(K_one.toarray(), nodal_loads(one, _load())[0]))
        np.testing.assert_allclose(u[n], ref, rtol=0, atol=1e-12 * np.abs(ref).max())
        turn = u[n, 2, 3:] - u[n, 1, 3:]
        np.testing.assert_allclose(turn, (turn @ axis) * axis, atol=1e-15)  # about the axis only
        # the spring carries the load's moment about the axis through the spring's node
        moment = _load()[3, 3:] + np.cross([0.0, 0.4, 0.0], _load()[3, :3])
        assert K * (turn @ axis) == pytest.approx(moment @ axis, rel=1e-10)


def test_a_rigid_link_reads_a_hinge_resolved_before_it():
    # the spring's node 2 is the master of a rigid link to node 3, loaded there: a rigid arm on a hinge
    nodes = np.array([[0.0, 0, 0], [0.5, 0, 0], [0.5, 0, 0], [0.5, 0.3, 0.1]])
    s = FrameStructure(
        nodes, np.array([[0, 1]]), square(), clamped=(0,), springs=(RotationalSpring(1, 2, np.full(3, K)),)
    )
    r = np.array([0.0, 0.3, 0.1])
    T = constraint_transform(s, (Hinge(1, 2), RigidLink(2, 3)), np.stack([AXES[1:2], r[None]], axis=1))
    f = np.zeros((4, 6))
    f[3, :3] = [0.0, 0.0, -20.0]
    Kr, Fr = T.reduce(assemble(s)[0].toarray()[None]), T.reduce(nodal_loads(s, f))
    u = expand(s, T.expand(np.linalg.solve(Kr[0], Fr[0])[None])[0])
    axis = AXES[1]
    phi = (u[2, 3:] - u[1, 3:]) @ axis
    assert K * phi == pytest.approx(np.cross(r, f[3, :3]) @ axis, rel=1e-10)
    np.testing.assert_allclose(u[3, :3], u[2, :3] + np.cross(u[2, 3:], r), atol=1e-15)


def test_a_hinge_is_refused_in_a_planar_structure_or_with_a_bad_axis():
    ball = _frame(RotationalSpring(1, 2, np.full(3, K)))
    with pytest.raises(ModelError, match="unit vector"):
        constraint_transform(ball, (Hinge(1, 2),), 2.0 * AXES[:1, None, :])
    planar = FrameStructure(
        np.array([[0.0, 0, 0], [0.5, 0, 0], [0.5, 0, 0], [0.5, 0.4, 0]]),
        np.array([[0, 1], [2, 3]]),
        square(),
        planar=True,
        clamped=(0,),
        springs=(RotationalSpring(1, 2, [K]),),
    )
    with pytest.raises(ModelError, match="spatial"):
        constraint_transform(planar, (Hinge(1, 2),), AXES[:1, None, :])
    with pytest.raises(ModelError, match="differ"):
        Hinge(1, 1)
