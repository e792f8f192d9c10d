"""``flexpin animate`` under hostile input: exit 2 with one line naming the flag, nothing written.

The flag checks run before the study is read: a study that does not exist shows it (the flag's error
comes first, not the missing file's).
"""

from __future__ import annotations

import re
import warnings

import pytest

from flexpin.cli import main
from tests.helpers import EXAMPLES
from tests.viz.helpers import commands_in_page, hostile_package, references_in_commands

QUICK = ["--set", "trajectory.samples=16"]


@pytest.mark.parametrize(
    ("flags", "flag"),
    [
        (["--scale", "1e100"], "--scale"),  # float32 vertices overflowed to inf
        (["--scale", "1e150"], "--scale"),
        (["--scale", "1e200"], "--scale"),  # an internal LinAlgError
        (["--scale", "1e308"], "--scale"),
        (["--scale", "inf"], "--scale"),
        (["--scale", "nan"], "--scale"),
        (["--scale", "-1"], "--scale"),
        (["--speed", "1e160"], "--speed"),
        (["--speed", "0"], "--speed"),
        (["--speed", "1e-300"], "--speed"),
        (["--port", "99999"], "--port"),  # refused only after the whole analysis before
        (["--port", "0"], "--port"),
        (["--port", "-5"], "--port"),
    ],
)
def test_bad_playback_flags_are_refused_before_the_study_is_read(tmp_path, capsys, flags, flag):
    page = tmp_path / "a.html"
    code = main(["animate", str(tmp_path / "no_such_study.toml"), *flags, "--html", str(page)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert flag in err and "no_such_study" not in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert not list(tmp_path.iterdir())


def test_the_largest_scale_and_speed_are_drawn(tmp_path, capsys):
    page = tmp_path / "a.html"
    study = str(EXAMPLES / "seed_circle.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no float32 overflow on the way
        assert main(["animate", study, *QUICK, "--scale", "1e9", "--speed", "1e6", "--html", str(page)]) == 0
    assert page.stat().st_size > 0


def test_a_mesh_with_external_textures_is_embedded_without_them(tmp_path, capsys):
    urdf, packages = hostile_package(tmp_path)
    study = (EXAMPLES / "seed_circle.toml").read_text()
    where = f'urdf = "{urdf.as_posix()}"\npackage_dirs = ["{packages.as_posix()}"]'
    study = re.sub(r'urdf\s*=\s*"[^"]*"', where, study, count=1)
    path = tmp_path / "s.toml"
    path.write_text(study)
    page = tmp_path / "a.html"
    argv = ["animate", str(path), *QUICK, "--html", str(page)]
    assert main(argv) == 0
    err = capsys.readouterr().err
    warned = [line for line in err.splitlines() if line.startswith("flexpin: warning: ")]
    assert len(warned) == 1 and "2 external reference(s) were removed" in warned[0], err
    decoded = commands_in_page(page.read_text(encoding="utf-8"))
    assert references_in_commands(decoded) == []
    dae = [g["data"] for c in decoded for g in c.get("object", {}).get("geometries", []) if "format" in g]
    assert dae and "data:image/png;base64," in dae[0]
