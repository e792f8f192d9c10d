"""The Python API refuses arguments of the wrong type with a UsageError, never a foreign exception."""

from pathlib import Path

import numpy as np
import pytest

from flexpin import AnalysisCache, FlexpinError, analyze, build_arm, load_study
from flexpin.analysis.pipeline import analyze_rigid, natural_frequencies
from flexpin.errors import UsageError
from flexpin.study.parse import parse_assignment, parse_study, with_overrides
from tests.helpers import EXAMPLES, ROOT

SEED = EXAMPLES / "seed_circle.toml"


@pytest.fixture(scope="module")
def study():
    return load_study(SEED, {"trajectory.samples": 8, "links.elements": 2})


CALLS = {
    "analyze(None)": lambda s: analyze(None),
    "analyze(str)": lambda s: analyze("x"),
    "analyze(path)": lambda s: analyze(SEED),
    "analyze(arm=5)": lambda s: analyze(s, arm=5),
    "analyze(cache=5)": lambda s: analyze(s, cache=5),
    "analyze(cache={})": lambda s: analyze(s, cache={}),
    "natural_frequencies(None)": lambda s: natural_frequencies(None),
    "analyze_rigid(5)": lambda s: analyze_rigid(5),
    "build_arm(None)": lambda s: build_arm(None),
    "build_arm(model=5)": lambda s: build_arm(s, model=5),
    "load_study(5)": lambda s: load_study(5),
    "load_study(bytes)": lambda s: load_study(b"x.toml"),
    "load_study(S, 5)": lambda s: load_study(SEED, 5),
    "load_study(NUL)": lambda s: load_study("a\0b"),
    "load_study(S, {5: 1})": lambda s: load_study(SEED, {5: 1}),
    "with_overrides(5, {})": lambda s: with_overrides(5, {}),
    "parse_study(5)": lambda s: parse_study(5),
    "parse_assignment(5)": lambda s: parse_assignment(5),
    "AnalysisCache(size=-1)": lambda s: AnalysisCache(size=-1),
    "AnalysisCache(size='x')": lambda s: AnalysisCache(size="x"),
}


@pytest.mark.parametrize("call", list(CALLS))
def test_wrong_argument_raises_usage_error(study, call):
    with pytest.raises(UsageError):
        CALLS[call](study)


OK_VALUES = {
    "numpy bool": {"analysis.spatial": np.bool_(False)},
    "numpy integer": {"trajectory.samples": np.int64(8)},
    "numpy float": {"section.area_m2": np.float64(500e-6)},
    "1-D ndarray": {"trajectory.center_m": np.array([0.396, 0.059, 0.0])},
    "tuple of names": {"links.flexible": ("link2", "link3")},
    "tuple vector": {"trajectory.center_m": (0.396, 0.059, 0.0)},
    "pathlib.Path": {"robot.urdf": Path(ROOT / "robots" / "two_link.urdf")},
}


@pytest.mark.parametrize("case", list(OK_VALUES))
def test_numpy_scalars_arrays_tuples_and_paths_are_accepted(case):
    load_study(SEED, OK_VALUES[case])


def test_huge_integer_is_refused_at_the_edge():
    with pytest.raises(FlexpinError, match=r"trajectory.samples must be <= .* 5001 digits"):
        load_study(SEED, {"trajectory.samples": 10**5000})
