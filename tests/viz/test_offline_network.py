"""The offline page makes no request: headless chromium opens it with its network log and console on.

The page is built from a URDF whose visual is a Collada mesh with three textures: an http URL, a
``file://`` URL and a PNG inside the package. Chromium's own background traffic (update checks,
accounts) is told apart by its initiator ("not an origin"); host names resolve nowhere
(``--host-resolver-rules``), so nothing leaves the machine even when the test fails. A control page
(the same mesh embedded raw, and an ``<img>`` of an http URL) shows that the log sees such requests.
``file:`` loads do not reach the network log; chromium refuses them from a page and says so on the
console, which is read too.

Skips (with the reason) only when no chromium is installed; ``.ci/run`` installs Debian's ``chromium``.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import pytest

from flexpin.viz import DroppedReferenceWarning, load_visual_model, write_html
from flexpin.viz.scene import SceneRecorder, import_meshcat, static_html
from tests.viz.helpers import CHROMIUM, hostile_package, open_logged, synthetic_module, with_changes

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        CHROMIUM is None, reason="chromium not installed (apt-get install chromium; .ci/run does it)"
    ),
]


def _open(page: Path, tmp_path: Path) -> tuple[list[str], list[str]]:
    """Open ``page``; return (URLs the page requested, per the net log; its console messages)."""
    requests, console, _, _ = open_logged(page, tmp_path)
    return requests, console


def _page_warnings(console: list[str]) -> list[str]:
    """Console lines that tell of a refused or failed load."""
    return [c for c in console if re.search(r"Access to|Failed to load|net::ERR|Not allowed to load", c)]


def test_the_page_requests_nothing_and_the_control_shows_the_log_would_see_it(tmp_path):
    urdf, packages = hostile_package(tmp_path)
    data = synthetic_module().synthetic_data()
    visual = load_visual_model(data.model, urdf, package_dirs=[packages])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        page = write_html(with_changes(data, visual_model=visual), tmp_path / "page.html", speed=0.1)
    assert [w.category for w in caught] == [DroppedReferenceWarning]

    requests, console = _open(page, tmp_path)
    assert requests == [], requests
    assert _page_warnings(console) == [], console
    assert any("ColladaLoader: File version 1.4.1" in c for c in console), console  # the mesh was drawn
    assert not any("flexpin: command skipped" in c for c in console), console

    # control: the same mesh embedded raw, and an image from the web, are seen by the log and console
    meshcat = import_meshcat()
    import meshcat.geometry as mg

    vis = meshcat.Visualizer(window=SceneRecorder())
    raw = (packages / "pkg" / "meshes" / "link.dae").read_text()
    vis["raw"].set_object(mg.MeshGeometry(raw, "dae"))
    control = tmp_path / "control.html"
    html = static_html(vis.window.commands).replace(
        "<body>", '<body><img src="http://example.invalid/x.png">'
    )
    control.write_text(html, encoding="utf-8")
    requests, console = _open(control, tmp_path)
    assert {"http://example.invalid/t.png", "http://example.invalid/x.png"} <= set(requests), requests
    assert any("file:///etc/passwd" in c for c in _page_warnings(console)), console
