"""[payload] body keys: defaults, the resolved study, and one clear StudyError naming the key."""

from __future__ import annotations

import numpy as np
import pytest

import flexpin
from flexpin.errors import StudyError
from tests.helpers import EXAMPLES

SEED = EXAMPLES / "seed_circle.toml"


def test_without_body_keys_the_payload_has_no_body_and_the_resolved_study_is_unchanged():
    study = flexpin.load_study(SEED)
    assert study.payload.mass_kg == 0.0 and not study.payload.has_body
    assert study.raw["payload"] == {"kind": "tangential", "magnitude_n": 50.0}
    np.testing.assert_array_equal(study.payload.inertia_kg_m2, np.zeros((3, 3)))


def test_body_keys_resolve_with_defaults_and_combine_with_a_force_kind():
    study = flexpin.load_study(
        SEED, {"payload.mass_kg": 2.0, "payload.inertia_kg_m2": [1, 2, 2.5, 0.1, 0, 0]}
    )
    p = study.payload
    assert p.kind == "tangential" and p.magnitude_n == 50.0 and p.has_body
    np.testing.assert_array_equal(p.com_m, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(p.inertia_kg_m2, [[1, 0.1, 0], [0.1, 2, 0], [0, 0, 2.5]])
    assert study.raw["payload"] == {
        "kind": "tangential",
        "magnitude_n": 50.0,
        "mass_kg": 2.0,
        "com_m": [0.0, 0.0, 0.0],
        "inertia_kg_m2": [1.0, 2.0, 2.5, 0.1, 0.0, 0.0],
    }
    assert not p.inertia_kg_m2.flags.writeable
    constant = flexpin.load_study(SEED, {"payload.kind": "constant", "payload.mass_kg": 1.0})
    assert constant.payload.kind == "constant" and constant.payload.mass_kg == 1.0


def test_a_seed_inp_study_takes_a_payload_body_but_not_a_force():
    study = flexpin.load_study(EXAMPLES / "seed_inp.toml", {"payload.mass_kg": 2.0})
    assert study.payload.kind == "none" and study.payload.mass_kg == 2.0
    with pytest.raises(StudyError, match=r"payload.magnitude_n: with trajectory.kind = 'seed_inp'") as exc:
        flexpin.load_study(EXAMPLES / "seed_inp.toml", {"payload.magnitude_n": 2.0})
    assert exc.value.key == "payload.magnitude_n"


BAD = {
    "negative mass": (
        {"payload.mass_kg": -1.0},
        "payload.mass_kg",
        r"payload.mass_kg must lie in \[0, 1e\+06\] kg",
    ),
    "com length": (
        {"payload.mass_kg": 1.0, "payload.com_m": [0.0, 1.0]},
        "payload.com_m",
        r"must be 3 numbers",
    ),
    "inertia length": (
        {"payload.mass_kg": 1.0, "payload.inertia_kg_m2": [1.0, 1.0, 1.0]},
        "payload.inertia_kg_m2",
        r"payload.inertia_kg_m2 must be 6 numbers",
    ),
    "not PSD": (
        {"payload.mass_kg": 1.0, "payload.inertia_kg_m2": [1.0, 1.0, 1.0, 2.0, 0.0, 0.0]},
        "payload.inertia_kg_m2",
        r"is not positive semidefinite \(principal moments -1, 1, 3 kg m\^2\)",
    ),
    "triangle": (
        {"payload.mass_kg": 1.0, "payload.inertia_kg_m2": [1.0, 1.0, 3.0, 0.0, 0.0, 0.0]},
        "payload.inertia_kg_m2",
        r"principal moment 3 kg m\^2 exceeds the sum of the other two",
    ),
    "inertia without mass": (
        {"payload.inertia_kg_m2": [1.0, 1.0, 1.0, 0.0, 0.0, 0.0]},
        "payload.inertia_kg_m2",
        r"a payload body without mass has no inertia",
    ),
    "NaN mass": ({"payload.mass_kg": float("nan")}, "payload.mass_kg", r"payload.mass_kg"),
    "string com": ({"payload.mass_kg": 1.0, "payload.com_m": "up"}, "payload.com_m", r"payload.com_m"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_payload_body_is_one_study_error_naming_the_key(case):
    over, key, pattern = BAD[case]
    with pytest.raises(StudyError, match=pattern) as exc:
        flexpin.load_study(SEED, over)
    assert exc.value.key == key
    assert "\n" not in str(exc.value)


def test_a_principal_moment_equal_to_the_sum_of_the_others_is_a_body():
    """A thin plate: Izz = Ixx + Iyy exactly (the triangle inequality's bound) is accepted."""
    study = flexpin.load_study(
        SEED, {"payload.mass_kg": 1.0, "payload.inertia_kg_m2": [0.1, 0.2, 0.3, 0, 0, 0]}
    )
    assert study.payload.inertia_kg_m2[2, 2] == 0.3
