"""The decks' contents (no FE program needed): sets, sections, supports, loads; the .dat reader; errors."""

import re

import numpy as np
import pytest

from flexpin.analysis.pipeline import analyze
from flexpin.errors import ModelError, UsageError
from flexpin.export import FORMATS, apdl_script, ccx_deck, deck_files, deck_model, read_dat
from flexpin.export.sections import solid_section
from flexpin.fem import BeamProperties
from flexpin.study import load_study, with_overrides

DAT = """
 displacements (vx,vy,vz) for set NALL and time  0.1000000E+01

         1  0.000000E+00  0.000000E+00  0.000000E+00
         2  2.122072E-05 -1.218898E-05  0.000000E+00

     E I G E N V A L U E   O U T P U T

 MODE NO    EIGENVALUE                       FREQUENCY
                                     REAL PART            IMAGINARY PART
                           (RAD/TIME)      (CYCLES/TIME     (RAD/TIME)

      1   0.9560212E+05   0.3091959E+03   0.4921006E+02   0.0000000E+00
      2   0.7552089E+06   0.8690276E+03   0.1383100E+03   0.0000000E+00

     P A R T I C I P A T I O N   F A C T O R S

      1   0.6993108E+00  -0.3514355E+01  -0.7075085E-04  -0.7191731E-05  -0.2366408E-03  -0.1396650E+01

                    E I G E N V A L U E    N U M B E R     1

 displacements (vx,vy,vz) for set NALL and time  0.2000000E+01

         1  9.000000E+00  9.000000E+00  9.000000E+00
"""


@pytest.fixture(scope="module")
def seed():
    return analyze(
        with_overrides(load_study(None), {"analysis.method": "quasistatic", "analysis.in_plane_only": True})
    )


def test_read_dat_takes_the_static_block_and_the_eigenvalues():
    disp, freqs = read_dat(DAT)
    assert sorted(disp) == [1, 2]
    np.testing.assert_allclose(disp[2], [2.122072e-05, -1.218898e-05, 0.0])
    np.testing.assert_allclose(freqs, [49.21006, 138.31])
    with pytest.raises(ModelError, match="no displacements"):
        read_dat("nothing here\n")


def test_ccx_deck_holds_uz_of_every_node_and_carries_the_loads(seed):
    model = deck_model(seed.structure, 4)
    text, notes = ccx_deck(model)
    assert notes == []
    n = len(model.nodes_m)
    held = text.split("*BOUNDARY\n")[1].split("*STEP")[0]
    boundary = re.findall(r"^(\d+), (\d), (\d)$", held, flags=re.M)
    assert ("1", "1", "6") in boundary
    assert sorted(int(i) for i, a, b in boundary if (a, b) == ("3", "3")) == list(range(2, n + 1))
    assert all((a, b) in {("1", "6"), ("3", "3")} for _, a, b in boundary)
    assert text.count("TYPE=B31") == 2 and text.count("SECTION=RECT") == 2
    assert "*STATIC" in text and "*FREQUENCY" in text and "*NODE PRINT, NSET=NALL" in text
    cload = text.split("*CLOAD\n")[1].split("*NODE PRINT")[0]
    total = np.zeros(6)
    for line in cload.strip().splitlines():
        node, dof, value = line.split(", ")
        total[int(dof) - 1] += float(value)
    # the clamped base's share is left out (it is held); the rest sums to the deck's loads
    np.testing.assert_allclose(total, model.loads[1:].sum(axis=0), rtol=1e-9, atol=1e-9)


def test_deck_loads_are_flexpins_load_vector(seed):
    """The deck's nodal loads, mapped to the free dofs, are the structure's F at that sample."""
    from flexpin import fem

    s = seed.structure
    model = deck_model(s, 5)
    F = fem.nodal_loads(s.frame, model.loads[:, [0, 1, 5]])[0]
    np.testing.assert_allclose(F, s.F[5], rtol=1e-10, atol=1e-10 * np.abs(s.F[5]).max())


def test_apdl_script(seed):
    model = deck_model(seed.structure, 0)
    text, notes = apdl_script(model)
    assert notes == []
    for word in ("ET, 1, BEAM188", "SECTYPE, 1, BEAM, ASEC", "SECTYPE, 2, BEAM, ASEC", "ANTYPE, STATIC"):
        assert word in text
    assert "ANTYPE, MODAL" in text and "MODOPT, LANB, 6" in text
    assert text.count("\nEN, ") == len(model.elements)
    assert "D, 1, ALL, 0" in text
    assert text.count(", UZ, 0") == len(model.nodes_m) - 1


def test_deck_files_names_and_sample_checks(seed):
    files, _ = deck_files(seed.structure, 2, seed.stride, tuple(FORMATS), "t")
    assert sorted(files) == ["arm.apdl", "arm.inp"]
    for bad in (-1, 32, True, 1.5):
        with pytest.raises(UsageError, match="--sample"):
            deck_files(seed.structure, bad, seed.stride, ("ccx",), "t")  # type: ignore[arg-type]
    with pytest.raises(UsageError, match="--format"):
        deck_files(seed.structure, 0, seed.stride, ("nastran",), "t")


def test_sections_other_than_solid_ones_are_refused_by_name():
    tube = BeamProperties(200e9, 80e9, 7800.0, 1e-4, 2e-8, 2e-8, 4e-8)
    with pytest.raises(ModelError, match="link link2: the section .* neither a solid rectangle nor"):
        solid_section(tube, "link2")
    r = 0.01
    circle = BeamProperties(
        200e9, 80e9, 7800.0, np.pi * r**2, np.pi * r**4 / 4, np.pi * r**4 / 4, np.pi * r**4 / 2
    )
    assert solid_section(circle, "x") == ("CIRC", (pytest.approx(r),))


def test_joint_springs_are_refused(tmp_path):
    study = with_overrides(
        load_study(None),
        {
            "analysis.method": "quasistatic",
            "analysis.in_plane_only": True,
            "joints.stiffness_nm_rad": {"j3": 5e3},
        },
    )
    structure = analyze(study).structure
    with pytest.raises(ModelError, match="joint springs"):
        deck_model(structure, 0)
