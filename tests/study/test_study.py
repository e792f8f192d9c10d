"""Study parsing: defaults, --set overrides (create, override, type-check), length keys."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from flexpin.errors import StudyError
from flexpin.robot import build_arm
from flexpin.study import load_study, parse_assignment
from tests.helpers import EXAMPLES


def test_embedded_default_is_the_seed_circle():
    s = load_study()
    assert s.trajectory.kind == "circle" and s.trajectory.period_s == pytest.approx(0.1)
    assert s.raw["material"]["shear_modulus_pa"] == pytest.approx(200e9 / 2.7)
    assert s.raw == load_study(EXAMPLES / "seed_circle.toml").raw | {"robot": s.raw["robot"]}


def test_set_creates_overrides_and_type_checks():
    s = load_study(
        EXAMPLES / "seed_line.toml", dict([parse_assignment("geometry.link_lengths_m.link2=0.35")])
    )
    assert s.robot.link_lengths_m == {"link2": 0.35}
    s = load_study(None, dict([parse_assignment("section.area_m2=1050e-6")]))
    assert s.section.area_m2 == 1050e-6
    with pytest.raises(StudyError, match="section.area_m2 must be a number"):
        load_study(None, dict([parse_assignment("section.area_m2=big")]))
    with pytest.raises(StudyError, match="links.elements must be an integer"):
        load_study(None, {"links.elements": 2.5})
    with pytest.raises(StudyError, match="is a value, not a table"):
        load_study(None, {"section.area_m2.x": 1})


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_assignment_reads_toml_numbers(x):
    key, value = parse_assignment(f"a.b={x!r}")
    assert key == "a.b" and value == x


@given(st.text(alphabet="abcdefghij_", min_size=1))
def test_assignment_falls_back_to_bare_strings(word):
    if word in ("inf", "nan", "true", "false"):
        return
    assert parse_assignment(f"k={word}")[1] == word


@pytest.mark.parametrize("value", [-1.0, 0.0, math.nan, math.inf])
def test_non_physical_values(value):
    for key in (
        "section.area_m2",
        "material.youngs_modulus_pa",
        "material.density_kg_m3",
        "trajectory.speed_cpm",
    ):
        with pytest.raises(StudyError, match=key.split(".")[-1]):
            load_study(None, {key: value})


def test_unknown_key_suggests_the_nearest():
    with pytest.raises(StudyError, match="did you mean 'trajectory.radius_m'"):
        load_study(None, {"trajectory.radius": 0.1})


def test_length_keys_move_joints_and_rebuild_inertias():
    arm = build_arm(load_study(EXAMPLES / "seed_circle.toml", {"geometry.link_lengths_m.link3": 0.5}))
    assert arm.model.frames[arm.end_frame_id].placement.translation[0] == pytest.approx(0.5)
    assert arm.model.inertias[2].mass == pytest.approx(7800 * 500e-6 * 0.5)
    arm = build_arm(
        load_study(EXAMPLES / "seed_circle.toml", {"geometry.length_ratio": 2.0, "links.mass": "urdf"})
    )
    l2, l3 = (b.length_m for b in arm.beams)
    assert l2 + l3 == pytest.approx(0.7) and l3 / l2 == pytest.approx(2.0)
    np.testing.assert_allclose(arm.model.jointPlacements[2].translation, [0.7 / 3, 0, 0], atol=1e-15)
    assert arm.model.inertias[2].mass == pytest.approx(2.0)  # urdf mode keeps the mass
    assert arm.model.inertias[2].lever[0] == pytest.approx(0.7 * 2 / 3 / 2)
    assert arm.model.inertias[2].inertia[2, 2] == pytest.approx(0.02667 * (0.7 * 2 / 3 / 0.4) ** 2, rel=1e-3)
    with pytest.raises(StudyError, match="not both"):
        load_study(None, {"geometry.length_ratio": 2.0, "geometry.link_lengths_m.link2": 0.3})


def test_a_misspelt_section_key_suggests_the_nearest():
    import pytest

    from flexpin.errors import StudyError
    from flexpin.study import load_study

    with pytest.raises(StudyError, match="did you mean 'area_m2'"):
        load_study(None, {"section.aera_m2": 1e-4})
