"""A rigid-only result has no flexible part: figures and the animation refuse it by name."""

from __future__ import annotations

import pytest

from flexpin.analysis import analyze_rigid
from flexpin.errors import UsageError
from flexpin.plots import write_plots
from flexpin.study import load_study
from flexpin.viz import animation_data


def test_rigid_only_result_is_refused_by_figures_and_animation(tmp_path):
    result = analyze_rigid(load_study(None, {"trajectory.samples": 32}))
    assert result.deviation_m is None and result.flexible_path_m is None
    with pytest.raises(UsageError, match="the figures: the result is rigid-only"):
        write_plots(result, tmp_path)
    with pytest.raises(UsageError, match="the animation: the result is rigid-only"):
        animation_data(result)
    assert list(tmp_path.iterdir()) == []
