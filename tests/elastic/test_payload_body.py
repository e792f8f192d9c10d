"""The payload body in the FE model: a rigid body on the end node.

Physics checked: the clamped cantilever with a tip mass against its frequency equation
``1 + cos(bL) cosh(bL) + (m / (rho A L)) bL (cos(bL) sinh(bL) - sin(bL) cosh(bL)) = 0``; the same
cantilever held still under gravity against ``P L^3 / 3EI`` (and the moment of an offset centre of
mass, ``P d L^2 / 2EI``); the equilibrium of the cut wrenches with RNEA's on the seed arm (planar and
with a full inertia) and on the UR5, whose end frame lies past rigid wrist links. Measured with 12
elements: 4e-8 and 5e-9 off the frequency equation, 2e-12 off the static answer (the tolerances are
the stated ones: 0.5 % and 1 %).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

import flexpin
from flexpin.analysis import natural_frequencies
from tests.helpers import DATA, EXAMPLES

L_M, E_PA, RHO, SIDE_M = 0.4, 200e9, 7800.0, 0.01
AREA, I_M4 = SIDE_M**2, SIDE_M**4 / 12
BEAM_MASS = RHO * AREA * L_M


def cantilever(tmp_path: Path, gravity: float = 0.0, method: str = "periodic") -> Path:
    """The hub arm of tests/data: its link "arm" a steel cantilever clamped at j2, along x at t = 0.

    The rigid hub stands along y; the tip runs a small circle very slowly (no motion effect).
    """
    text = f"""
[robot]
urdf = "{(DATA / "cantilever.urdf").as_posix()}"
end_frame = "tip"
gravity_m_s2 = [0.0, {-gravity}, 0.0]
initial_q_rad = [1.5707963267948966, -1.5707963267948966]
[material]
youngs_modulus_pa = {E_PA}
density_kg_m3 = {RHO}
poisson_ratio = 0.3
[section]
shape = "square"
area_m2 = {AREA}
[links]
flexible = ["arm"]
elements = 12
mass = "section"
[trajectory]
kind = "circle"
center_m = [{L_M - 0.01}, 0.1, 0.0]
radius_m = 0.01
speed_cpm = 1e-3
samples = 8
[payload]
kind = "none"
[analysis]
method = "{method}"
"""
    path = tmp_path / "cantilever.toml"
    path.write_text(text)
    return path


def tip_mass_frequency_hz(ratio: float) -> float:
    """First root of the tip-mass cantilever's frequency equation, as a frequency [Hz]."""

    def equation(x: float) -> float:
        return (
            1
            + math.cos(x) * math.cosh(x)
            + ratio * x * (math.cos(x) * math.sinh(x) - math.sin(x) * math.cosh(x))
        )

    bl = brentq(equation, 0.1, 1.8751)  # below the bare cantilever's 1.8751
    return bl**2 / L_M**2 * math.sqrt(E_PA * I_M4 / (RHO * AREA)) / (2 * math.pi)


@pytest.mark.parametrize("ratio", [0.5, 2.0])
def test_tip_mass_cantilever_first_frequency_against_the_frequency_equation(tmp_path, ratio):
    path = cantilever(tmp_path)
    study = flexpin.load_study(path, {"payload.mass_kg": ratio * BEAM_MASS})
    got = natural_frequencies(study)["arm_frequencies_hz"][0]
    want = tip_mass_frequency_hz(ratio)
    assert got == pytest.approx(want, rel=5e-3)
    bare = natural_frequencies(flexpin.load_study(path))["arm_frequencies_hz"][0]
    assert got < 0.8 * bare  # the body lowers the frequency (0.5: by 35 %, 2: by 60 %)


def test_held_still_under_gravity_the_tip_deflects_by_the_static_cantilever_answer(tmp_path):
    """Quasistatic, a very slow path: at t = 0 the link lies along x, gravity along -y.

    Beam weight w = rho A g, tip load P = m g and, with the centre of mass d along the beam past the tip,
    the moment P d: tip deflection P L^3 / 3EI + P d L^2 / 2EI + w L^4 / 8EI, each part checked.
    """
    g, m, d = 9.81, 1.5, 0.05
    EI, P, w = E_PA * I_M4, m * g, RHO * AREA * g
    path = cantilever(tmp_path, gravity=g, method="quasistatic")
    bare = flexpin.analyze(flexpin.load_study(path))
    point = flexpin.analyze(flexpin.load_study(path, {"payload.mass_kg": m}))
    offset = flexpin.analyze(flexpin.load_study(path, {"payload.mass_kg": m, "payload.com_m": [d, 0.0, 0.0]}))
    assert bare.deflection_m[0, 1] == pytest.approx(-w * L_M**4 / (8 * EI), rel=1e-2)
    by_body = point.deflection_m[0, 1] - bare.deflection_m[0, 1]
    assert by_body == pytest.approx(-P * L_M**3 / (3 * EI), rel=1e-2)
    by_offset = offset.deflection_m[0, 1] - point.deflection_m[0, 1]
    assert by_offset == pytest.approx(-P * d * L_M**2 / (2 * EI), rel=1e-2)
    want = -(P * L_M**3 / (3 * EI) + w * L_M**4 / (8 * EI))
    assert point.deflection_m[0, 1] == pytest.approx(want, rel=1e-2)
    for r in (bare, point, offset):
        assert r.equilibrium_residual < 1e-8


FULL = {
    "payload.mass_kg": 2.0,
    "payload.com_m": [0.03, -0.02, 0.05],
    "payload.inertia_kg_m2": [0.02, 0.03, 0.025, 0.004, -0.003, 0.002],
}


@pytest.mark.parametrize(
    "body",
    [
        {"payload.mass_kg": 2.0},
        {
            "payload.mass_kg": 2.0,
            "payload.com_m": [0.04, 0.01, 0.0],
            "payload.inertia_kg_m2": [0.002, 0.002, 0.003, 0.0, 0.0, 0.0],
        },
        FULL,
    ],
    ids=["point", "planar-body", "full-inertia"],
)
def test_seed_circle_periodic_with_a_payload_body_keeps_the_equilibrium(body):
    study = flexpin.load_study(EXAMPLES / "seed_circle.toml", {"analysis.steps_per_period": 128, **body})
    r = flexpin.analyze(study)
    assert r.equilibrium_residual < 1e-8
    plain = flexpin.analyze(
        flexpin.load_study(EXAMPLES / "seed_circle.toml", {"analysis.steps_per_period": 128})
    )
    assert r.arm_frequencies_hz[0] < 0.6 * plain.arm_frequencies_hz[0]
    assert r.max_abs_deflection_m > plain.max_abs_deflection_m


def test_ur5_with_a_payload_body_past_the_rigid_wrist_keeps_the_equilibrium():
    over = {"trajectory.samples": 16, "analysis.steps_per_period": 256, "analysis.method": "quasistatic"}
    r = flexpin.analyze(flexpin.load_study(EXAMPLES / "ur5_line.toml", {**over, **FULL}))
    plain = flexpin.analyze(flexpin.load_study(EXAMPLES / "ur5_line.toml", over))
    assert r.equilibrium_residual < 1e-8
    assert r.arm_frequencies_hz[0] < plain.arm_frequencies_hz[0]
    assert np.abs(r.deflection_m).max() > np.abs(plain.deflection_m).max()
