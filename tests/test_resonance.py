"""The resonance map: crossings of the seed circle against 60 f / k, the error's peak at a strong
crossing, the band and share arithmetic, and the refused speeds."""

import numpy as np
import pytest

import flexpin
from flexpin import fem
from flexpin.errors import UsageError
from flexpin.resonance_map import SHARE_LIMIT, _crossings, parse_speeds, resonance
from flexpin.study.parse import load_study
from tests.helpers import EXAMPLES

STUDY = EXAMPLES / "seed_circle.toml"
#: Speeds around the first harmonic's passage through the first mode's band (49-67 Hz: 2940-3997 cpm).
SPEEDS = np.linspace(2500.0, 4500.0, 9)


#: The seed paper's in-plane model (the spatial one adds out-of-plane modes the loads leave at rest).
PLANAR = {"analysis.in_plane_only": True}


@pytest.fixture(scope="module")
def seed_map():
    return resonance(STUDY, SPEEDS, PLANAR)


def _planar_bands(speed_cpm):
    """Mode 1's band of the in-plane model, computed directly at every output sample [Hz]."""
    study = load_study(STUDY, {"analysis.in_plane_only": True, "trajectory.speed_cpm": speed_cpm})
    s = flexpin.analyze(study).structure
    f = np.array([fem.frequencies(s.K[k], s.M[k], 2) for k in range(len(s.K))])
    return f[:, 0].min(), f[:, 0].max(), f[0, 0]


def test_the_seed_circle_crossings_match_60_f_over_k(seed_map):
    low, high, frozen = _planar_bands(600.0)
    band = seed_map.frequency_bands_hz[:, 0]
    np.testing.assert_allclose(band[:, 0], low, rtol=1e-6)
    np.testing.assert_allclose(band[:, 1], high, rtol=1e-6)
    assert seed_map.frozen_frequencies_hz[0] == pytest.approx(frozen, rel=1e-6)
    assert seed_map.band_structures == 1  # no geometric stiffness: one structure for every speed
    first = [c for c in seed_map.crossings if c.mode == 1]
    assert [c.harmonic for c in first] == [1]
    c = first[0]
    assert c.speed_range_cpm == pytest.approx((60.0 * low, 60.0 * high), rel=1e-6)
    assert c.speed_cpm == pytest.approx(30.0 * (low + high), rel=1e-6)
    assert c.speed_range_cpm[0] <= 60.0 * frozen <= c.speed_range_cpm[1]  # the frozen mode's 60 f / k
    assert c.speed_range_cpm[0] == pytest.approx(60.0 * frozen, rel=0.01)  # it sits at the low edge
    assert c.load_share > 0.8
    # harmonics 2 and 3 cross mode 2 in this range, at 60 f / k of its band
    second = {x.harmonic: x for x in seed_map.crossings if x.mode == 2}
    assert sorted(second) == [2, 3]
    for k, x in second.items():
        b = seed_map.frequency_bands_hz[0, 1]
        assert x.speed_range_cpm == pytest.approx((60.0 * b[0] / k, 60.0 * b[1] / k), rel=1e-9)


def test_the_spatial_model_leaves_out_the_modes_the_loads_leave_at_rest():
    spatial = resonance(STUDY, [600.0, 3000.0], {"trajectory.samples": 16})
    planar = resonance(STUDY, [600.0, 3000.0], {"trajectory.samples": 16, **PLANAR})
    # the spatial arm's lowest mode (42 Hz at the first sample) is out of the plane: not in the map
    np.testing.assert_allclose(spatial.frequency_bands_hz[:, :3], planar.frequency_bands_hz[:, :3], rtol=1e-6)
    assert [(c.harmonic, c.mode) for c in spatial.crossings] == [
        (c.harmonic, c.mode) for c in planar.crossings
    ]


def test_the_error_peaks_at_a_strong_crossing(seed_map):
    speeds, error = seed_map.speeds_cpm, seed_map.max_abs_deflection_m
    peak = int(np.argmax(error))
    step = speeds[1] - speeds[0]
    strong = [c for c in seed_map.crossings if c.load_share > 0.5]
    assert any(lo - step <= speeds[peak] <= hi + step for lo, hi in (c.speed_range_cpm for c in strong))
    assert error[peak] > 3.0 * error[0]  # a resonance, not the n^2 growth of the loads


def test_the_shares_are_a_partition_and_barely_move_with_speed(seed_map):
    shares = seed_map.load_shares
    np.testing.assert_allclose(shares.sum(axis=1), 1.0, rtol=1e-12)
    # the seed payload (50 N) does not scale with the speed, the inertia does: the shares move a little
    np.testing.assert_allclose(shares[0, :3], shares[-1, :3], rtol=0.02)


def test_a_band_of_zero_width_is_crossed_at_60_f_over_k():
    speeds = np.array([100.0, 2000.0, 4000.0])
    bands = np.full((3, 1, 2), 50.0)
    shares = np.tile([0.9, 0.09, 0.005, 0.005], (3, 1))
    out = _crossings(speeds, bands, shares)
    assert [(c.harmonic, c.mode) for c in out] == [(2, 1), (1, 1)]  # harmonics 3, 4 carry < 1 %
    assert [c.speed_cpm for c in out] == pytest.approx([1500.0, 3000.0])
    assert out[1].speed_range_cpm == pytest.approx((3000.0, 3000.0))
    assert all(c.load_share > SHARE_LIMIT for c in out)


def test_geometric_stiffness_gives_speed_dependent_bands():
    fast = {"analysis.geometric_stiffness": True, "analysis.method": "quasistatic", **PLANAR}
    rmap = resonance(STUDY, [600.0, 3000.0], fast)
    assert rmap.band_structures == 2
    assert rmap.frequency_bands_hz[1, 0, 1] != rmap.frequency_bands_hz[0, 0, 1]


@pytest.mark.parametrize(
    "text, words",
    [
        ("3000:2000:5", "LO must be below HI"),
        ("2000:2000:5", "LO must be below HI"),
        ("0:2000:5", "positive"),
        ("-5:2000:5", "positive"),
        ("1:2:1", "N must be a whole number >= 2"),
        ("1:2:2.5", "N must be a whole number >= 2"),
        ("a:2:3", "must be numbers"),
        ("1:inf:3", "finite"),
        ("1:2", "expected LO:HI:N"),
    ],
)
def test_bad_speeds_are_a_usage_error_naming_the_flag(text, words):
    with pytest.raises(UsageError, match=words) as info:
        parse_speeds(text)
    assert str(info.value).startswith("--speeds: ") and info.value.key == "--speeds"


@pytest.mark.parametrize("speeds", [[600.0], [600.0, 500.0], [600.0, -1.0], [600.0, float("nan")], "x"])
def test_bad_speeds_of_the_python_call(speeds):
    with pytest.raises(UsageError, match="speeds_cpm"):
        resonance(STUDY, speeds)


def test_a_study_without_a_speed_is_refused():
    study = load_study(EXAMPLES / "seed_inp.toml")  # the motion file sets the period
    with pytest.raises(UsageError, match="the study's speed cannot be varied"):
        resonance(study, [600.0, 700.0])


def test_resonance_is_exported():
    assert flexpin.resonance is resonance


def test_an_executor_gives_the_same_map(seed_map):
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(2) as pool:
        other = resonance(STUDY, SPEEDS, PLANAR, executor=pool)
    np.testing.assert_allclose(other.max_abs_deflection_m, seed_map.max_abs_deflection_m, rtol=1e-9)
    np.testing.assert_allclose(other.frequency_bands_hz, seed_map.frequency_bands_hz, rtol=1e-9)
    assert [(c.harmonic, c.mode) for c in other.crossings] == [
        (c.harmonic, c.mode) for c in seed_map.crossings
    ]
    got, want = ([c.speed_cpm for c in m.crossings] for m in (other, seed_map))
    assert got == pytest.approx(want, rel=1e-9)


def test_a_failing_speed_is_kept_with_its_status(monkeypatch):
    import flexpin.resonance_map as module

    real = module.analyze

    def analyze(study, cache=None):
        if study.raw["trajectory"]["speed_cpm"] > 3500.0:
            raise UsageError("made to fail")
        return real(study, cache=cache)

    monkeypatch.setattr(module, "analyze", analyze)
    rmap = resonance(STUDY, [3000.0, 3400.0, 4000.0], PLANAR)
    assert rmap.statuses == ("ok", "ok", "error: made to fail")
    data = rmap.to_json_dict()
    assert data["max_abs_deflection_m"][2] is None and data["frequency_bands_hz"][2] is None
    assert any("4000 cpm: error: made to fail" in line for line in rmap.summary_lines())
    with pytest.raises(
        UsageError, match="every one of the 2 speeds failed; the first .4000 cpm.: error: made"
    ):
        resonance(STUDY, [4000.0, 4400.0], PLANAR)
