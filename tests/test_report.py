"""The one-page report: its contents, its size, escaping, its file, and headless chromium opening it offline.

The browser tests (slow) open the seed circle's report with chromium's network log on and every host
name resolving nowhere (as the animation's offline test does): no request may leave the page, every
figure of ``flexpin run --plots`` is an inline image, and the embedded animation runs (it reports its
animated objects to the page, which the dumped DOM shows). A control shows that the log sees a request
of a page without the report's Content-Security-Policy, and that the policy blocks it inside a report.
Skips (with the reason) only when no chromium is installed; ``.ci/run`` installs Debian's ``chromium``.
"""

from __future__ import annotations

import dataclasses
import html
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import flexpin
from flexpin.analysis.pipeline import analyze, analyze_rigid
from flexpin.errors import OutputError, UsageError
from flexpin.plots import PLOT_NAMES
from flexpin.reports import (
    Embed,
    Image,
    Section,
    Table,
    page_html,
    report,
    report_html,
    sections,
    sweep_sections,
)
from flexpin.study import load_study
from flexpin.sweep import SCALAR_METRICS
from tests.helpers import EXAMPLES
from tests.viz.helpers import CHROMIUM, animation_of, commands_in_page, open_logged, png_bytes

needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="chromium not installed (apt-get install chromium; .ci/run does it)"
)
HOSTILE = '<script>alert("x")</script><img src=x onerror=alert(1)>&amp;"\''
FIVE_MB = 5_000_000


@pytest.fixture(scope="module")
def seed_study():
    return load_study(EXAMPLES / "seed_circle.toml")


@pytest.fixture(scope="module")
def seed_page(seed_study):
    return report_html(seed_study)


def _embedded(page: str) -> str:
    """The page inside the report's animation frame (its ``srcdoc``, unescaped)."""
    match = re.search(r'<iframe id="animation"[^>]*srcdoc="([^"]*)"', page)
    assert match, "no animation frame"
    return html.unescape(match.group(1))


@pytest.mark.slow
def test_the_seed_report_holds_every_figure_the_numbers_and_the_animation(seed_page):
    names = re.findall(r'<figure data-name="([^"]+)"><img class="flexpin-figure"', seed_page)
    assert tuple(names) == PLOT_NAMES
    assert seed_page.count('src="data:image/png;base64,') == len(PLOT_NAMES)
    # the 3-D error first, the deviation named as its in-plane normal component
    first, second = seed_page.index("max_abs_deflection_m"), seed_page.index("max_abs_deviation_m")
    assert first < second
    assert "in-plane normal component" in seed_page[second : second + 300]
    for text in ("arm_frequencies_hz", "equilibrium_residual", "model", "resonance:", "[trajectory]"):
        assert text in seed_page, text
    assert "link2" in seed_page and "first_frequency_hz" in seed_page and "peak |tau|" in seed_page
    clips = animation_of(commands_in_page(_embedded(seed_page)))
    assert len(clips) > 10  # the links' elements, the ghost's bodies, the paths


@pytest.mark.slow
def test_the_seed_report_is_under_five_megabytes(seed_page):
    size = len(seed_page.encode("utf-8"))
    assert size < FIVE_MB, f"the seed circle's report has {size / 1e6:.2f} MB"


@pytest.mark.slow
def test_the_page_says_it_loads_nothing(seed_page):
    policy = re.search(r'http-equiv="Content-Security-Policy" content="([^"]*)"', seed_page)
    assert policy and "default-src &#x27;none&#x27;" in policy.group(1)
    # no attribute of the report (outside the frame's srcdoc) names another place
    outside = re.sub(r'srcdoc="[^"]*"', "", seed_page)
    assert not re.search(r'(?i)\b(src|href)="(?!data:image/png;base64,)', outside)


def test_every_user_string_is_escaped():
    png = png_bytes()
    page = page_html(
        HOSTILE,
        [
            Section(
                HOSTILE,
                paragraphs=(HOSTILE,),
                items=(HOSTILE,),
                tables=(Table((HOSTILE, "n"), ((HOSTILE, 1.5), ([HOSTILE], {HOSTILE: 1}))),),
                figures=(Image(HOSTILE, png, HOSTILE),),
                embed=Embed("frame", f"<html><body>{HOSTILE}</body></html>", HOSTILE),
            )
        ],
    )
    assert "<script>alert" not in page and "<img src=x" not in page
    assert page.count("<script>") == 1  # the page's own listener; the frame's text is an attribute
    frame = re.search(r'srcdoc="([^"]*)"', page)
    assert frame and HOSTILE in html.unescape(frame.group(1))  # shown as given, inside the sandbox
    assert 'sandbox="allow-scripts"' in page


def test_a_hostile_study_file_name_and_warning_are_escaped(tmp_path, monkeypatch):
    monkeypatch.setattr(sections, "result_figures", lambda result, scale: {})  # no user text in PNGs
    path = tmp_path / "<img src=x onerror=alert(1)>.toml"
    urdf = tmp_path / "<script>alert(2)<.urdf"  # a study value: the robot's file name
    shutil.copy(EXAMPLES.parent / "robots" / "two_link.urdf", urdf)
    text = (EXAMPLES / "seed_circle.toml").read_text().replace("../robots/two_link.urdf", urdf.name)
    path.write_text(text.replace("samples = 32", "samples = 8"))
    study = load_study(path)
    result = dataclasses.replace(analyze(study), warnings=(HOSTILE,))
    page = page_html(path.name, sections.result_sections(result, study_path=study.path, animation=False))
    assert "<img src=x onerror" not in page and "<script>alert" not in page
    assert "&lt;img src=x onerror=alert(1)&gt;.toml" in page
    assert "&lt;script&gt;alert(2)&lt;.urdf" in page
    assert html.escape(HOSTILE) in page


def test_a_sweep_report_has_its_table_and_plot():
    runs = [
        {"section.area_m2": a, **{m: a * k for k, m in enumerate(SCALAR_METRICS, 1)}, "status": "ok"}
        for a in (1e-4, 2e-4, 3e-4)
    ]
    runs.append({"section.area_m2": 4e-4, "status": f"failed: {HOSTILE}"})
    sweep = {"schema": "flexpin.sweep/1", "study": None, "varied": ["section.area_m2"], "runs": runs}
    page = report_html(sweep, study=load_study(None))
    assert page.count('class="flexpin-figure"') == 1 and 'data-name="sweep.png"' in page
    runs_table = page[page.index("<caption>Runs</caption>") :].split("</table>")[0]
    assert runs_table.count("<tr>") == 1 + 4  # the header, a row per run
    assert "1 failed" in page and "&lt;script&gt;" in page and "<script>alert" not in page
    assert "[section]" in page
    with pytest.raises(UsageError, match="flexpin.sweep/1"):
        sweep_sections({"schema": "flexpin.result/1"})


def test_a_rigid_only_result_is_reported_without_the_flexible_parts():
    result = analyze_rigid(load_study(None, {"trajectory.samples": 8}))
    page = report_html(result)
    assert 'data-name="torques.png"' in page and page.count('class="flexpin-figure"') == 1
    assert "rigid-only result" in page and "<iframe" not in page


def test_a_large_animation_leaves_the_meshes_out(monkeypatch):
    monkeypatch.setattr(sections, "result_figures", lambda result, scale: {})
    result = analyze(load_study(None, {"trajectory.samples": 8}))
    monkeypatch.setattr(sections, "ANIMATION_BUDGET_BYTES", 1)
    page = report_html(result)
    assert "visual meshes are left out of the animation" in page
    decoded = commands_in_page(_embedded(page))
    assert not [c for c in decoded if c["type"] == "set_object" and "/visuals" in c["path"]]
    assert animation_of(decoded)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: report_html(42), "expected a flexpin.Study"),
        (lambda: report_html(load_study(None), scale=float("nan")), "--scale"),
        (lambda: report_html(load_study(None), title=5), "title must be a string"),
        (lambda: page_html("t", ["not a section"]), "must be flexpin.reports.Section"),
        (lambda: Table(("a", "b"), ((1,),)), "row 0 has 1 cells"),
        (lambda: Image("x.png", b"GIF89a"), "bytes of a PNG"),
        (lambda: Embed("a b", "<p>"), "letters, digits"),
        (lambda: report(load_study(None), 3), "path must be a file name"),
    ],
)
def test_bad_arguments_are_usage_errors(call, message):
    with pytest.raises(UsageError, match=re.escape(message)):
        call()


def test_report_writes_atomically_and_refuses_what_is_not_a_regular_file(tmp_path, monkeypatch):
    monkeypatch.setattr(sections, "result_figures", lambda result, scale: {})
    result = analyze(load_study(None, {"trajectory.samples": 8}))
    target = report(result, tmp_path / "r.html", animation=False)
    assert target.read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
    link = tmp_path / "link.html"
    link.symlink_to(target)
    before = sorted(os.listdir(tmp_path))
    for bad in (link, tmp_path, Path("/dev/null")):
        with pytest.raises(OutputError):
            report(result, bad, animation=False)
    assert sorted(os.listdir(tmp_path)) == before
    assert flexpin.report is report


# -- headless chromium -------------------------------------------------------------------------------
@pytest.mark.slow
@needs_chromium
def test_chromium_renders_the_seed_report_offline_with_every_figure_and_the_animation(tmp_path, seed_page):
    page = tmp_path / "report.html"
    page.write_text(seed_page, encoding="utf-8")
    # ready once the animation in the frame has told the page it loaded
    loaded = 'document.querySelector("iframe[data-actions]") !== null'
    requests, console, dom, seconds = open_logged(page, tmp_path, ready=loaded)
    assert requests == [], requests
    assert not [c for c in console if re.search(r"Refused|Failed to load|net::ERR|command skipped", c)], (
        console
    )
    shown = re.findall(r'<img class="flexpin-figure" alt="([^"]+)" src="data:image/png;base64,', dom)
    assert tuple(shown) == PLOT_NAMES
    assert dom.count("<iframe") == 1, "no animation frame in the DOM"
    animated = len(animation_of(commands_in_page(_embedded(seed_page))))
    actions = re.search(r'data-actions="(\d+)"', dom)
    assert actions and int(actions.group(1)) == animated
    duration = re.search(r'data-duration="([0-9.e+-]+)"', dom)
    assert duration and float(duration.group(1)) == pytest.approx(0.1, rel=1e-6)  # one period, real time
    print(f"report {len(seed_page.encode()) / 1e6:.2f} MB rendered in {seconds:.1f} s")


@pytest.mark.slow
@needs_chromium
def test_the_policy_blocks_a_request_that_the_log_would_see(tmp_path):
    leak = '<html><body><img src="http://example.invalid/leak.png"></body></html>'
    control = tmp_path / "control.html"
    control.write_text(leak, encoding="utf-8")
    requests, _, _, _ = open_logged(control, tmp_path)
    assert "http://example.invalid/leak.png" in requests, requests

    page = tmp_path / "blocked.html"
    page.write_text(page_html("t", [Section("s", embed=Embed("frame", leak))]), encoding="utf-8")
    requests, console, _, _ = open_logged(page, tmp_path)
    assert requests == [], requests
    assert any("Content Security Policy" in c for c in console), console


def test_the_image_helper_renders_a_matplotlib_figure():
    from matplotlib.figure import Figure

    fig = Figure(figsize=(1, 1))
    fig.add_subplot().plot(np.arange(3))
    img = sections.image("x.png", fig)
    assert img.png.startswith(b"\x89PNG")
