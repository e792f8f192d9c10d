"""Real-browser test: headless chromium renders the offline animation page; the arm must be drawn and move.

Skips (with the reason) only when no chromium is installed; ``.ci/run`` installs Debian's ``chromium``.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from flexpin.viz import build_animation, write_html
from flexpin.viz.scene import static_html
from tests.viz.helpers import animation_of, commands_in_page, synthetic_module

CHROMIUM = next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None)
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="chromium not installed (apt-get install chromium; .ci/run does it)"
)
WIDTH, HEIGHT = 960, 540


def _screenshot(page: Path, out: Path, profile: Path, budget_ms: int = 8000) -> np.ndarray:
    import matplotlib.image

    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           f"--user-data-dir={profile}", f"--virtual-time-budget={budget_ms}", f"--screenshot={out}",
           f"--window-size={WIDTH},{HEIGHT}", "--hide-scrollbars", page.resolve().as_uri()]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert out.is_file(), f"chromium wrote no screenshot (exit {done.returncode}): {done.stderr[-800:]}"
    return matplotlib.image.imread(out)[..., :3]


@pytest.mark.slow
def test_the_arm_is_drawn_and_animated(tmp_path):
    data = synthetic_module().synthetic_data()
    page = write_html(data, tmp_path / "arm.html", scale=100.0, speed=0.05)  # one period in 2 s
    # the empty scene: same background, grid and camera, without anything of the arm
    vis, _ = build_animation(data, scale=100.0, speed=0.05)
    setup = [c for c in vis.window.commands if "flexpin" not in c[1] and c[0] != "set_animation"]
    empty = tmp_path / "empty.html"
    empty.write_text(static_html(setup), encoding="utf-8")

    # the page holds the animation: one keyframe per sample (+ sample 0 closing the period)
    clips = animation_of(commands_in_page(page.read_text(encoding="utf-8")))
    for clip in clips.values():
        for keys in clip["tracks"].values():
            assert len(keys) == data.time_s.size + 1

    blank = _screenshot(empty, tmp_path / "empty.png", tmp_path / "p0")
    arm = _screenshot(page, tmp_path / "arm.png", tmp_path / "p1")
    assert arm.shape == blank.shape == (HEIGHT, WIDTH, 3)
    differs = np.max(np.abs(arm - blank), axis=2) > 0.1
    share = differs.mean()
    assert share > 0.08, f"only {share:.1%} of the pixels differ from the empty scene"

    # the drawing fills a good part of the view (the camera frames arm, paths and legend)
    rows, cols = np.nonzero(differs)
    assert cols.max() - cols.min() > 0.6 * WIDTH and rows.max() - rows.min() > 0.5 * HEIGHT

    # it moves: a quarter period later (0.5 s of virtual time) the picture is different
    later = _screenshot(page, tmp_path / "later.png", tmp_path / "p2", budget_ms=8500)
    moved = (np.max(np.abs(later - arm), axis=2) > 0.15).mean()
    assert moved > 0.002, f"only {moved:.2%} of the pixels changed in a quarter period"
