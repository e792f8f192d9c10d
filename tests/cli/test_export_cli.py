"""flexpin export: arm.inp and arm.apdl in the folder; bad flags are one line, exit 2, nothing written."""

import numpy as np
import pytest

from flexpin.cli import main
from flexpin.export import read_dat
from tests.export._ccx import needs_ccx, run_ccx


def test_export_writes_both_files(tmp_path, capsys):
    out = tmp_path / "deck"
    assert main(["export", "--sample", "3", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "output sample 3" in text and "arm.inp" in text and "arm.apdl" in text
    assert sorted(p.name for p in out.iterdir()) == ["arm.apdl", "arm.inp"]
    assert "whole-arm structure at sample 3" in (out / "arm.inp").read_text()
    assert "BEAM188" in (out / "arm.apdl").read_text()


def test_export_one_format(tmp_path):
    assert main(["export", "--format", "apdl", "--out", str(tmp_path)]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["arm.apdl"]


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--sample", "32"], "--sample must be an integer in [0, 31]"),
        (["--sample", "-1"], "--sample must be an integer in [0, 31]"),
        (["--format", "nastran"], "invalid choice"),
        (["--sample", "x"], "invalid int value"),
    ],
)
def test_export_bad_flags(tmp_path, capsys, flags, message):
    out = tmp_path / "deck"
    assert main(["export", *flags, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()


def test_export_out_is_a_file(tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    assert main(["export", "--out", str(tmp_path / "f")]) == 2
    assert "--out" in capsys.readouterr().err


@needs_ccx
def test_exported_deck_runs_in_calculix(tmp_path):
    assert (
        main(["export", "--set", "analysis.in_plane_only=true", "--format", "ccx", "--out", str(tmp_path)])
        == 0
    )
    u, freqs = run_ccx((tmp_path / "arm.inp").read_text(), tmp_path / "run")
    np.testing.assert_allclose(freqs[:3], [49.21, 138.31, 578.27], rtol=2e-4)
    assert np.abs(u).max() > 1e-4
    assert read_dat((tmp_path / "run" / "arm.dat").read_text())[1].size == 6
