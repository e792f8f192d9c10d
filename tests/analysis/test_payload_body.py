"""A sweep over the payload body's mass: every point its own arm, nothing reused across masses."""

from __future__ import annotations

import pytest

import flexpin
from flexpin.analysis import AnalysisCache, analyze
from flexpin.errors import UsageError
from flexpin.robot import build_arm
from flexpin.study import with_overrides
from flexpin.sweep import parse_vary, run_sweep
from tests.helpers import EXAMPLES

FAST = {"trajectory.samples": 16, "analysis.method": "quasistatic"}


def test_a_sweep_over_payload_mass_gives_a_result_per_mass():
    sweep = run_sweep(EXAMPLES / "seed_circle.toml", [parse_vary("payload.mass_kg=0:2:3")], FAST)
    runs = sweep["runs"]
    assert [r["status"] for r in runs] == ["ok"] * 3
    freqs = [r["first_arm_frequency_hz"] for r in runs]
    deflections = [r["max_abs_deflection_m"] for r in runs]
    assert freqs[0] > freqs[1] > freqs[2]  # heavier bodies, lower frequencies
    assert deflections[0] < deflections[1] < deflections[2]
    torques = [r["peak_torque_nm"] for r in runs]
    assert len(set(torques)) == 3


def test_a_shared_cache_gives_each_mass_the_result_it_gives_alone():
    cache = AnalysisCache()
    base = flexpin.load_study(EXAMPLES / "seed_circle.toml", FAST)
    for mass in (0.0, 1.0, 2.0, 1.0):
        study = with_overrides(base, {"payload.mass_kg": mass})
        shared, alone = analyze(study, cache=cache), analyze(study)
        assert shared.max_abs_deflection_m == pytest.approx(alone.max_abs_deflection_m, rel=1e-12)
        assert shared.arm_frequencies_hz[0] == pytest.approx(alone.arm_frequencies_hz[0], rel=1e-12)
        assert shared.tau_nm == pytest.approx(alone.tau_nm, rel=1e-12)
        assert shared.study["payload"].get("mass_kg", 0.0) == mass


def test_an_arm_built_without_the_study_s_body_is_refused():
    base = flexpin.load_study(EXAMPLES / "seed_circle.toml", FAST)
    heavy = with_overrides(base, {"payload.mass_kg": 2.0})
    with pytest.raises(UsageError, match=r"payload body \(0 kg\) is not the study's \[payload\] body \(2 kg"):
        analyze(heavy, arm=build_arm(base))
    with pytest.raises(UsageError, match=r"payload body \(2 kg\)"):
        analyze(base, arm=build_arm(heavy))
    assert analyze(heavy, arm=build_arm(heavy)).max_abs_deflection_m == pytest.approx(
        analyze(heavy).max_abs_deflection_m, rel=1e-12
    )
