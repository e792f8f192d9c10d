"""CalculiX on the exported decks against flexpin's own solution of the same sample.

CalculiX expands each B31 beam into solid elements: bending agrees with Euler-Bernoulli to well under
2 %, the elbow of a folded arm is a little stiffer (the expanded sections meet in a rigid knot), and the
solid section twists without warping (its torsion constant is the polar moment, 19 % above a square's
Saint-Venant J): see docs/export.md.
"""

import dataclasses

import numpy as np
import pytest

from flexpin import fem
from flexpin.analysis.pipeline import analyze
from flexpin.export import DeckModel, apdl_script, ccx_deck, deck_model, reference_solution
from flexpin.study import load_study, with_overrides

from ..helpers import EXAMPLES, three_link_study
from ._ccx import needs_ccx, run_ccx

SIDE = 500e-6**0.5


def _seed(**overrides: object):
    """The seed arm at one sample: its planar model (the in-plane response, as the paper's FE model)
    unless ``analysis.spatial`` is given."""
    planar = {} if "analysis.spatial" in overrides else {"analysis.in_plane_only": True}
    study = with_overrides(load_study(None), {"analysis.method": "quasistatic", **planar, **overrides})
    return analyze(study).structure


@pytest.fixture(scope="module")
def planar():
    return _seed()


@pytest.fixture(scope="module")
def spatial():
    return _seed(**{"analysis.spatial": True})


def _node_errors(u_ccx: np.ndarray, u: np.ndarray) -> np.ndarray:
    """|u_ccx - u| / |u| of every node that moves (the clamped base is left out)."""
    norm = np.linalg.norm(u, axis=1)
    moving = norm > 1e-9 * norm.max()
    return np.linalg.norm(u_ccx - u, axis=1)[moving] / norm[moving]


def _cantilever(elements: int = 8, length: float = 0.4) -> DeckModel:
    n = elements + 1
    nodes = np.zeros((n, 3))
    nodes[:, 0] = np.linspace(0.0, length, n)
    prop = fem.BeamProperties(
        200e9, 200e9 / 2.7, 7800.0, SIDE**2, SIDE**4 / 12, SIDE**4 / 12, 0.1406 * SIDE**4
    )
    loads = np.zeros((n, 6))
    loads[-1, 1] = 10.0
    return DeckModel(
        sample=0,
        planar=False,
        nodes_m=nodes,
        elements=np.array([(i, i + 1) for i in range(elements)]),
        element_axes=np.broadcast_to(np.eye(3), (elements, 3, 3)).copy(),
        properties=(prop,) * elements,
        links=(("beam", np.arange(elements)),),
        clamped=(0,),
        body_nodes=(),
        body_masses=np.zeros((0, 6, 6)),
        loads=loads,
    )


@needs_ccx
def test_cantilever_frequency_and_tip_deflection(tmp_path):
    model = _cantilever()
    u, freqs = run_ccx(ccx_deck(model)[0], tmp_path)
    L, E, inertia, mu = 0.4, 200e9, SIDE**4 / 12, 7800.0 * SIDE**2
    euler_bernoulli = 1.875104**2 / (2 * np.pi * L**2) * np.sqrt(E * inertia / mu)  # 114.32 Hz
    assert euler_bernoulli == pytest.approx(114.32, abs=0.01)
    assert freqs[0] == pytest.approx(114.49, abs=0.01)
    assert abs(freqs[0] / euler_bernoulli - 1) < 0.002
    assert u[-1, 1] == pytest.approx(10.0 * L**3 / (3 * E * inertia), rel=0.005)


@needs_ccx
@pytest.mark.parametrize("k", [0, 8])
def test_planar_seed_arm_against_flexpin(planar, tmp_path, k):
    """The planar deck (uz held at every node): every node's deflection and three frequencies within 2 %."""
    u_ccx, f_ccx = run_ccx(ccx_deck(deck_model(planar, k))[0], tmp_path)
    u, f = reference_solution(planar, k, 3)
    assert np.max(_node_errors(u_ccx, u)) < 0.02
    assert np.max(np.abs(f_ccx[:3] / f - 1)) < 0.02
    assert np.all(f_ccx[:3] > f)  # the expanded solids are a little stiffer
    if k == 0:  # the right-angled elbow of the first pose
        np.testing.assert_allclose(f_ccx[:3], [49.21, 138.31, 578.27], rtol=2e-4)
        np.testing.assert_allclose(f, [49.07, 137.00, 574.87], rtol=2e-4)


@needs_ccx
def test_planar_deck_with_rotations_held_too(planar, tmp_path):
    """Holding rx, ry as well as uz changes nothing here (the deck holds uz only); holding rz too fails."""
    text, _ = ccx_deck(deck_model(planar, 0))
    lines = text.splitlines()
    at = lines.index("*BOUNDARY")
    wrong = lines[: at + 1] + [line.replace(", 3, 3", ", 3, 5") for line in lines[at + 1 :]]
    _, f_more = run_ccx("\n".join(wrong) + "\n", tmp_path)
    np.testing.assert_allclose(f_more[:3], [49.21, 138.31, 578.27], rtol=2e-4)


@needs_ccx
@pytest.mark.parametrize("k", [0, 8])
def test_spatial_seed_arm_against_flexpin(spatial, tmp_path, k):
    """The spatial model: deflections and the in-plane modes within 2 %; the out-of-plane mode comes first.

    That mode twists the first link; CalculiX's solid section twists with the polar moment A^2 / 6
    (19 % above the square's J = 0.1406 A^2), and flexpin with J = A^2 / 6 agrees with it within 2 %.
    """
    u_ccx, f_ccx = run_ccx(ccx_deck(deck_model(spatial, k))[0], tmp_path)
    u, f = reference_solution(spatial, k, 4)
    assert np.max(_node_errors(u_ccx, u)) < 0.02
    assert np.max(np.abs(f_ccx[1:3] / f[1:3] - 1)) < 0.02  # in-plane modes
    assert f_ccx[0] / f[0] - 1 > 0.04  # torsion: no warping in the expanded solid
    if k == 0:
        assert f_ccx[0] == pytest.approx(44.66, abs=0.01)
    polar = _seed(
        **{
            "analysis.spatial": True,
            "section.shape": "custom",
            "section.area_m2": SIDE**2,
            "section.iy_m4": SIDE**4 / 12,
            "section.iz_m4": SIDE**4 / 12,
            "section.j_m4": SIDE**4 / 6,
            "section.extreme_y_m": SIDE / 2,
            "section.extreme_z_m": SIDE / 2,
        }
    )
    _, f_polar = reference_solution(polar, k, 4)
    assert np.max(np.abs(f_ccx[:4] / f_polar - 1)) < 0.02


@needs_ccx
def test_loads_without_moments_still_agree(planar, tmp_path):
    """The consistent moments are not what differs: forces alone give the same agreement."""
    model = deck_model(planar, 8)
    loads = model.loads.copy()
    loads[:, 3:] = 0.0
    u_ccx, _ = run_ccx(ccx_deck(dataclasses.replace(model, loads=loads))[0], tmp_path)
    F = fem.nodal_loads(planar.frame, loads[:, [0, 1, 5]])[0]
    u = fem.expand(planar.frame, fem.static(planar.K[8], F))[:, :2]
    assert np.max(_node_errors(u_ccx[:, :2], u)) < 0.02


@needs_ccx
def test_three_link_arm_with_gravity_and_bodies(tmp_path):
    """Gravity in the plane and rigid bodies on nodes: the static deflection within 2 %.

    The deck's bodies are point masses (CalculiX has no rotary inertia element; the notes say so), so
    only the static step is compared.
    """
    study = with_overrides(load_study(three_link_study(tmp_path)), {"analysis.method": "quasistatic"})
    structure = analyze(study).structure
    text, notes = ccx_deck(deck_model(structure, 6))
    assert "*MASS" in text and notes and all("rotary inertia" in n for n in notes)
    u_ccx, _ = run_ccx(text, tmp_path / "ccx")
    u, _ = reference_solution(structure, 6, 3)
    assert np.max(_node_errors(u_ccx, u)) < 0.02


def _panda_square(tmp_path, section: str):
    text = (EXAMPLES / "panda_circle.toml").read_text()
    tube = 'shape = "tube"\nouter_diameter_m = 0.07\nwall_m = 0.004'
    assert tube in text
    (tmp_path / "panda.toml").write_text(text.replace(tube, section))
    study = with_overrides(load_study(tmp_path / "panda.toml"), {"analysis.method": "quasistatic"})
    return analyze(study).structure


@needs_ccx
def test_spatial_arm_with_a_rigid_link(tmp_path):
    """The Panda (square links 2 and 4, a rigid link between them, gravity, payload, rigid bodies).

    Its deck has the rigid link as a stiff massless beam. The static deflection agrees within 2 % at
    the first pose and within 8 % over the path (6 % with J = A^2 / 6): CalculiX's solid sections twist
    without warping and its beam junctions are rigid knots (docs/export.md).
    """
    side = 1e-3**0.5
    square = _panda_square(tmp_path, 'shape = "square"\narea_m2 = 1e-3')
    assert len(square.rigid_links) == 1 and not square.planar
    text, notes = ccx_deck(deck_model(square, 0))
    assert "ELSET=RIGID1" in text and notes
    master, slave = square.rigid_links[0].master, square.rigid_links[0].slave
    assert f"CERIG, {master + 1}, {slave + 1}, ALL" in apdl_script(deck_model(square, 0))[0]
    errors = {}
    for k in (0, 22):
        u_ccx, _ = run_ccx(ccx_deck(deck_model(square, k))[0], tmp_path / f"s{k}")
        errors[k] = np.max(_node_errors(u_ccx, reference_solution(square, k)[0]))
    assert errors[0] < 0.02
    assert 0.05 < errors[22] < 0.085
    polar = _panda_square(
        tmp_path,
        f'shape = "custom"\narea_m2 = 1e-3\niy_m4 = {side**4 / 12!r}\niz_m4 = {side**4 / 12!r}\n'
        f"j_m4 = {side**4 / 6!r}\nextreme_y_m = {side / 2!r}\nextreme_z_m = {side / 2!r}",
    )
    u_ccx, _ = run_ccx(ccx_deck(deck_model(polar, 22))[0], tmp_path / "p22")
    assert np.max(_node_errors(u_ccx, reference_solution(polar, 22)[0])) < 0.06
