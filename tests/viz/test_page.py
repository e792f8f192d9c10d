"""The offline page: the motion's time and a legend in an overlay; heavy meshes cut to a face budget."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from flexpin.viz import write_html
from flexpin.viz.decimate import FACE_BUDGET, MIN_BYTES, cluster_vertices, decimated_stl, stl_bytes
from flexpin.viz.scene import LEGEND_LINES, static_html
from tests.viz.helpers import CHROMIUM, open_logged, synthetic_module


@pytest.fixture(scope="module")
def data():
    return synthetic_module().synthetic_data()


def test_the_page_shows_the_time_and_a_legend_of_ghost_and_paths(data, tmp_path):
    page = write_html(data, tmp_path / "a.html", speed=0.5).read_text(encoding="utf-8")
    hud = page[page.index('<div id="flexpin-hud"') :]
    assert f"t = {float(data.time_s[0]):.4f} s" in hud
    assert "ghost" in hud and "RB path" in hud and "FB path" in hud
    for line in LEGEND_LINES:
        assert line in hud
    # the clock reads the viewer's animation time and scales it back to the motion's time
    assert "viewer.animator" in hud and "speed = 0.5" in hud


def test_the_overlay_escapes_its_text_and_is_absent_without_a_clock():
    page = static_html([], "t", clock=None, legend=("<b>x</b>",))
    assert "&lt;b&gt;x&lt;/b&gt;" in page and "<b>x</b>" not in page
    assert "flexpin-hud" not in static_html([], "t")


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (apt-get install chromium)")
def test_the_clock_advances_in_a_real_browser(data, tmp_path):
    page = write_html(data, tmp_path / "a.html")
    clock = 'document.getElementById("flexpin-time")'
    advanced = f"{clock} !== null && parseFloat({clock}.textContent.slice(4)) > {float(data.time_s[0])!r}"
    _, _, dom, _ = open_logged(page, tmp_path, ready=advanced, budget_ms=3000)
    shown = re.search(r'id="flexpin-time">t = ([0-9.]+) s<', dom)
    assert shown is not None, dom[-500:]
    assert float(shown.group(1)) > float(data.time_s[0])


def _sphere(n: int) -> tuple[np.ndarray, np.ndarray]:
    """A UV sphere of radius 1 with about 2 n^2 triangles."""
    theta, phi = np.meshgrid(np.linspace(0, np.pi, n), np.linspace(0, 2 * np.pi, n, endpoint=False))
    v = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], -1).reshape(-1, 3)
    idx = np.arange(n * n).reshape(n, n)  # [phi, theta]
    a, b = idx[:, :-1], idx[:, 1:]
    c, d = np.roll(a, -1, axis=0), np.roll(b, -1, axis=0)
    faces = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
    return v, faces


def test_vertex_clustering_cuts_the_faces_and_keeps_the_shape():
    v, f = _sphere(120)
    v2, f2 = cluster_vertices(v, f, 0.2)
    assert len(f2) < len(f) / 20
    assert np.ptp(v2, axis=0) == pytest.approx(np.ptp(v, axis=0), rel=0.15)
    assert np.all((f2[:, 0] != f2[:, 1]) & (f2[:, 1] != f2[:, 2]) & (f2[:, 0] != f2[:, 2]))
    assert len(np.unique(np.sort(f2, axis=1), axis=0)) == len(f2)


def test_a_heavy_mesh_is_cut_to_the_budget_and_a_light_one_kept():
    trimesh = pytest.importorskip("trimesh", reason="decimation parses meshes with trimesh")
    v, f = _sphere(160)
    obj = "".join(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in v) + "".join(
        f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f
    )
    assert len(obj) > MIN_BYTES and len(f) > FACE_BUDGET
    stl = decimated_stl(obj, "obj")
    assert stl is not None and len(stl) < len(obj) / 5
    mesh = trimesh.load(__import__("io").BytesIO(stl), file_type="stl", force="mesh")
    assert len(mesh.faces) <= FACE_BUDGET
    assert mesh.bounds == pytest.approx(np.array([[-1, -1, -1], [1, 1, 1]]), abs=0.1)
    assert decimated_stl(obj[:1000], "obj") is None  # small: kept as it is
    assert decimated_stl("x" * MIN_BYTES, "obj") is None  # unreadable: kept as it is


def test_stl_bytes_is_a_binary_stl():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    data = stl_bytes(v, np.array([[0, 1, 2]]))
    assert len(data) == 80 + 4 + 50
    assert np.frombuffer(data[84:96], "<f4") == pytest.approx([0.0, 0.0, 1.0])


@pytest.mark.slow
def test_a_mesh_heavy_arm_page_stays_small(tmp_path):
    """The UR10's seven visual meshes hold 9 MB; cut to the face budget the whole page stays small."""
    from flexpin.analysis import analyze
    from flexpin.errors import RobotError
    from flexpin.study import load_study
    from flexpin.study.registry import share_dir
    from flexpin.viz import animation_data
    from tests.helpers import EXAMPLES

    try:
        share_dir()
    except RobotError:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")
    text = (
        (EXAMPLES / "ur5_line.toml").read_text().replace("example-robot-data:ur5", "example-robot-data:ur10")
    )
    study_file = tmp_path / "ur10.toml"
    study_file.write_text(text)
    study = load_study(study_file, {"analysis.method": "quasistatic", "trajectory.samples": 8})
    page = write_html(animation_data(analyze(study)), tmp_path / "ur10.html")
    assert Path(page).stat().st_size < 4_000_000
