"""Rough edges a newcomer hits: a missing output folder, ``--version``, switching the path kind,
``--unset``, the sweep CSV's numbers, the headline of the summary."""

from __future__ import annotations

import json
import shutil

import pytest

import flexpin
import flexpin.cli
from flexpin.cli import main
from flexpin.study.parse import load_study
from flexpin.sweep import sweep_csv
from tests.contract import contract_errors
from tests.helpers import EXAMPLES, ROOT

FAST = ["--set", "trajectory.samples=8", "--set", "analysis.method=quasistatic"]


def _fresh_clone(tmp_path):
    for folder in ("examples", "robots"):
        shutil.copytree(ROOT / folder, tmp_path / folder)
    return tmp_path


def test_the_readme_run_command_works_on_a_fresh_clone(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(_fresh_clone(tmp_path))
    argv = "run examples/seed_line.toml --set section.area_m2=1050e-6 --json out/line.json --plots out/"
    assert main([*argv.split(), *FAST]) == 0
    data = json.loads((tmp_path / "out" / "line.json").read_text())
    assert contract_errors(data) == []
    assert (tmp_path / "out" / "path.png").is_file()


def test_json_creates_its_missing_folder_and_removes_it_again_on_failure(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--json", "res/x.json", *FAST]) == 0
    assert (tmp_path / "res" / "x.json").is_file()
    far = ["--set", "trajectory.center_m=[5.0, 0.0, 0.0]"]  # out of reach: the analysis fails
    assert main(["run", "--json", "gone/x.json", *FAST, *far]) == 2
    assert not (tmp_path / "gone").exists()
    assert main(["run", "--json", "no/such/x.json", *FAST]) == 2  # one level, as --plots
    assert "does not exist" in capsys.readouterr().err


def test_sweep_outputs_create_one_missing_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    study = str(EXAMPLES / "seed_circle.toml")
    argv = ["sweep", study, "--vary", "section.area_m2=3e-4:5e-4:2", "--workers", "1", "--quiet"]
    assert main([*argv, "--json", "s/a.json", "--csv", "s/a.csv", *FAST]) == 0
    assert (tmp_path / "s" / "a.json").is_file() and (tmp_path / "s" / "a.csv").is_file()


def test_version_prints_the_package_version(capsys):
    with pytest.raises(SystemExit) as exit_info:
        flexpin.cli.build_parser().parse_args(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"flexpin {flexpin.__version__}"
    assert main(["--version"]) == 0


def test_switching_the_path_kind_drops_the_old_kinds_keys():
    line = {
        "trajectory.kind": "line",
        "trajectory.start_m": [0.412, 0.11, 0.0],
        "trajectory.end_m": [0.412, 0.31, 0.0],
    }
    study = load_study(EXAMPLES / "seed_circle.toml", line)
    raw = study.resolved()["trajectory"]
    assert raw["kind"] == "line" and "radius_m" not in raw and "center_m" not in raw
    with pytest.raises(flexpin.FlexpinError, match="start_m"):  # the new kind's own keys are needed
        load_study(EXAMPLES / "seed_circle.toml", {"trajectory.kind": "line"})
    with pytest.raises(flexpin.FlexpinError, match="radius_mm"):  # a misspelt key is still refused
        load_study(EXAMPLES / "seed_circle.toml", {**line, "trajectory.radius_mm": 0.1})


def test_unset_removes_a_key_and_names_a_missing_one(capsys):
    study = load_study(EXAMPLES / "seed_circle.toml", unset=["payload.magnitude_n", "ik"])
    assert study.payload.magnitude_n == 50.0  # the default
    with pytest.raises(flexpin.FlexpinError, match=r"--unset payload\.nope: the study has no such key"):
        load_study(EXAMPLES / "seed_circle.toml", unset=["payload.nope"])
    assert main(["run", "--unset", "trajectory.radius_m", *FAST]) == 2
    assert "trajectory.radius_m is required" in capsys.readouterr().err


def test_sweep_csv_writes_the_shortest_round_trip_numbers():
    sweep = {
        "varied": ["section.area_m2"],
        "runs": [{"section.area_m2": 0.00039999999999999996, "max_abs_deflection_m": 1 / 3, "status": "ok"}],
    }
    row = sweep_csv(sweep).splitlines()[1].split(",")
    assert row[0] == "0.0004"
    assert row[1] == "0.333333333333333"


def test_summary_puts_the_3d_error_first_and_labels_the_deviation(capsys):
    assert main(["run", *FAST]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].startswith("  end-point error |FB - RB|: max ")
    assert lines[2].startswith("  deviation: max ")
    assert lines[2].endswith("mm (its in-plane normal component)")
    assert lines[3].startswith("  end rotation: max ")


def test_animate_html_creates_its_missing_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["animate", "--html", "pages/arm.html", *FAST]) == 0
    page = (tmp_path / "pages" / "arm.html").read_text(encoding="utf-8")
    assert 'id="flexpin-time"' in page
