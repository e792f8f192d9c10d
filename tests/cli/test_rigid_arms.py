"""An arm of rigid links on joint springs through the CLI: a result by the contract, the figures."""

from __future__ import annotations

import json

import pytest

from flexpin.cli import main
from tests.contract import contract_errors
from tests.elastic.test_turning_springs import spatial_study

SPRINGS = {"j1": 5e3, "j2": 2e3, "j3": 800.0}


def test_rigid_links_on_three_springs_write_a_contract_result(tmp_path, capsys):
    study = spatial_study(tmp_path, "[]", SPRINGS, samples=8)
    out = tmp_path / "out" / "r.json"
    assert main(["run", str(study), "--json", str(out)]) == 0
    assert "arm frequencies" in capsys.readouterr().out
    data = json.loads(out.read_text())
    assert contract_errors(data) == []
    assert data["links"] == {} and len(data["arm_frequencies_hz"]) == 3
    assert data["equilibrium_residual"] < 1e-8


@pytest.mark.slow
def test_rigid_links_on_springs_draw_the_figures(tmp_path, capsys):
    study = spatial_study(tmp_path, "[]", SPRINGS, samples=8)
    assert main(["run", str(study), "--plots", str(tmp_path / "figs")]) == 0
    assert "warning" not in capsys.readouterr().err  # no empty legend on the link figure
    names = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert names == ["deviation.png", "links.png", "path.png", "torques.png"]
