"""Command line: the result file keeps the contract; every bad input is one line, exit 2, nothing written."""

import json
import subprocess
import sys

import pytest

from flexpin.cli import main
from tests.contract import contract_errors
from tests.helpers import EXAMPLES, ROOT


def test_run_writes_a_contract_result(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert (
        main(
            ["run", str(EXAMPLES / "seed_line.toml"), "--set", "section.area_m2=1050e-6", "--json", str(out)]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "peak |tau|" in text and "equilibrium residual" in text
    data = json.loads(out.read_text())
    assert data["study"]["section"]["area_m2"] == 1050e-6
    assert len(data["flexible_path_m"]) == len(data["time_s"])
    assert contract_errors(json.loads(out.read_text())) == []


def test_module_entry_point(tmp_path):
    env = {"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run([sys.executable, "-m", "flexpin", "run"], capture_output=True, text=True, env=env)
    assert proc.returncode == 0, proc.stderr
    assert "j2" in proc.stdout


def _bad_urdf_study(tmp_path):
    (tmp_path / "bad.urdf").write_text("this is not a robot description")
    study = (EXAMPLES / "seed_circle.toml").read_text().replace('"../robots/two_link.urdf"', '"bad.urdf"')
    (tmp_path / "s.toml").write_text(study)
    return [str(tmp_path / "s.toml")]


CASES = {
    "unreachable": (
        ["--set", "trajectory.radius_m=0.5"],
        "sample 0: point .* is out of reach: .*outside the reach",
    ),
    "singular": (
        ["--set", "trajectory.center_m=[0.35, 0.0, 0.0]", "--set", "trajectory.radius_m=0.35"],
        "singular",
    ),
    "unknown frame": (["--set", "robot.end_frame=tipp"], "unknown frame 'tipp' .*the model has: .*tip"),
    "unknown key": (["--set", "payload.magnitude=3"], "did you mean 'payload.magnitude_n'"),
    "negative": (["--set", "section.area_m2=-1e-4"], "section.area_m2 must be positive"),
    "zero": (["--set", "material.youngs_modulus_pa=0"], "youngs_modulus_pa must be positive"),
    "nan": (["--set", "material.density_kg_m3=nan"], "density_kg_m3 must be finite, got nan"),
    "missing file": (["/nonexistent/study.toml"], "does not exist"),
    "missing urdf": (["--set", "robot.urdf=nothere.urdf"], "does not exist"),
}


@pytest.mark.parametrize("name", [*CASES, "malformed urdf"])
def test_bad_input_is_one_line_exit_2(name, tmp_path, capsys):
    if name == "malformed urdf":
        args, pattern = _bad_urdf_study(tmp_path), "malformed URDF"
    else:
        args, pattern = CASES[name]
    if not args[0].endswith(".toml"):
        args = [str(EXAMPLES / "seed_circle.toml"), *args]
    out = tmp_path / "keep.json"
    out.write_text("keep")
    code = main(["run", *args, "--json", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("flexpin: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    import re

    assert re.search(pattern, err), err
    assert out.read_text() == "keep"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".keep")] == []


def test_missing_output_directory_is_checked_first(tmp_path, capsys):
    # one missing folder is created (as --plots does); a missing folder inside it is refused
    assert main(["run", "--json", str(tmp_path / "no" / "such" / "r.json")]) == 2
    assert "does not exist" in capsys.readouterr().err
