"""``flexpin compensate``: the joint file and the summary written together, the file runs as a
``joint_file``; a case that cannot converge fails with one line, exit 2, nothing written."""

import json

import numpy as np

from flexpin.cli import main
from tests.helpers import EXAMPLES

STUDY = EXAMPLES / "seed_circle.toml"
FAST = ["--set", "analysis.in_plane_only=true", "--set", "trajectory.samples=16", "--set", "links.elements=4"]


def test_compensate_writes_a_joint_file_that_flexpin_run_follows(tmp_path, capsys):
    csv, out = tmp_path / "traj.csv", tmp_path / "c.json"
    assert main(["compensate", str(STUDY), *FAST, "--out", str(csv), "--json", str(out)]) == 0
    summary = json.loads(out.read_text())
    assert summary["schema"] == "flexpin.compensate/1" and summary["motion"] == "periodic"
    assert summary["error_after_m"] < 0.01 * summary["error_before_m"]
    assert np.all(np.diff(summary["residual_history_m"]) < 0) and summary["iterations"] <= 6
    assert set(summary["joint_correction_rad"]) == {"j2", "j3"}
    text = capsys.readouterr().out
    assert "error max |FB - required|" in text and "iterations:" in text
    first = json.loads(out.read_text())
    required = tmp_path / "required.json"
    assert main(["run", str(STUDY), *FAST, "--json", str(required)]) == 0
    runs = tmp_path / "run.json"
    flags = ["--set", 'trajectory.kind="joint_file"', "--set", f'trajectory.file="{csv}"']
    flags += ["--set", "trajectory.periodic=true", "--unset", "trajectory.samples"]
    for key in ("center_m", "radius_m", "normal", "start_direction", "speed_cpm"):
        flags += ["--unset", f"trajectory.{key}"]
    assert main(["run", str(STUDY), *FAST[:2], *FAST[4:], *flags, "--json", str(runs)]) == 0
    p_req = np.array(json.loads(required.read_text())["rigid_path_m"])
    p_fb = np.array(json.loads(runs.read_text())["flexible_path_m"])
    assert np.linalg.norm(p_fb - p_req, axis=1).max() <= first["tolerance_m"]


def test_bad_max_iterations_is_refused_before_any_work(tmp_path, capsys):
    csv = tmp_path / "traj.csv"
    assert main(["compensate", str(STUDY), "--out", str(csv), "--max-iterations", "0"]) == 2
    assert "--max-iterations must be >= 1" in capsys.readouterr().err
    assert not csv.exists()


def test_near_resonance_exits_2_and_writes_nothing(tmp_path, capsys):
    csv, out = tmp_path / "traj.csv", tmp_path / "c.json"
    args = ["compensate", str(STUDY), *FAST, "--set", "trajectory.speed_cpm=3000"]
    assert main([*args, "--out", str(csv), "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexpin: error: compensate: the residual grows") and "resonance" in err
    assert len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []
