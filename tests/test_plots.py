"""The figures: the 3-D end-point error comes first, a two-key sweep draws one curve per second value."""

from __future__ import annotations

import numpy as np
import pytest

import flexpin
from flexpin.plots import deviation_plot, result_figures, sweep_plot


def test_two_key_sweep_plot_draws_one_curve_per_second_value_with_a_legend():
    x = np.array([1.0, 2.0, 3.0, 1.0, 2.0, 3.0])
    g = np.array([10.0, 10.0, 10.0, 20.0, 20.0, 20.0])
    metrics = {"max_abs_deflection_m": x * 1e-4 + g * 1e-6, "warning_count": np.zeros(6)}
    fig = sweep_plot(x, metrics, "section.area_m2", g, "trajectory.speed_cpm")
    top = fig.axes[0]
    assert len(top.get_lines()) == 2
    legend = top.get_legend()
    assert legend is not None and legend.get_title().get_text() == "trajectory.speed_cpm"
    assert [t.get_text() for t in legend.get_texts()] == ["10", "20"]
    assert list(top.get_lines()[1].get_ydata()) == list((x[3:] * 1e-4 + 20e-6) * 1e3)


def test_one_key_sweep_plot_has_one_curve_and_no_legend():
    fig = sweep_plot(np.array([1.0, 2.0]), {"max_abs_deviation_m": np.array([1e-4, 2e-4])}, "k")
    assert len(fig.axes[0].get_lines()) == 1 and fig.axes[0].get_legend() is None


def test_error_figure_draws_the_3d_error_and_labels_the_deviation_as_a_component():
    r = flexpin.analyze(flexpin.load_study(None, {"analysis.method": "quasistatic", "trajectory.samples": 8}))
    fig = result_figures(r)["deviation.png"]
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels[0] == "|FB - RB| (3-D error)"
    assert "deviation (in-plane normal component)" in labels
    error = fig.axes[0].get_lines()[0].get_ydata()
    assert np.max(error) == pytest.approx(r.max_abs_deflection_m * 1e3, rel=1e-12)
    alone = deviation_plot(r.time_s, r.deviation_m)
    assert "in-plane normal component" in alone.axes[0].get_title()
