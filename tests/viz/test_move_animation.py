"""A move's animation plays once on its true time axis (a loop on request); its paths at rest draw."""

from __future__ import annotations

import numpy as np
import pytest

import flexpin
from flexpin.study import with_overrides
from flexpin.viz import animation_data
from flexpin.viz.animation import build_animation
from flexpin.viz.scene import tube_mesh
from tests.helpers import EXAMPLES


def _repetitions(vis):
    import umsgpack

    for command in vis.window.commands:
        if command[0] == "set_animation":
            return umsgpack.unpackb(command[2])["options"]["repetitions"]
    raise AssertionError("no animation sent")


@pytest.fixture(scope="module")
def move_result():
    study = flexpin.load_study(EXAMPLES / "seed_move.toml")
    return flexpin.analyze(with_overrides(study, {"trajectory.output_step_s": 0.01, "links.elements": 2}))


def test_a_move_plays_once_and_loops_on_request(move_result):
    data = animation_data(move_result)
    assert data.period_s is None
    np.testing.assert_allclose(data.time_s, move_result.time_s)  # the true time axis
    vis, _ = build_animation(data)
    assert _repetitions(vis) == 1
    vis, _ = build_animation(animation_data(move_result, loop=True))
    assert _repetitions(vis) == float("inf") or _repetitions(vis) > 1e300


def test_tube_around_a_resting_path_is_finite():
    still = np.tile([0.3, 0.1, 0.0], (20, 1))
    path = np.vstack(
        [still, still + np.linspace(0, 0.1, 20)[:, None] * [1.0, 0.0, 0.0], still[:5] + [0.1, 0, 0]]
    )
    for points in (still, path):
        vertices, faces = tube_mesh(points, 0.01, closed=False)
        assert np.all(np.isfinite(vertices)) and len(faces)


def test_every_keeps_one_sample_in_k_and_a_period_uniform(move_result):
    data = animation_data(move_result)
    fewer = data.every(3)
    np.testing.assert_array_equal(fewer.time_s, data.time_s[::3])
    np.testing.assert_array_equal(fewer.links[0].displacement_m, data.links[0].displacement_m[::3])
    assert fewer.frame_step_s == pytest.approx(3 * data.frame_step_s)
    with pytest.raises(Exception, match="stride"):
        data.every(0)


@pytest.mark.slow
def test_the_report_of_a_fast_move_stays_small_and_shows_its_numbers(tmp_path):
    from flexpin.reports import report_html

    study = flexpin.load_study(EXAMPLES / "seed_move.toml")
    page = report_html(flexpin.analyze(study), study=study)
    assert len(page.encode("utf-8")) < 5e6
    assert "max_deflection_during_move_m" in page and "settling_time_s" in page
    assert "one sample in" in page
