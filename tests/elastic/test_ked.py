"""The whole-arm kineto-elastodynamic analysis: physics checks and convergence."""

from functools import cache
from pathlib import Path

import numpy as np
import pytest

import flexpin
from flexpin import fem
from flexpin.elastic import cut_wrenches

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@cache
def _run(case: str, **over):
    path = None if case == "circle" else EXAMPLES / f"seed_{case}.toml"
    values = {k.replace("__", "."): list(v) if isinstance(v, tuple) else v for k, v in over.items()}
    return flexpin.analyze(flexpin.load_study(path, values))


def _rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


@pytest.mark.parametrize("case", ["circle", "line"])
@pytest.mark.parametrize("mass", ["section", "urdf"])
def test_cut_wrenches_equal_rnea_joint_wrenches(case, mass):
    r = _run(case, links__mass=mass)
    assert r.equilibrium_residual < 1e-8
    cut, ref = cut_wrenches(r.structure, r.rigid)
    # joint A (j3, the second cut): the quasi-static internal wrench equals RNEA's data.f, in the plane
    scale = np.abs(ref[:, 1]).max(axis=0)
    for k in (0, 1, 5):  # fx, fy, mz
        assert np.abs(cut[:, 1, k] - ref[:, 1, k]).max() <= 1e-8 * scale[[0, 1, 5]].max()


def test_cut_wrenches_take_the_quasistatic_solution_when_given():
    st = _run("circle").structure
    every = 4
    u = fem.quasistatic_series(st.K[::every], st.F[::every]).u
    rigid = _run("circle").rigid
    for given, solved in zip(cut_wrenches(st, rigid, every, u), cut_wrenches(st, rigid, every), strict=True):
        np.testing.assert_array_equal(given, solved)
    # the given solution is the one used: a scaled one scales the cut wrenches (not RNEA's)
    cut, ref = cut_wrenches(st, rigid, every)
    cut_scaled, ref_scaled = cut_wrenches(st, rigid, every, 0.5 * u)
    np.testing.assert_array_equal(ref_scaled, ref)
    assert np.abs(cut_scaled - cut).max() > 0.1 * np.abs(cut).max()


@pytest.mark.parametrize("spatial", [False, True])
def test_corotational_damping_is_minus_beta_t_k_w_t(spatial):
    from flexpin.elastic.damping import corotational_damping
    from flexpin.motion.rigidbody import skew

    st = _run("circle", analysis__spatial=spatial).structure
    frame, beta = st.frame, 0.003
    w_loc = np.einsum("neji,nej->nei", st.element_axes, st.element_omega)
    dpn = frame.dpn
    W = np.zeros((*w_loc.shape[:2], 2 * dpn, 2 * dpn))
    for o in range(0, 2 * dpn, 3):
        W[:, :, o : o + 3, o : o + 3] = skew(w_loc)
    if not spatial:  # planar triples are (ux, uy, rz): only the in-plane rotation of (ux, uy)
        W[:, :, 2, :] = W[:, :, :, 2] = W[:, :, 5, :] = W[:, :, :, 5] = 0.0
    plain = -beta * fem.transform_series(frame, frame.k_local @ W, st.element_axes)
    G = corotational_damping(st, beta)
    assert np.abs(G - plain).max() <= 1e-13 * np.abs(plain).max()


def test_equilibrium_check_fails_when_the_beam_mass_differs_from_the_model():
    from dataclasses import replace

    from flexpin.elastic import equilibrium_residual
    from flexpin.elastic.whole_arm import build_structure

    r = _run("circle")
    beams = list(r.arm.beams)
    beams[1] = replace(beams[1], mass_per_length_kg_m=beams[1].mass_per_length_kg_m * 1.01)
    wrong = build_structure(replace(r.arm, beams=tuple(beams)), r.rigid)
    assert equilibrium_residual(wrong, r.rigid) > 1e-3


@pytest.mark.parametrize("case", ["circle", "line"])
def test_mesh_convergence_8_to_16_elements(case):
    coarse = _run(case).max_abs_deviation_m
    fine = _run(case, links__elements=16).max_abs_deviation_m
    assert _rel(coarse, fine) < 0.005


@pytest.mark.parametrize("case", ["circle", "line"])
def test_time_convergence_when_the_internal_resolution_doubles(case):
    base = _run(case)
    finer = _run(case, analysis__steps_per_period=2 * base.stride * base.time_s.size)
    assert _rel(base.max_abs_deviation_m, finer.max_abs_deviation_m) < 0.005


def test_the_line_needs_the_fine_load_resolution():
    """With loads at only the 32 output instants, the switching payload's ringing is missed."""
    fine = _run("line").max_abs_deviation_m
    coarse = _run("line", analysis__steps_per_period=32).max_abs_deviation_m
    assert coarse < 0.8 * fine


def test_slow_motion_periodic_equals_quasistatic():
    periodic = _run("circle", trajectory__speed_cpm=60.0)
    quasi = _run("circle", trajectory__speed_cpm=60.0, analysis__method="quasistatic")
    assert _rel(periodic.max_abs_deviation_m, quasi.max_abs_deviation_m) < 0.01
    # the quasi-static method reports the same arm frequencies, and no damping acts in it
    np.testing.assert_allclose(quasi.arm_frequencies_hz, periodic.arm_frequencies_hz, rtol=1e-10)
    assert quasi.elastic.damping_beta_s == 0.0 < periodic.elastic.damping_beta_s


@pytest.mark.parametrize("case", ["circle", "line"])
def test_long_damped_transient_converges_to_the_periodic_response(case):
    periodic = _run(case)
    transient = _run(case, analysis__method="transient", analysis__cycles=30)
    scale = np.abs(periodic.deviation_m).max()
    assert np.abs(transient.deviation_m - periodic.deviation_m).max() < 1e-3 * scale


def test_damping_changes_the_seed_circle_little():
    low = _run("circle", analysis__damping_ratio=0.01).max_abs_deviation_m
    high = _run("circle", analysis__damping_ratio=0.04).max_abs_deviation_m
    assert low > high  # more damping, less deviation ...
    assert _rel(low, high) < 0.02  # ... but little: the response is mostly quasi-static


def test_arm_held_still_under_a_tip_force_is_two_cantilevers_in_series():
    fx, fy = 30.0, -40.0
    r = _run(
        "circle",
        trajectory__radius_m=1e-7,
        trajectory__speed_cpm=1e-3,
        analysis__method="quasistatic",
        payload__kind="constant",
        payload__force_n=(fx, fy, 0.0),
    )
    st = r.study
    side = np.sqrt(st["section"]["area_m2"])
    E = st["material"]["youngs_modulus_pa"]
    EI, EA = E * side**4 / 12, E * side**2
    q = r.q_rad[0]
    l2, l3 = 0.3, 0.4
    e2 = np.array([np.cos(q[0]), np.sin(q[0])])
    e3 = np.array([np.cos(q[0] + q[1]), np.sin(q[0] + q[1])])

    def perp(e):
        return np.array([-e[1], e[0]])

    F = np.array([fx, fy])
    moment_a = l3 * (F @ perp(e3))  # about A, counter-clockwise
    u_a = (F @ e2) * l2 / EA * e2 + ((F @ perp(e2)) * l2**3 / (3 * EI) + moment_a * l2**2 / (2 * EI)) * perp(
        e2
    )
    theta_a = (F @ perp(e2)) * l2**2 / (2 * EI) + moment_a * l2 / EI
    u_b = (
        u_a + theta_a * l3 * perp(e3) + (F @ e3) * l3 / EA * e3 + (F @ perp(e3)) * l3**3 / (3 * EI) * perp(e3)
    )
    np.testing.assert_allclose(r.deflection_m[:, :2], np.tile(u_b, (r.time_s.size, 1)), rtol=1e-6, atol=1e-12)


def test_a_spinning_arm_keeps_a_steady_deflection_in_its_own_frame():
    """The arm turning rigidly at constant speed: the co-rotational damping must not act.

    In the rotating frame the steady state solves (K - w^2 M P) x = f (P: translations only); the
    damping force vanishes because the deflection does not change in the links' frames.
    """
    r = _run("circle", trajectory__center_m=(0.0, 0.0, 0.0), trajectory__radius_m=0.5)
    st = r.structure
    w = 2 * np.pi * 600.0 / 60.0
    assert np.allclose(np.abs(r.rigid.omega_world[:, 1:, 2]), w, rtol=1e-9)
    P = np.diag([1.0 if k % 3 < 2 else 0.0 for k in range(st.frame.dpn * st.frame.n_nodes)])
    B = st.frame.dof_map[: P.shape[0]].toarray()
    x = np.linalg.solve(st.K[0] - w**2 * B.T @ P @ B @ st.M[0], st.F[0])
    expected = fem.expand(st.frame, x)
    got = fem.expand(st.frame, np.asarray(_solve_periodic_u(r)))[0]
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-3 * np.abs(expected).max())
    section = fem.section_forces(r.elastic.end_forces)
    quasi = fem.section_forces(
        fem.end_forces(st.frame, fem.quasistatic_series(st.K, st.F).u, st.element_axes, st.element_loads)
    )
    assert np.abs(section[..., 0] - quasi[..., 0]).max() < 0.05 * np.abs(quasi[..., 0]).max()
    # plain beta K u' damps the rigid rotation of the deflection through the axial stiffness
    plain = fem.expand(st.frame, np.asarray(_solve_periodic_u(r, corotational=False)))[0]
    assert np.abs(plain - expected).max() > 10 * np.abs(got - expected).max()


def _solve_periodic_u(r, corotational=True):
    from flexpin.elastic.damping import corotational_damping

    st, beta = r.structure, r.elastic.damping_beta_s
    K = st.K + corotational_damping(st, beta) if corotational else st.K
    return fem.periodic_series(st.M, beta * st.K, K, st.F, 0.1).u


@pytest.mark.parametrize(
    ("key", "values", "sign"),
    [
        ("section__area_m2", (400e-6, 700e-6, 1000e-6), -1),
        ("geometry__length_ratio", (1.0, 1.5, 2.0), +1),
        ("trajectory__speed_cpm", (300.0, 600.0, 900.0), +1),
    ],
)
def test_seed_trends_on_the_circle(key, values, sign):
    devs = [_run("circle", **{key: v}).max_abs_deviation_m for v in values]
    assert all(sign * (b - a) > 0 for a, b in zip(devs, devs[1:], strict=False)), devs


def test_the_seed_input_file_gives_the_circle_study():
    inp = flexpin.analyze(flexpin.load_study(EXAMPLES / "seed_inp.toml"))
    circle = _run("circle")
    np.testing.assert_allclose(
        inp.deviation_m, circle.deviation_m, rtol=0, atol=1e-9 * circle.max_abs_deviation_m
    )
    np.testing.assert_allclose(inp.tau_nm, circle.tau_nm, rtol=1e-9, atol=1e-9)


def test_link_table_and_first_frequency_of_a_link_alone():
    r = _run("circle")
    side = np.sqrt(500e-6)
    EI = 200e9 * side**4 / 12
    mu = 7800 * 500e-6
    for name, length in (("link2", 0.3), ("link3", 0.4)):
        link = r.links[name]
        assert link["length_m"] == pytest.approx(length)
        assert link["mass_kg"] == pytest.approx(mu * length)
        exact = 1.87510407**2 / (2 * np.pi * length**2) * np.sqrt(EI / mu)
        assert link["first_frequency_hz"] == pytest.approx(exact, rel=1e-3)
        assert link["max_stress_pa"] > 0 and link["max_tip_deflection_m"] > 0
    # the whole arm's first mode lies far below either link's
    assert r.arm_frequencies_hz[0] < 0.5 * min(link["first_frequency_hz"] for link in r.links.values())


def _link_alone_hz(structure, k):
    """The link as its own clamped FrameStructure, rotated as at the first sample, sparse assembly."""
    mesh, frame = structure.links[k], structure.frame
    local = np.arange(len(mesh.nodes))
    alone = fem.FrameStructure(
        nodes_m=frame.nodes_m[mesh.nodes],
        elements=np.stack([local[:-1], local[1:]], axis=1),
        properties=tuple(frame.properties[e] for e in mesh.elements),
        planar=frame.planar,
        element_axes=frame.element_axes[mesh.elements],
        clamped=(0,),
        timoshenko=frame.timoshenko,
    )
    return float(fem.modes(*fem.assemble(alone), 1)[0][0])


@pytest.mark.parametrize("over", [{}, {"analysis__spatial": True}, {"analysis__timoshenko": True}])
def test_link_frequency_is_that_of_the_link_built_alone_and_rotated(over):
    r = _run("line", **over)
    for k, mesh in enumerate(r.structure.links):
        alone = _link_alone_hz(r.structure, k)
        assert _rel(r.links[mesh.name]["first_frequency_hz"], alone) < 1e-9


def test_resonance_warning_names_the_harmonic_and_the_mode():
    # 600 cpm: the 5th harmonic, 50 Hz, lies within 2 % of the 49 Hz mode (the first in-plane mode, the
    # second of the spatial model; the first, out of the plane at 42 Hz, is not excited: no warning)
    near = _run("circle")
    assert any("harmonic 5" in w and "arm mode 2" in w for w in near.warnings)
    assert not any("arm mode 1 " in w for w in near.warnings)
    far = _run("circle", trajectory__speed_cpm=120.0)
    assert far.warnings == ()


def test_large_deflection_is_flagged_and_a_stiff_arm_is_not():
    """A 10 mm^2 section bends the links by more than their length: the linear analysis is flagged."""
    soft = _run("circle", section__area_m2=1e-5, analysis__method="quasistatic")
    flagged = [w for w in soft.warnings if w.startswith("large deflection")]
    assert {w.split()[5] for w in flagged} == {"link2", "link3"}
    link3 = soft.links["link3"]
    assert link3["max_tip_deflection_m"] > link3["length_m"]  # more than its length
    assert not any(w.startswith("large deflection") for w in _run("circle").warnings)


def test_strong_corotational_damping_is_no_mechanism():
    """zeta = 0.5 makes K + G's symmetric part indefinite (G scales with the axial stiffness); the
    periodic solve accepts it, and it is the orbit the damped transient settles on."""
    from flexpin.elastic import elastic_response

    periodic = _run("circle", analysis__damping_ratio=0.5)
    transient = _run("circle", analysis__damping_ratio=0.5, analysis__method="transient", analysis__cycles=30)
    scale = np.abs(periodic.deviation_m).max()
    # through the reduced models (the transient's last period still carries a stiff residue, which
    # the mode-acceleration recovery passes on: 2e-6 measured)
    assert np.abs(transient.deviation_m - periodic.deviation_m).max() < 1e-5 * scale
    # the full model: the same discrete map, so to the transient's decay (2e-7 measured)
    r = periodic
    args = (r.structure, r.rigid, r.path.period_s)
    ends = [
        elastic_response(*args, m, 0.5, cycles=30, reduced=False, steps=r.steps).end_deflection_m
        for m in ("periodic", "transient")
    ]
    assert np.abs(ends[1] - ends[0]).max() < 1e-6 * np.abs(ends[0]).max()
