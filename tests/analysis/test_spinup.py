"""Rotating-frame stiffening in time: the spin-up beam, and the Southwell relation of a spinning beam.

The 8 m beam of ``examples/spinup`` (E = 6.8952e10 Pa, rho = 2766.67 kg/m^3, A = 7.2968e-5 m^2,
I = 8.2189e-9 m^4) clamped to a hub whose speed rises smoothly to W = 6 rad/s over T = 15 s and then
stays. Its first bending frequency at rest is 2.91 rad/s, below W: without the centrifugal stiffening
the linear model's in-plane bending in the rotating frame goes unstable (omega^2 = omega_0^2 - Omega^2
< 0) and the tip lag grows without bound; with it the tip lags during the spin-up and oscillates about
zero after T. At 1 ms output and Newmark steps (``python examples/spinup/run.py --reference``) the lag's
minimum is -0.7536 m at t = 6.547 s with the stiffening, its largest size after T 8.0e-3 m; without it,
the lag reaches -1.8e25 m at 20 s.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexpin
from flexpin import fem
from flexpin.elastic.geometric import with_geometric
from flexpin.elastic.whole_arm import build_structure
from tests.helpers import EXAMPLES

SPINUP = EXAMPLES / "spinup" / "beam8_w6.toml"
T_S, W = 15.0, 6.0
#: A coarse version: 20 ms output, 5 elements, 5 ms Newmark steps (about 1 s of analysis).
FAST = {"trajectory.output_step_s": 0.02, "links.elements": 5, "analysis.time_step_s": 0.005}


def _lag(result):
    """(time [s], tip lag [m]): the tip's elastic displacement on the hub frame's y axis."""
    theta = result.q_rad[:, 0]
    d = result.deflection_m
    return result.time_s, -np.sin(theta) * d[:, 0] + np.cos(theta) * d[:, 1]


def _at_the_end(result):
    """The arm with its matrices at the last sample (a move's result holds its loads at every sample and
    builds its matrices only at the move's nodes)."""
    s = build_structure(result.arm, result.rigid.take(slice(-1, None)), spatial=result.model == "spatial")
    assert np.array_equal(s.F[0], result.structure.F[-1])
    return s


@pytest.fixture(scope="module")
def stiffened():
    return flexpin.analyze(flexpin.load_study(SPINUP, {**FAST, "analysis.geometric_stiffness": True}))


def test_spinup_with_stiffening_lags_boundedly_and_returns_near_zero(stiffened):
    """With stiffening (20 ms output): the lag's minimum is -0.752 m at 6.52 s (the 1 ms reference:
    -0.7536 m at 6.547 s), bounded by 0.8 m; after T it stays within 0.01 m of zero (measured 5.3e-3 m)."""
    t, lag = _lag(stiffened)
    assert np.all(np.isfinite(lag))
    k = int(np.argmin(lag))
    assert -0.80 < lag[k] < -0.65 and 5.5 < t[k] < 7.0
    assert np.abs(lag).max() < 0.8
    assert np.abs(lag[t > T_S]).max() < 0.01
    assert stiffened.equilibrium_residual < 1e-8  # the check holds for the linear statics


def test_spinup_without_stiffening_lags_far_more():
    """Without stiffening (10 ms output, 5 elements): the in-plane bending is unstable above 2.91 rad/s;
    the lag passes -1.5 m near 7 s and grows without bound (-5.2e24 m at 20 s with 10 elements), against
    the stiffened minimum of -0.752 m."""
    fast = {**FAST, "trajectory.output_step_s": 0.01, "analysis.geometric_stiffness": False}
    t, lag = _lag(flexpin.analyze(flexpin.load_study(SPINUP, fast)))
    assert lag[t < 8.0].min() < -1.5
    assert np.abs(lag[t > T_S]).max() > 10.0


def test_centrifugal_tension_is_the_spinning_beams(stiffened):
    """After T the hub spins at W: each element's axial force is the mean of rho A W^2 (L^2 - x^2) / 2 at
    its ends (to 1e-6 of the root tension)."""
    s = _at_the_end(stiffened)
    k = 0  # t = 20 s, uniform spin
    _, axial = with_geometric(s)
    link = s.links[0]
    L, x = link.length_m, link.s_m
    rho_a = 2766.67 * 7.2968e-5
    tension = rho_a * W**2 * (L**2 - x**2) / 2
    expected = 0.5 * (tension[:-1] + tension[1:])
    assert np.allclose(axial[k, link.elements], expected, rtol=0, atol=1e-6 * tension[0])


def test_geometric_stiffness_follows_southwell(stiffened):
    """K + K_G of the uniformly spinning beam, frozen at one sample (no spin softening: the flapwise
    problem). K_G is linear in the tension, so (Omega / W)^2 K_G is that of speed Omega. In units of
    sqrt(EI / (rho A L^4)) = 0.828 rad/s: at speed 1 the first frequency is 3.6816 (clamped-free beam
    rotating about its root; omega^2 = omega_0^2 + alpha Omega^2, Southwell alpha = 1.193), at speed 2
    it is 4.1373 (to 0.2 %; 5 elements give 3.6809 and 4.1345). At W itself (speed 7.25) the effective
    alpha has fallen to 1.144 (1.151 converged): Southwell's relation is a low-speed slope."""
    s = _at_the_end(stiffened)
    k = 0  # t = 20 s, uniform spin at W
    geo, _ = with_geometric(s)
    K, K_G, M = s.K[k], geo.K[k] - s.K[k], s.M[k]
    unit = np.sqrt(6.8952e10 * 8.2189e-9 / (2766.67 * 7.2968e-5 * 8.0**4))  # [rad/s]
    w0 = 2 * np.pi * fem.frequencies(K, M, 1)[0]
    assert w0 / unit == pytest.approx(1.8751**2, rel=1e-3)
    for speed, expected in ((1.0, 3.6816), (2.0, 4.1373)):
        omega = speed * unit
        w = 2 * np.pi * fem.frequencies(K + (omega / W) ** 2 * K_G, M, 1)[0]
        assert w / unit == pytest.approx(expected, rel=2e-3)
    w1 = 2 * np.pi * fem.frequencies(K + (unit / W) ** 2 * K_G, M, 1)[0]
    assert (w1**2 - w0**2) / unit**2 == pytest.approx(1.193, rel=0.01)
    assert np.all(fem.frequencies(geo.K[k], M, 3) > fem.frequencies(K, M, 3))


@pytest.mark.slow
def test_spinup_at_the_examples_step_matches_the_reference():
    """At the example's 10 ms output (10 elements, 96 Newmark steps per third-mode period, the step maps cubic
    between the samples) the minimum is within 1 % and 0.05 s of the 1 ms reference (-0.7536 m, 6.547 s);
    measured -0.7519 m at 6.53 s."""
    t, lag = _lag(flexpin.analyze(flexpin.load_study(SPINUP, {"analysis.geometric_stiffness": True})))
    k = int(np.argmin(lag))
    assert lag[k] == pytest.approx(-0.7536, rel=0.01)
    assert t[k] == pytest.approx(6.547, abs=0.05)
    assert np.abs(lag[t > T_S]).max() < 0.01


@pytest.mark.parametrize("name", ["beam8_w4", "beam8_w6", "beam10_w4", "beam10_w6"])
def test_the_example_studies_load_and_their_hub_files_follow_the_closed_form(name):
    """Each study of examples/spinup loads; its file's hub angle ends at W (20 s - T / 2)."""
    study = flexpin.load_study(EXAMPLES / "spinup" / f"{name}.toml")
    w = float(name[-1])
    table = study.trajectory.move.table
    assert table.time_s[-1] == pytest.approx(20.0)
    assert table.q[-1, 0] == pytest.approx(w * (20.0 - T_S / 2), rel=1e-12)
    assert study.analysis.geometric_stiffness
