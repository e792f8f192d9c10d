"""The memory estimate: its terms, the memory actually available, and the key its refusal names."""

import pytest

from flexpin.analysis import limits
from flexpin.errors import ResourceError
from flexpin.robot import build_arm
from flexpin.study import load_study
from tests.helpers import EXAMPLES


@pytest.fixture(scope="module")
def arm():
    return build_arm(load_study(EXAMPLES / "seed_circle.toml"))


def test_estimate_terms():
    est = limits.estimate(32, 54, steps=256, cycles=10)
    assert est.stacks_bytes == 8 * limits.STACKS * 32 * 54 * 54
    assert est.transient_bytes == 8 * 8 * 10 * 32 * 54
    assert est.steps_bytes > 0
    assert limits.estimate_bytes(32, 54) == 8 * limits.STACKS * 32 * 54 * 54  # the old signature


def _only(monkeypatch, meminfo=None, cgroups=(), address=None):
    monkeypatch.delenv(limits.ENV_LIMIT, raising=False)
    monkeypatch.setattr(limits, "_meminfo", lambda field: meminfo)
    monkeypatch.setattr(limits, "_cgroup_limits", lambda: list(cgroups))
    monkeypatch.setattr(limits, "_address_space_left", lambda: address)


def test_available_memory_is_the_smallest_limit(monkeypatch):
    _only(monkeypatch, meminfo=8 * 2**30, cgroups=[(4 * 2**30, 3 * 2**30)], address=2 * 2**30)
    assert limits.available_memory_bytes() == (2**30, "the cgroup limit less its usage")
    _only(monkeypatch, meminfo=8 * 2**30, address=2 * 2**30)
    assert limits.available_memory_bytes()[0] == 2 * 2**30
    assert limits.memory_limit_bytes() == int(limits.LIMIT_FRACTION * 2 * 2**30)


def test_cgroup_files_are_read(tmp_path, monkeypatch):
    (tmp_path / "memory.max").write_text("1073741824\n")
    (tmp_path / "memory.current").write_text("536870912\n")
    monkeypatch.setattr(limits, "_CGROUP", tmp_path)
    assert (2**30, 2**29) in limits._cgroup_limits()
    (tmp_path / "memory.max").write_text("max\n")
    assert limits._cgroup_limits() == []


def test_ulimit_v_counts_the_address_space_in_use(monkeypatch):
    monkeypatch.setattr(
        limits.resource, "getrlimit", lambda which: (3 * 2**30, limits.resource.RLIM_INFINITY)
    )
    monkeypatch.setattr(limits, "_status_bytes", lambda field: 2**30)
    assert limits._address_space_left() == 2 * 2**30


def test_refusal_names_cycles_for_a_long_transient(arm, monkeypatch):
    monkeypatch.setenv(limits.ENV_LIMIT, str(2**30))
    with pytest.raises(ResourceError, match=r"reduce analysis.cycles \(100000\)") as info:
        limits.check_memory(arm, 32, cycles=100_000)
    assert info.value.key == "analysis.cycles"


def test_refusal_names_samples_or_elements(arm, monkeypatch):
    monkeypatch.setenv(limits.ENV_LIMIT, str(2**20))
    with pytest.raises(ResourceError) as info:
        limits.check_memory(arm, 10_000_000)
    assert info.value.key == "trajectory.samples"


def test_bad_environment_limit(monkeypatch):
    monkeypatch.setenv(limits.ENV_LIMIT, "lots")
    with pytest.raises(Exception, match=limits.ENV_LIMIT):
        limits.memory_limit_bytes()


def test_a_move_counts_its_fields_at_every_output_sample(arm, monkeypatch):
    est = limits.estimate(85, 54, series=50_001)
    assert est.series_bytes == 8 * limits.SERIES * 50_001 * 54 and est.largest == "series"
    monkeypatch.setenv(limits.ENV_LIMIT, str(2**28))
    with pytest.raises(ResourceError, match=r"raise trajectory.output_step_s, or shorten") as info:
        limits.check_memory(arm, 1, "trajectory.output_step_s", series=1_000_000)
    assert info.value.key == "trajectory.output_step_s"


def test_a_move_too_large_is_refused_before_its_rigid_stage(monkeypatch):
    """A 0.5 s move at 1 us output (500001 samples) against a 256 MiB limit: refused before any work,
    naming the output step, by the transient and the quasi-static methods alike."""
    import flexpin
    from flexpin.analysis import pipeline

    def no_work(*args, **kwargs):
        raise AssertionError("the rigid stage ran before the memory check")

    monkeypatch.setattr(pipeline, "_rigid_stage", no_work)
    monkeypatch.setenv(limits.ENV_LIMIT, str(2**28))
    for method in ("transient", "quasistatic"):
        study = load_study(
            EXAMPLES / "seed_move.toml", {"trajectory.output_step_s": 1e-6, "analysis.method": method}
        )
        with pytest.raises(ResourceError, match=r"raise trajectory.output_step_s") as info:
            flexpin.analyze(study)
        assert info.value.key == "trajectory.output_step_s"
