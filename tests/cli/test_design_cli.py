"""``flexpin design``: the design file and the plot (all or none), progress on stderr, and one-line
refusals (exit 2) for bad flags, unknown keys and metrics, and limits nothing in the box meets."""

import json

import pytest

import flexpin.sizing.search
from flexpin.cli import main
from tests.helpers import EXAMPLES

STUDY = EXAMPLES / "seed_circle.toml"
FAST = ["--set", "trajectory.samples=16", "--set", "analysis.method=quasistatic"]
DESIGN = ["design", str(STUDY), *FAST]


def _refused(code, err, *words):
    assert code == 2, err
    assert err.startswith("flexpin: error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    for word in words:
        assert word in err, (word, err)


def test_the_design_file_and_the_plot(tmp_path, capsys):
    out, plot = tmp_path / "d.json", tmp_path / "conv.png"
    args = ["--var", "section.area_m2=600e-6:1400e-6", "--limit", "max_abs_deviation_m<=0.002"]
    assert main([*DESIGN, *args, "--max-analyses", "30", "--json", str(out), "--plot", str(plot)]) == 0
    captured = capsys.readouterr()
    data = json.loads(out.read_text())
    assert data["schema"] == "flexpin.design/1"
    assert list(data)[:2] == ["schema", "objective"]
    assert set(data) >= {"optimum", "metrics", "active_limits", "evaluations"}
    assert data["active_limits"] == ["max_abs_deviation_m<=0.002"]
    area = data["optimum"]["section.area_m2"]
    assert 600e-6 < area < 1400e-6 and data["metrics"]["max_abs_deviation_m"] <= 0.002 * (1 + 1e-6)
    rows = data["evaluations"]
    assert len(rows) == data["analyses"] <= 30
    assert all(
        {"section.area_m2", "max_abs_deviation_m", "flexible_mass_kg", "status"} <= set(r) for r in rows
    )
    assert plot.read_bytes().startswith(b"\x89PNG")
    assert (
        "optimum: section.area_m2=" in captured.out
        and "active limits: max_abs_deviation_m<=0.002" in captured.out
    )
    assert "design: analysis 1: section.area_m2=0.0006" in captured.err


def test_quiet_prints_no_progress(capsys):
    args = ["--var", "section.area_m2=800e-6:1200e-6", "--limit", "max_abs_deviation_m<=0.002", "--quiet"]
    assert main([*DESIGN, *args, "--max-analyses", "30"]) == 0
    assert capsys.readouterr().err == ""


def test_infeasible_limits_exit_2_naming_the_limit(tmp_path, capsys):
    out = tmp_path / "d.json"
    args = ["--var", "section.area_m2=200e-6:1000e-6", "--limit", "max_abs_deviation_m<=1e-4", "--quiet"]
    code = main([*DESIGN, *args, "--max-analyses", "12", "--json", str(out)])
    _refused(
        code,
        capsys.readouterr().err,
        "--limit max_abs_deviation_m<=0.0001",
        "the best max_abs_deviation_m found",
    )
    assert list(tmp_path.iterdir()) == []


def _no_analysis(monkeypatch):
    def analyze(*args, **kwargs):
        raise AssertionError("an analysis ran before the flags were checked")

    monkeypatch.setattr(flexpin.sizing.search, "analyze", analyze)


@pytest.mark.parametrize(
    ("flags", "words"),
    [
        (["--var", "section.area_m2"], ["--var", "expected KEY=LO:HI"]),
        (["--var", "section.area_m2=5:1"], ["--var section.area_m2", "inverted range"]),
        (["--var", "section.aera_m2=1e-4:2e-4"], ["--var section.aera_m2", "area_m2"]),
        (
            ["--var", "section.area_m2=1e-4:2e-4", "--limit", "max_abs_deviation_m=1"],
            ["--limit", "METRIC<=VALUE"],
        ),
        (
            ["--var", "section.area_m2=1e-4:2e-4", "--limit", "deviation<=1"],
            ["--limit deviation: unknown metric"],
        ),
        (["--var", "section.area_m2=1e-4:2e-4", "--objective", "cost"], ["--objective cost: unknown metric"]),
    ],
)
def test_bad_flags_exit_2_naming_the_flag(flags, words, tmp_path, monkeypatch, capsys):
    _no_analysis(monkeypatch)
    code = main([*DESIGN, *flags, "--json", str(tmp_path / "d.json")])
    _refused(code, capsys.readouterr().err, *words)
    assert list(tmp_path.iterdir()) == []
