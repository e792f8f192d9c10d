"""The command line on the real-arm examples: run, sweep and animate (meshes drawn) for UR5 and Panda."""

import json
from pathlib import Path

import pytest

from flexpin.cli import main
from tests.contract import contract_errors

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
QUICK = ["--set", "trajectory.samples=8", "--set", "analysis.method=quasistatic"]


@pytest.mark.parametrize("case", ["ur5_line", "panda_circle"])
def test_run_writes_a_contract_result(case, tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["run", str(EXAMPLES / f"{case}.toml"), *QUICK, "--json", str(out)]) == 0
    r = json.loads(out.read_text())
    assert len(r["deflection_m"]) == 8 and len(r["deflection_m"][0]) == 3
    assert r["equilibrium_residual"] < 1e-10
    text = capsys.readouterr().out
    assert "end-point error |FB - RB|: max" in text and "(its in-plane normal component)" in text
    assert contract_errors(json.loads(out.read_text())) == []


def test_sweep_over_the_tube_wall(tmp_path):
    out = tmp_path / "s.json"
    study = str(EXAMPLES / "ur5_line.toml")
    assert (
        main(
            ["sweep", study, "--vary", "section.wall_m=0.003:0.005:2", *QUICK, "--json", str(out), "--quiet"]
        )
        == 0
    )
    runs = json.loads(out.read_text())["runs"]
    assert len(runs) == 2
    # a thicker wall is stiffer: less deviation
    assert runs[1]["max_abs_deviation_m"] < runs[0]["max_abs_deviation_m"]


@pytest.mark.parametrize(("case", "meshes"), [("ur5_line", 7), ("panda_circle", 11)])
def test_animate_draws_the_robot_meshes(case, meshes, tmp_path):
    from tests.viz.helpers import commands_in_page

    page = tmp_path / "arm.html"
    assert main(["animate", str(EXAMPLES / f"{case}.toml"), *QUICK, "--html", str(page)]) == 0
    objects = [c for c in commands_in_page(page.read_text()) if c["type"] == "set_object"]
    # a mesh above the face budget comes decimated, as an STL (flexpin.viz.decimate)
    dae = [
        c
        for c in objects
        if any(g.get("format") in ("dae", "stl") for g in c["object"].get("geometries", []))
    ]
    assert len(dae) >= meshes, [c["path"] for c in objects]
