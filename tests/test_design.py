"""The design search: the seed circle's smallest area against bisection, a tube whose active limit holds
under perturbation, infeasible limits, and the parsers and checks that run before any analysis.

The analyses are quasi-static on 16 samples (the search and its reference see the same analysis).
"""

import math

import pytest

import flexpin
import flexpin.sizing.search
from flexpin.errors import Infeasible, UsageError
from flexpin.sizing import (
    MAX_D_OVER_T,
    Limit,
    convergence_plot,
    design,
    parse_limit,
    parse_variable,
)
from flexpin.study import load_study, with_overrides
from tests.helpers import EXAMPLES

FAST = {"trajectory.samples": 16, "analysis.method": "quasistatic"}
AREA = "section.area_m2"
D, T = "section.outer_diameter_m", "section.wall_m"
LIMIT = 2e-3


def _seed():
    return load_study(EXAMPLES / "seed_circle.toml", FAST)


def _tube():
    tube = {"section.shape": "tube", D: 0.04, T: 0.004}
    return load_study(EXAMPLES / "seed_circle.toml", {**FAST, **tube}, unset=[AREA])


def _deviation(study, point, cache):
    return flexpin.analyze(with_overrides(study, point), cache=cache).max_abs_deviation_m


@pytest.mark.slow
def test_the_seed_circles_smallest_area_agrees_with_bisection():
    study, cache = _seed(), flexpin.AnalysisCache()
    found = design(study, [f"{AREA}=200e-6:3000e-6"], [f"max_abs_deviation_m<={LIMIT}"])
    low, high = 200e-6, 3000e-6  # the deviation falls as the area grows: bisect its crossing of 2 mm
    while high - low > 1e-4 * low:
        mid = 0.5 * (low + high)
        low, high = (mid, high) if _deviation(study, {AREA: mid}, cache) > LIMIT else (low, mid)
    area = found.optimum[AREA]
    assert abs(area - high) / high < 0.005, (area, high)
    assert found.analyses <= 60
    assert found.active_limits == (f"max_abs_deviation_m<={LIMIT:g}",) and found.active_bounds == ()
    assert found.metrics["max_abs_deviation_m"] <= LIMIT * (1 + 1e-6)
    assert found.metrics["flexible_mass_kg"] == pytest.approx(
        7800 * area * 0.7, rel=1e-9
    )  # two links 0.3 + 0.4 m


@pytest.mark.slow
def test_a_tube_optimum_lies_on_its_active_limit():
    study, cache = _tube(), flexpin.AnalysisCache()
    limits = [f"max_abs_deviation_m<={LIMIT}", "links.link2.max_stress_pa<=150e6"]
    found = design(study, [f"{D}=0.02:0.06", f"{T}=0.001:0.006"], limits)
    assert "max_abs_deviation_m<=0.002" in found.active_limits
    assert "links.link2.max_stress_pa<=1.5e+08" not in found.active_limits
    assert found.metrics["links.link2.max_stress_pa"] < 150e6
    point = dict(found.optimum)
    mass = found.metrics["flexible_mass_kg"]
    for key in (D, T):  # each step that lowers the mass and stays in the box violates the deviation limit
        lower = {**point, key: point[key] * 0.995}
        if lower[key] < {D: 0.02, T: 0.001}[key]:
            assert f"{key}=low" in found.active_bounds
            continue
        result = flexpin.analyze(with_overrides(study, lower), cache=cache)
        assert sum(link["mass_kg"] for link in result.links.values()) < mass
        assert result.max_abs_deviation_m > LIMIT
    assert point[D] / point[T] <= MAX_D_OVER_T * (1 + 1e-9) and point[T] <= point[D] / 2
    assert len(found.evaluations) == found.analyses <= 80
    assert all(row["status"] == "ok" for row in found.evaluations)
    assert convergence_plot(found).axes[0].get_title().startswith("design:")


def test_infeasible_limits_name_the_limit_and_the_best_value():
    with pytest.raises(Infeasible) as caught:
        design(_seed(), [f"{AREA}=200e-6:1000e-6"], ["max_abs_deviation_m<=1e-4"], max_analyses=12)
    text = str(caught.value)
    assert "--limit max_abs_deviation_m<=0.0001: no design in the box meets it" in text
    assert caught.value.key == "max_abs_deviation_m<=0.0001"
    assert 1e-3 < caught.value.best < 3e-3 and f"{caught.value.best:.4g}" in text  # at the largest area


def test_a_frequency_floor_and_a_budget_stop():
    found = design(_seed(), [f"{AREA}=200e-6:3000e-6"], ["first_arm_frequency_hz>=40"], max_analyses=8)
    assert found.analyses <= 8 and found.metrics["first_arm_frequency_hz"] >= 40
    assert found.optimum[AREA] < 3000e-6


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("section.area_m2", "expected KEY=LO:HI"),
        ("section.area_m2=1:2:3", "expected KEY=LO:HI"),
        ("section.area_m2=a:2", "'a' is not a number"),
        ("section.area_m2=2:1", "inverted range"),
        ("section.area_m2=1:inf", "not a finite number"),
    ],
)
def test_bad_variables_are_refused(text, words):
    with pytest.raises(UsageError, match=words) as caught:
        parse_variable(text)
    assert caught.value.key == "--var"


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("max_abs_deviation_m<0.002", "expected METRIC<=VALUE"),
        ("max_abs_deviation_m<=x", "'x' is not a number"),
    ],
)
def test_bad_limits_are_refused(text, words):
    with pytest.raises(UsageError, match=words):
        parse_limit(text)


def test_limits_parse_and_measure_their_margin():
    limit = parse_limit(" links.link2.safety_factor >= 2 ")
    assert limit == Limit("links.link2.safety_factor", ">=", 2.0)
    assert limit.margin(3.0) == pytest.approx(0.5) and limit.margin(math.inf) > 0 and limit.margin(None) < 0


def _no_analysis(monkeypatch):
    def analyze(*args, **kwargs):
        raise AssertionError("an analysis ran before the design was checked")

    monkeypatch.setattr(flexpin.sizing.search, "analyze", analyze)


@pytest.mark.parametrize(
    ("variables", "limits", "objective", "words"),
    [
        (["section.area_mm2=1e-4:2e-4"], [], "mass", "--var section.area_mm2"),
        (["links.elements=4:8"], [], "mass", "takes integers"),
        (["section.area_m2=-1e-4:2e-4"], [], "mass", "--var section.area_m2=-0.0001:0.0002"),
        ([], [], "mass", "give 1 to 6 design variables"),
        ([f"{AREA}=1e-4:2e-4", f"{AREA}=1e-4:3e-4"], [], "mass", "names a key twice"),
        ([f"{AREA}=1e-4:2e-4"], ["max_abs_deviaton_m<=1"], "mass", "did you mean 'max_abs_deviation_m'"),
        ([f"{AREA}=1e-4:2e-4"], ["links.link9.max_stress_pa<=1"], "mass", "'link9' is not a flexible link"),
        ([f"{AREA}=1e-4:2e-4"], ["links.link2.stress<=1"], "mass", "'stress' is not a link metric"),
        ([f"{AREA}=1e-4:2e-4"], [], "weight", "--objective weight: unknown metric"),
    ],
)
def test_bad_keys_and_metrics_fail_before_any_analysis(variables, limits, objective, words, monkeypatch):
    _no_analysis(monkeypatch)
    with pytest.raises(UsageError) as caught:
        design(_seed(), variables, limits, objective)
    assert words in str(caught.value)


@pytest.mark.parametrize(
    ("variables", "fixed"),
    [
        ([f"{T}=0.021:0.03"], {D: 0.04}),  # every wall is thicker than the radius
        ([f"{D}=0.2:0.3", f"{T}=0.0001:0.001"], {}),  # D/t above the limit everywhere
    ],
)
def test_a_box_without_a_sane_tube_is_refused(variables, fixed, monkeypatch):
    study = with_overrides(_tube(), fixed) if fixed else _tube()
    _no_analysis(monkeypatch)
    with pytest.raises(UsageError, match="no tube in the ranges has wall <= radius and D/t <= 100"):
        design(study, variables, [])


def test_a_safety_factor_without_a_yield_strength_is_refused():
    with pytest.raises(UsageError, match="needs material.yield_strength_pa"):
        design(_seed(), [f"{AREA}=400e-6:600e-6"], ["links.link2.safety_factor>=2"], max_analyses=10)


def test_a_number_written_as_an_integer_is_a_continuous_variable():
    study = load_study(EXAMPLES / "seed_circle.toml", {**FAST, "material.density_kg_m3": 7800})
    found = design(study, "material.density_kg_m3=7000:8000", [], max_analyses=12)
    assert found.optimum["material.density_kg_m3"] == pytest.approx(7000.0)
    assert found.active_bounds == ("material.density_kg_m3=low",) and found.active_limits == ()


@pytest.mark.slow
def test_a_tube_beyond_the_geometric_limits_is_never_the_optimum():
    found = design(_tube(), [f"{D}=0.02:0.06", f"{T}=0.0001:0.006"], [], max_analyses=16)
    for row in found.evaluations:  # the line search may try one: it is flagged as a violation
        sane = row[T] <= row[D] / 2 and row[D] / row[T] <= MAX_D_OVER_T * (1 + 1e-6)
        assert sane or row["max_violation"] > 0, row
    assert found.optimum[D] / found.optimum[T] == pytest.approx(MAX_D_OVER_T, rel=1e-3)  # the thinnest wall
    assert found.active_limits == ("section: D/t<=100",)


@pytest.mark.slow
def test_workers_find_the_same_optimum():
    args = (_seed(), [f"{AREA}=600e-6:1400e-6"], [f"max_abs_deviation_m<={LIMIT}"])
    alone, pooled = design(*args), design(*args, workers=2)
    assert pooled.optimum == alone.optimum and pooled.analyses == alone.analyses
