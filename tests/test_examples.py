"""Every file in ``examples/`` runs: each study through the command line, each script as a subprocess.

Everything is written into the test's own folder; a new example needs its line here (the first test
fails otherwise).
"""

import json
import subprocess
import sys

import pytest

from flexpin.cli import main
from tests.contract import contract_errors
from tests.helpers import EXAMPLES, ROOT

#: study file -> the largest deviation [m] it must show, within 10 % (a key figure of each).
STUDIES = {
    "seed_circle.toml": 4.02e-3,
    "seed_line.toml": 1.36e-3,
    "seed_inp.toml": 4.02e-3,
    "seed_sys.toml": 4.02e-3,
    "ur5_line.toml": 5.42e-5,
    "panda_circle.toml": 1.04e-4,
    "seed_move.toml": 2.56e-4,  # a joint motion: |deflection|
    "ur5_move.toml": 1.64e-4,
}
#: script -> (arguments, a line its output must hold); ``{tmp}`` is the test's folder.
SCRIPTS = {
    "with_pinocchio.py": ([], "tau_vs_user_rnea_nm"),
    "animate_synthetic.py": (["{tmp}/synthetic.html"], "max_tip_deflection_m"),
    "seed_study.py": (["--out", "{tmp}/figures", "--points", "2"], "circle_area"),
    "joint_trajectory.py": ([], "largest deflection during the move"),
}
#: files that are data of another example, not examples themselves
DATA = {"M2L.INP", "M2L.SYS"}


def test_every_example_file_is_run_here():
    files = {p.name for p in EXAMPLES.iterdir() if p.is_file()}
    assert files == set(STUDIES) | set(SCRIPTS) | DATA


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_study_runs_through_the_command_line(name, tmp_path, capsys):
    out = tmp_path / "result.json"
    assert main(["run", str(EXAMPLES / name), "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert contract_errors(result) == []
    assert result["max_abs_deviation_m"] == pytest.approx(STUDIES[name], rel=0.1)
    assert "deviation: max" in capsys.readouterr().out
    assert [p.name for p in tmp_path.iterdir()] == ["result.json"]


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_script_runs_and_writes_only_into_its_folder(name, tmp_path):
    args, expected = SCRIPTS[name]
    work = tmp_path / "cwd"
    work.mkdir()
    argv = [a.format(tmp=tmp_path) for a in args]
    figures = {p: p.stat().st_mtime_ns for p in (ROOT / "docs" / "figures").iterdir()}
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *argv], cwd=work, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert expected in done.stdout
    assert not list(work.iterdir())  # nothing written where it ran ...
    assert {p: p.stat().st_mtime_ns for p in (ROOT / "docs" / "figures").iterdir()} == figures  # nor there
    if name == "seed_study.py":
        assert (tmp_path / "figures" / "seed_figure3.png").stat().st_size > 0
    if name == "animate_synthetic.py":
        assert (tmp_path / "synthetic.html").read_text().startswith("<!DOCTYPE html>")
