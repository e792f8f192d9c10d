"""``flexpin report``: the page of a study or a sweep; bad flags exit 2 with one line, nothing written."""

from __future__ import annotations

import os

import pytest

from flexpin.cli import main
from tests.helpers import EXAMPLES

STUDY = str(EXAMPLES / "seed_circle.toml")
QUICK = ["--set", "trajectory.samples=8"]


def _one_line_error(capsys, code: int) -> str:
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize(
    ("flags", "flag"),
    [
        (["--scale", "nan"], "--scale"),
        (["--scale", "-1"], "--scale"),
        (["--scale", "1e300"], "--scale"),
        (["--vary", "section.area_m2=1:2"], "section.area_m2"),
        (["--vary", "nonsense"], "nonsense"),
    ],
)
def test_bad_flags_are_refused_before_the_study_is_read(tmp_path, capsys, flags, flag):
    code = main(["report", str(tmp_path / "no_such_study.toml"), *flags, "--out", str(tmp_path / "r.html")])
    err = _one_line_error(capsys, code)
    assert flag in err and "no_such_study" not in err, err
    assert not list(tmp_path.iterdir())


def test_argparse_refusals_exit_2(tmp_path, capsys):
    assert main(["report", STUDY]) == 2  # --out is required
    assert "--out" in capsys.readouterr().err
    assert main(["report", STUDY, "--out", str(tmp_path / "r.html"), "--workers", "two"]) == 2
    assert "--workers" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_zero_workers_for_a_sweep_is_refused(tmp_path, capsys):
    argv = ["report", STUDY, *QUICK, "--vary", "section.area_m2=3e-4:6e-4:2", "--workers", "0"]
    err = _one_line_error(capsys, main([*argv, "--out", str(tmp_path / "r.html")]))
    assert "--workers" in err
    assert not list(tmp_path.iterdir())


def test_outputs_that_are_not_regular_files_are_refused_before_the_analysis(tmp_path, capsys):
    target = tmp_path / "real.html"
    target.write_text("old")
    link = tmp_path / "link.html"
    link.symlink_to(target)
    study = tmp_path / "s.toml"
    robots = (EXAMPLES.parent / "robots").as_posix()
    study.write_text((EXAMPLES / "seed_circle.toml").read_text().replace("../robots", robots))
    for out, words in (
        (link, "symbolic link"),
        (tmp_path, "directory"),
        ("/dev/null", "character device"),
        (study, "input files"),
        (tmp_path / "no" / "such" / "r.html", "does not exist"),
    ):
        err = _one_line_error(capsys, main(["report", str(study), *QUICK, "--out", str(out)]))
        assert "--out" in err and words in err, err
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.html", "real.html", "s.toml"]


@pytest.mark.slow
def test_a_study_report_and_a_sweep_report(tmp_path, capsys):
    page = tmp_path / "out" / "r.html"  # a missing folder is created, as for --plots
    assert main(["report", STUDY, *QUICK, "--no-animation", "--out", str(page)]) == 0
    out = capsys.readouterr().out
    assert "flexpin report: wrote" in out and "MB, the analysis" in out
    text = page.read_text(encoding="utf-8")
    assert text.count('class="flexpin-figure"') == 4 and "<iframe" not in text
    assert "trajectory.samples = 8" in text  # the override, beside the resolved tables

    sweep = tmp_path / "sweep.html"
    argv = ["report", STUDY, *QUICK, "--vary", "section.area_m2=3e-4:6e-4:2", "--workers", "1"]
    assert main([*argv, "--out", str(sweep)]) == 0
    assert "a sweep of 2 runs" in capsys.readouterr().out
    text = sweep.read_text(encoding="utf-8")
    assert 'data-name="sweep.png"' in text and "2 runs over section.area_m2, 0 failed" in text
    assert "[trajectory]" in text
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".flexpin-")]
