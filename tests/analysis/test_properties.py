"""Property-based tests (hypothesis): bad input only ever raises FlexpinError; random planar arms obey
equilibrium (residual < 1e-9) and the quasi-static deviation scales exactly like 1/E.
"""

import contextlib
import copy
import math
import os
import tomllib
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from flexpin.analysis import analyze
from flexpin.errors import FlexpinError, IKNotConverged
from flexpin.study import TABLES, load_study, parse_assignment, parse_study
from tests.helpers import EXAMPLES

SEED = EXAMPLES / "seed_circle.toml"
SEED_TABLES = tomllib.loads(SEED.read_text())
FUZZ = settings(
    max_examples=int(os.environ.get("FLEXPIN_FUZZ_EXAMPLES", "60")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)

scalars = st.one_of(
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.text(max_size=12),
)
values = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=3),
    max_leaves=8,
)


def _keys(node, prefix=""):
    out = []
    for k, v in node.items():
        key = f"{prefix}.{k}" if prefix else k
        out.append(key)
        if isinstance(v, dict):
            out += _keys(v, key)
    return out


KNOWN = _keys(SEED_TABLES) + [
    "section.shape",
    "section.side_m",
    "section.diameter_m",
    "links.link3.section",
    "links.link2.elements",
    "geometry.length_ratio",
    "geometry.link_lengths_m.link2",
    "joints.stiffness_nm_rad.j3",
    "trajectory.kind",
    "trajectory.start_m",
    "trajectory.points_m",
    "payload.force_n",
    "analysis.steps_per_period",
    "analysis.cycles",
    "analysis.modes",
    "links.link3.from_frame",
    "robot.initial_q_rad",
]
keys = st.one_of(st.sampled_from(KNOWN), st.text(min_size=1, max_size=10).filter(lambda k: "." not in k))


def _only_flexpin_errors(call):
    with contextlib.suppress(FlexpinError):
        call()


@FUZZ
@given(st.lists(st.tuples(keys, values), min_size=1, max_size=3))
def test_mutated_study_tables_raise_only_flexpin_errors(changes):
    tables = copy.deepcopy(SEED_TABLES)
    overrides = {}
    for key, value in changes:
        overrides[key] = value
    _only_flexpin_errors(lambda: parse_study(tables, SEED, overrides))


@FUZZ
@given(st.dictionaries(st.sampled_from(TABLES) | st.text(max_size=6), values, max_size=4))
def test_random_study_tables_raise_only_flexpin_errors(tables):
    _only_flexpin_errors(lambda: parse_study(tables, SEED))


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(KNOWN) | st.text(max_size=8), st.text(max_size=16)), max_size=3))
def test_random_set_strings_raise_only_flexpin_errors(pairs):
    def run():
        overrides = dict(parse_assignment(f"{k}={v}") for k, v in pairs)
        load_study(SEED, overrides)

    _only_flexpin_errors(run)


def _planar_urdf(lengths):
    parts = ['<?xml version="1.0"?>\n<robot name="random_arm">\n<link name="base"/>']
    parent, x = "base", 0.0
    for i, length in enumerate(lengths):
        parts.append(
            f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="{x} 0 0"/><axis xyz="0 0 1"/>'
            '<limit lower="-6.3" upper="6.3" effort="100" velocity="10"/></joint>'
            f'<link name="l{i}"><inertial><origin xyz="{length / 2} 0 0"/><mass value="1"/>'
            '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
        )
        parent, x = f"l{i}", length
    parts.append(
        f'<joint name="tip_joint" type="fixed"><parent link="{parent}"/><child link="tip"/>'
        f'<origin xyz="{x} 0 0"/></joint><link name="tip"/></robot>'
    )
    return "\n".join(parts)


def _fk(lengths, q):
    angle, p = 0.0, np.zeros(2)
    for length, qi in zip(lengths, q, strict=True):
        angle += qi
        p = p + length * np.array([math.cos(angle), math.sin(angle)])
    return p


arms = st.integers(2, 4).flatmap(
    lambda n: st.tuples(
        st.lists(st.floats(0.1, 0.5), min_size=n, max_size=n),  # link lengths [m]
        st.lists(st.floats(0.4, 1.8), min_size=n, max_size=n),  # joint angles at t = 0 [rad]
        st.sampled_from(["square", "circle"]),
        st.floats(2e-4, 2e-3),  # area [m^2]
        st.floats(0.02, 0.12),  # circle radius / reach
        st.floats(0.0, 2 * math.pi),  # start direction
        st.floats(30.0, 600.0),  # speed [cpm]
    )
)


def _arm_study(tmp: Path, arm, youngs_pa=200e9):
    lengths, q0, shape, area, r_rel, phi, cpm = arm
    q0 = [q0[0]] + [(-1) ** i * a for i, a in enumerate(q0[1:])]  # bent, alternating: away from singular
    reach = sum(lengths)
    inner = max(0.0, 2 * max(lengths) - reach)
    p0, r = _fk(lengths, q0), r_rel * reach
    u = np.array([math.cos(phi), math.sin(phi)])
    c = p0 - r * u
    d = float(np.linalg.norm(c))
    assume(d + r < 0.9 * reach and d - r > inner + 0.1 * reach)
    (tmp / "arm.urdf").write_text(_planar_urdf(lengths))
    tables = {
        "robot": {"urdf": "arm.urdf", "end_frame": "tip", "initial_q_rad": q0},
        "material": {"youngs_modulus_pa": youngs_pa, "density_kg_m3": 7800.0, "poisson_ratio": 0.3},
        "section": {"shape": shape, "area_m2": area},
        "links": {"elements": 3, "mass": "section"},
        "trajectory": {
            "kind": "circle",
            "center_m": [c[0], c[1], 0.0],
            "radius_m": r,
            "start_direction": [u[0], u[1], 0.0],
            "speed_cpm": cpm,
            "samples": 8,
        },
        "payload": {"kind": "tangential", "magnitude_n": 20.0},
        "ik": {"max_iterations": 50},
        "analysis": {"method": "quasistatic"},
    }
    return parse_study(tables, tmp / "study.toml")


def _analyze(study):
    """Analyse a random arm; an arm whose posture-held IK cannot follow the path is rejected, not failed.

    A redundant arm keeps its null-space coordinates at their initial values; on that manifold a point
    inside the workspace may be out of reach (Newton then reports IKNotConverged, which is right).
    """
    try:
        return analyze(study)
    except IKNotConverged:
        assume(False)


ARMS = settings(
    max_examples=12,
    deadline=None,
    derandomize=True,  # the same arms on every run: CI is reproducible
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.function_scoped_fixture,
        HealthCheck.filter_too_much,
    ],
)


@ARMS
@given(arms)
def test_random_planar_arm_is_in_equilibrium(tmp_path, arm):
    result = _analyze(_arm_study(tmp_path, arm))
    assert result.equilibrium_residual < 1e-9
    assert np.all(np.isfinite(result.deviation_m)) and result.max_abs_deviation_m > 0


@ARMS
@given(arms, st.floats(1.5, 20.0))
def test_quasistatic_deviation_scales_like_one_over_e(tmp_path, arm, factor):
    soft = _analyze(_arm_study(tmp_path, arm, 70e9))
    stiff = _analyze(_arm_study(tmp_path, arm, 70e9 * factor))
    np.testing.assert_allclose(
        np.asarray(stiff.deflection_m) * factor,
        soft.deflection_m,
        rtol=1e-9,
        atol=1e-12 * np.abs(soft.deflection_m).max(),
    )
    assert math.isclose(stiff.max_abs_deviation_m * factor, soft.max_abs_deviation_m, rel_tol=1e-9)
    np.testing.assert_array_equal(stiff.tau_nm, soft.tau_nm)  # the rigid motion does not depend on E
