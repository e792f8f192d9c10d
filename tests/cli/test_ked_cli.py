"""Command line of the flexible analysis: run --plots, sweep, modes, seed-study; and the examples."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from flexpin.cli import main
from flexpin.sweep import grid, parse_vary, sweep_csv
from tests.contract import contract_errors

ROOT = Path(__file__).resolve().parents[2]


def test_run_writes_a_full_contract_result_and_figures(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["run", "--json", str(out), "--plots", str(tmp_path / "figs")]) == 0
    text = capsys.readouterr().out
    assert "deviation: max" in text and "arm frequencies" in text and "warning: resonance" in text
    r = json.loads(out.read_text())
    assert r["max_abs_deviation_m"] == pytest.approx(max(abs(d) for d in r["deviation_m"]))
    assert len(r["flexible_path_m"]) == 32
    for name in ("path.png", "deviation.png", "torques.png", "links.png"):
        png = tmp_path / "figs" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert contract_errors(json.loads(out.read_text())) == []


def test_parse_vary_and_grid():
    assert parse_vary("links.elements=4:16:4").values == (4, 8, 12, 16)
    v = parse_vary("section.area_m2=500e-6:1000e-6:3")
    np.testing.assert_allclose(v.values, [500e-6, 750e-6, 1000e-6])
    assert len(grid([parse_vary("a=1:2:2"), parse_vary("b=1:3:3")])) == 6
    for bad in ("x", "a=1:2", "a=2:1:3", "a=1:1:3", "a=1:2:0", "a=1:2:1.5", "a=nan:1:2"):
        with pytest.raises(Exception) as info:
            parse_vary(bad)
        assert type(info.value).__name__ == "UsageError"  # a flag, not a study key


def test_sweep_keeps_failed_points_and_writes_json_csv_plot(tmp_path, capsys):
    study = ROOT / "examples" / "seed_circle.toml"
    out, csv, png = tmp_path / "s.json", tmp_path / "s.csv", tmp_path / "s.png"
    code = main(
        [
            "sweep",
            str(study),
            "--vary",
            "trajectory.radius_m=0.1:0.9:2",
            "--quiet",
            "--json",
            str(out),
            "--csv",
            str(csv),
            "--plot",
            str(png),
        ]
    )
    assert code == 0
    s = json.loads(out.read_text())
    assert s["schema"] == "flexpin.sweep/1" and s["varied"] == ["trajectory.radius_m"]
    ok, failed = s["runs"]
    assert ok["status"] == "ok" and ok["max_abs_deviation_m"] > 0
    assert failed["status"].startswith("error:") and "reach" in failed["status"]  # 0.9 m is out of reach
    head = "trajectory.radius_m,max_abs_deflection_m,max_abs_deviation_m"
    assert csv.read_text().splitlines()[0].startswith(head)
    assert png.stat().st_size > 5_000
    assert sweep_csv(s).count("\n") == 3
    assert "1 failed" in capsys.readouterr().out


def test_sweep_over_the_length_ratio_keeps_the_total_length(tmp_path):
    out = tmp_path / "s.json"
    assert (
        main(
            [
                "sweep",
                str(ROOT / "examples" / "seed_circle.toml"),
                "--vary",
                "geometry.length_ratio=1:2:2",
                "--set",
                "analysis.method=quasistatic",
                "--quiet",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    runs = json.loads(out.read_text())["runs"]
    assert [r["status"] for r in runs] == ["ok", "ok"]
    assert runs[1]["max_abs_deviation_m"] > runs[0]["max_abs_deviation_m"]


def test_modes_command(tmp_path, capsys):
    out = tmp_path / "m.json"
    assert main(["modes", "--json", str(out)]) == 0
    m = json.loads(out.read_text())
    f = m["arm_frequencies_hz"]
    assert len(f) >= 3 and f == sorted(f)
    assert f[0] < m["links"]["link3"]["first_frequency_hz"] < m["links"]["link2"]["first_frequency_hz"]
    assert "arm mode 1" in capsys.readouterr().out


def test_seed_study_example_writes_figures_and_numbers(tmp_path):
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import seed_study
    finally:
        sys.path.pop(0)
    small = (("area", "section.area_m2", (500e-6, 1050e-6), "A [mm^2]", 1e6),)
    numbers = seed_study.main(tmp_path, small)
    for case in ("circle", "line"):
        a500, a1050 = numbers[f"{case}_area"]
        assert a500 > a1050 > 0  # thicker links deviate less
    for name in ("seed_figure2.png", "seed_figure3.png", "seed_figure4.png", "seed_circle_area.csv"):
        assert (tmp_path / name).stat().st_size > 0


def test_bad_vary_and_output_paths_are_user_errors(tmp_path, capsys):
    study = str(ROOT / "examples" / "seed_circle.toml")
    assert main(["sweep", study, "--vary", "section.area_m2=2:1:3", "--quiet"]) == 2
    assert "inverted range" in capsys.readouterr().err
    assert main(["run", "--plots", str(tmp_path / "missing" / "figs")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["animate", "--scale", "-1", "--html", str(tmp_path / "a.html")]) == 2
    assert not (tmp_path / "a.html").exists()


def test_animate_writes_the_analysed_arm_as_one_offline_page(tmp_path, capsys):
    from tests.viz.helpers import animation_of, commands_in_page

    page = tmp_path / "arm.html"
    assert main(["animate", "--html", str(page), "--scale", "50", "--speed", "0.5"]) == 0
    clips = animation_of(commands_in_page(page.read_text()))
    link3 = [path for path in clips if "link3" in path]
    assert link3, sorted(clips)
    keys = next(iter(clips[link3[0]]["tracks"].values()))
    assert len(keys) == 33  # one keyframe per output sample, plus sample 0 again to close the loop
    assert "wrote" in capsys.readouterr().out
