"""Outputs under hostile paths and faults: special files stay special, inputs are never overwritten,
long names are refused before the work, several outputs change all together or not at all, standard
output as ``-``, a closed pipe, one-line warnings, user names drawn as plain text.

Refusals are checked before the analysis: :func:`flexpin.analysis.pipeline.analyze` is replaced by a
function that fails the test, so an exit 2 proves the check came first.
"""

import errno
import json
import os
import stat
import subprocess
import sys
import warnings

import pytest

import flexpin.cli
import flexpin.io
import flexpin.plots
import flexpin.seed_study
import flexpin.sweep
from flexpin.errors import OutputError
from flexpin.io import OutputSet, atomic_write
from flexpin.plots import PLOT_NAMES, plain_text
from flexpin.seed_study import seed_study
from tests.helpers import EXAMPLES, ROOT

STUDY = EXAMPLES / "seed_circle.toml"
URDF = (EXAMPLES.parent / "robots" / "two_link.urdf").resolve()
FAST = ["--set", "trajectory.samples=16", "--set", "analysis.method=quasistatic"]


def _no_analysis(monkeypatch):
    def analyze(*args, **kwargs):
        raise AssertionError("the analysis ran before the outputs were checked")

    monkeypatch.setattr(flexpin.cli, "analyze", analyze)


def _tree(folder):
    """Every entry below ``folder`` with its bytes (regular files) or its kind."""
    out = {}
    for path in sorted(folder.rglob("*")):
        st = os.lstat(path)
        rel = str(path.relative_to(folder))
        out[rel] = path.read_bytes() if stat.S_ISREG(st.st_mode) else stat.S_IFMT(st.st_mode)
    return out


def _refused(code, err, *words):
    assert code == 2, err
    assert err.startswith("flexpin: error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    for word in words:
        assert word in err, (word, err)


# -- 1. special files, standard output, permissions, inputs, long names ----------------------------


def _special(kind, tmp_path):
    path = tmp_path / kind
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "null device":
        try:
            os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        except PermissionError:
            pytest.skip("creating a device node needs CAP_MKNOD, which this user lacks")
    elif kind == "symlink":
        (tmp_path / "target.json").write_bytes(b"target")
        path.symlink_to(tmp_path / "target.json")
    elif kind == "dangling symlink":
        path.symlink_to(tmp_path / "nowhere.json")
    elif kind == "directory":
        path.mkdir()
    return path


SPECIAL = {
    "fifo": (stat.S_ISFIFO, "a FIFO"),
    "null device": (stat.S_ISCHR, "a character device"),
    "symlink": (stat.S_ISLNK, "a symbolic link"),
    "dangling symlink": (stat.S_ISLNK, "a symbolic link"),
    "directory": (stat.S_ISDIR, "is a directory"),
}


@pytest.mark.parametrize("command", ["run", "modes", "sweep", "animate"])
@pytest.mark.parametrize("kind", list(SPECIAL))
def test_an_output_that_is_not_a_regular_file_is_refused_and_stays(
    kind, command, tmp_path, monkeypatch, capsys
):
    _no_analysis(monkeypatch)
    monkeypatch.setattr(flexpin.cli, "natural_frequencies", flexpin.cli.analyze)
    monkeypatch.setattr(flexpin.cli, "run_sweep", flexpin.cli.analyze)
    path = _special(kind, tmp_path)
    before = _tree(tmp_path)
    flag = "--html" if command == "animate" else "--json"
    argv = [command, str(STUDY), flag, str(path)]
    if command == "sweep":
        argv += ["--vary", "section.area_m2=1e-4:2e-4:2", "--quiet"]
    code = main_code(argv)
    _refused(code, capsys.readouterr().err, flag, kind.split()[-1] if kind != "null device" else "device")
    is_kind, _ = SPECIAL[kind]
    assert is_kind(os.lstat(path).st_mode)
    assert _tree(tmp_path) == before


def main_code(argv):
    return flexpin.cli.main([str(a) for a in argv])


def test_the_message_says_what_the_special_file_is(tmp_path, monkeypatch, capsys):
    _no_analysis(monkeypatch)
    for kind in ("fifo", "symlink"):
        path = _special(kind, tmp_path)
        code = main_code(["run", STUDY, "--json", path])
        _refused(code, capsys.readouterr().err, SPECIAL[kind][1], "not a regular file")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)  # and the system's own is never touched:
    code = main_code(["run", STUDY, "--json", "/dev/null"])
    _refused(code, capsys.readouterr().err, "'/dev/null' is a character device")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_json_to_standard_output_puts_the_summary_on_stderr(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main_code(["run", STUDY, *FAST, "--json", "-"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["schema"] == "flexpin.result/1"
    assert "flexpin run:" in err and "deviation" in err
    assert list(tmp_path.iterdir()) == []  # no file named '-'


def test_only_one_output_may_be_standard_output(monkeypatch, capsys):
    _no_analysis(monkeypatch)
    monkeypatch.setattr(flexpin.cli, "run_sweep", flexpin.cli.analyze)
    argv = ["sweep", STUDY, "--vary", "section.area_m2=1e-4:2e-4:2", "--json", "-", "--csv", "-"]
    _refused(main_code(argv), capsys.readouterr().err, "--csv -", "only one output")
    _refused(main_code(["sweep", STUDY, "--vary", "a=1:2:2", "--plot", "-"]), capsys.readouterr().err)
    _refused(main_code(["run", STUDY, "--plots", "-"]), capsys.readouterr().err, "--plots")


@pytest.mark.parametrize("mode", [0o600, 0o640, 0o604])
def test_a_replaced_file_keeps_its_permission_bits(mode, tmp_path):
    target = tmp_path / "r.json"
    target.write_text("old")
    target.chmod(mode)
    atomic_write(target, "new")
    assert target.read_text() == "new" and stat.S_IMODE(target.stat().st_mode) == mode


def test_a_replaced_file_keeps_its_mode_through_the_cli(tmp_path, capsys):
    target = tmp_path / "r.json"
    target.write_text("old")
    target.chmod(0o640)
    assert main_code(["run", STUDY, *FAST, "--json", target]) == 0
    assert target.read_bytes().startswith(b"{") and stat.S_IMODE(target.stat().st_mode) == 0o640


def _copied_study(tmp_path):
    """The seed circle with its URDF next to it, and a waypoint file."""
    urdf = tmp_path / "arm.urdf"
    urdf.write_bytes(URDF.read_bytes())
    text = STUDY.read_text().replace('"../robots/two_link.urdf"', '"arm.urdf"')
    study = tmp_path / "study.toml"
    study.write_text(text)
    return study, urdf


def test_an_output_equal_to_an_input_is_refused(tmp_path, monkeypatch, capsys):
    _no_analysis(monkeypatch)
    study, urdf = _copied_study(tmp_path)
    (tmp_path / "link.urdf").symlink_to(urdf)
    (tmp_path / "hard.toml").hardlink_to(study)
    before = _tree(tmp_path)
    for flag, path in [
        ("--json", study),
        ("--json", urdf),
        ("--json", tmp_path / "sub" / ".." / "arm.urdf"),
        ("--json", tmp_path / "hard.toml"),
    ]:
        (tmp_path / "sub").mkdir(exist_ok=True)
        code = main_code(["run", study, flag, path])
        _refused(code, capsys.readouterr().err, flag, "input")
        (tmp_path / "sub").rmdir()
    assert _tree(tmp_path) == before


def test_a_trajectory_file_is_an_input_too(tmp_path, monkeypatch):
    points = tmp_path / "points.csv"
    points.write_text("0.35,0.25,0\n")
    outputs = OutputSet([points])
    with pytest.raises(OutputError, match="is one of the command's input files"):
        outputs.file(points, "--csv")


@pytest.mark.parametrize(
    "name, words",
    [
        ("n" * 300 + ".json", ["has 305 bytes", "file system's limit"]),
        ("d/" * 2100 + "r.json", ["more than the system's limit of 4095"]),
        ("nul\0.json", ["NUL"]),
    ],
    ids=["name of 300 bytes", "path of 4206 bytes", "NUL"],
)
def test_names_too_long_for_the_file_system_are_refused_before_the_analysis(
    name, words, tmp_path, monkeypatch, capsys
):
    _no_analysis(monkeypatch)
    code = main_code(["run", STUDY, "--json", str(tmp_path / name)])
    _refused(code, capsys.readouterr().err, "--json", *words)
    assert list(tmp_path.iterdir()) == []


def test_a_legal_name_of_250_bytes_is_written(tmp_path, capsys):
    target = tmp_path / ("n" * 245 + ".json")
    assert main_code(["run", STUDY, *FAST, "--json", target]) == 0
    assert json.loads(target.read_text())["schema"] == "flexpin.result/1"
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]


# -- 2. several outputs: all or nothing -----------------------------------------------------------


def _old_outputs(tmp_path):
    figs = tmp_path / "figs"
    figs.mkdir()
    for name in PLOT_NAMES:
        (figs / name).write_bytes(b"old " + name.encode())
    (tmp_path / "r.json").write_bytes(b'{"old": 1}\n')
    return ["--json", tmp_path / "r.json", "--plots", figs]


def _fail_nth(monkeypatch, module, name, n, exc):
    real = getattr(module, name)
    calls = []

    def wrapper(*args, **kwargs):
        calls.append(1)
        if len(calls) == n:
            raise exc
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, wrapper)
    return calls


@pytest.mark.parametrize("n", [1, 3, 5])
def test_disk_full_while_staging_leaves_every_old_file(n, tmp_path, monkeypatch, capsys):
    outs = _old_outputs(tmp_path)
    before = _tree(tmp_path)
    _fail_nth(monkeypatch, os, "fsync", n, OSError(errno.ENOSPC, "No space left on device"))
    code = main_code(["run", STUDY, *FAST, *outs])
    _refused(code, capsys.readouterr().err, "No space left on device")
    assert _tree(tmp_path) == before


@pytest.mark.parametrize("n", [1, 2, 5])
def test_a_failing_rename_puts_every_old_file_back(n, tmp_path, monkeypatch, capsys):
    outs = _old_outputs(tmp_path)
    before = _tree(tmp_path)
    _fail_nth(monkeypatch, flexpin.io.os, "replace", n, OSError(errno.EIO, "Input/output error"))
    code = main_code(["run", STUDY, *FAST, *outs])
    _refused(code, capsys.readouterr().err, "Input/output error")
    assert _tree(tmp_path) == before


def test_a_plotting_error_leaves_every_old_file(tmp_path, monkeypatch, capsys):
    outs = _old_outputs(tmp_path)
    before = _tree(tmp_path)
    _fail_nth(monkeypatch, flexpin.plots, "link_diagram_plot", 1, ValueError("a bug in a figure"))
    code = main_code(["run", STUDY, *FAST, *outs])
    assert code == 1 and "internal error" in capsys.readouterr().err
    assert _tree(tmp_path) == before


def test_an_old_plot_name_that_is_a_folder_is_refused_before_the_analysis(tmp_path, monkeypatch, capsys):
    _no_analysis(monkeypatch)
    outs = _old_outputs(tmp_path)
    (tmp_path / "figs" / "links.png").unlink()
    (tmp_path / "figs" / "links.png").mkdir()
    before = _tree(tmp_path)
    _refused(main_code(["run", STUDY, *outs]), capsys.readouterr().err, "--plots", "links.png", "directory")
    assert _tree(tmp_path) == before


def test_a_plots_folder_created_for_a_failed_run_is_removed(tmp_path, monkeypatch, capsys):
    _fail_nth(monkeypatch, os, "fsync", 2, OSError(errno.ENOSPC, "No space left on device"))
    code = main_code(["run", STUDY, *FAST, "--plots", tmp_path / "new"])
    _refused(code, capsys.readouterr().err, "No space left")
    assert list(tmp_path.iterdir()) == []


def test_sweep_outputs_are_all_or_nothing(tmp_path, monkeypatch, capsys):
    old = {tmp_path / "s.json": b"old json", tmp_path / "s.csv": b"old csv", tmp_path / "s.png": b"old png"}
    for path, data in old.items():
        path.write_bytes(data)
    _fail_nth(monkeypatch, os, "fsync", 3, OSError(errno.ENOSPC, "No space left on device"))
    argv = ["sweep", STUDY, *FAST, "--vary", "section.area_m2=4e-4:5e-4:2", "--workers", "1", "--quiet"]
    argv += ["--json", tmp_path / "s.json", "--csv", tmp_path / "s.csv", "--plot", tmp_path / "s.png"]
    _refused(main_code(argv), capsys.readouterr().err, "No space left")
    assert {p: p.read_bytes() for p in old} == old and len(list(tmp_path.iterdir())) == 3


def test_seed_study_outputs_are_all_or_nothing(tmp_path, monkeypatch):
    out = tmp_path / "seed"
    out.mkdir()
    (out / "seed_figure3.png").write_bytes(b"old figure")
    before = _tree(tmp_path)
    sweeps = (("area", "section.area_m2", (4e-4, 5e-4), "A [mm^2]", 1e6),)
    real = flexpin.seed_study.load_study
    small = {"trajectory.samples": 16}
    monkeypatch.setattr(
        flexpin.seed_study, "load_study", lambda path, over=None: real(path, {**(over or {}), **small})
    )
    monkeypatch.setattr(flexpin.seed_study, "run_sweep", lambda *a, **k: _fake_sweep())
    _fail_nth(monkeypatch, os, "fsync", 4, OSError(errno.ENOSPC, "No space left on device"))
    with pytest.raises(OutputError, match="No space left"):
        seed_study(out, sweeps=sweeps)
    assert _tree(tmp_path) == before


def _fake_sweep():
    return {"varied": ["section.area_m2"], "runs": [{"section.area_m2": 4e-4, "status": "ok", **_metrics()}]}


def _metrics():
    return {m: 1e-3 for m in flexpin.sweep.SCALAR_METRICS}


def test_seed_study_refuses_a_folder_in_place_of_a_file_before_any_analysis(tmp_path, monkeypatch, capsys):
    def analyze(*args, **kwargs):
        raise AssertionError("the analysis ran before the outputs were checked")

    monkeypatch.setattr(flexpin.seed_study, "analyze", analyze)
    (tmp_path / "seed").mkdir()
    (tmp_path / "seed" / "seed_figure4.png").mkdir()
    code = main_code(["seed-study", "--out", tmp_path / "seed", "--quiet"])
    _refused(code, capsys.readouterr().err, "--out", "seed_figure4.png")


# -- 9. quiet: closed pipes, warnings in one line, plain-text labels -------------------------------


@pytest.mark.parametrize("command", [["run", str(STUDY), *FAST], ["modes", str(STUDY), *FAST]])
def test_a_closed_pipe_exits_141_quietly(command):
    """Standard output is a pipe whose reader has already gone (as after ``| head -1``)."""
    read, write = os.pipe()
    os.close(read)  # every write now fails with EPIPE: no race with a reader
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "flexpin", *command],
            stdout=write,
            stderr=subprocess.PIPE,
            env=env,
            text=True,
            timeout=300,
        )
    finally:
        os.close(write)
    assert proc.returncode == 141, proc.stderr
    assert proc.stderr == "", proc.stderr


def test_a_python_warning_is_one_line(monkeypatch, capsys):
    def modes(study):
        warnings.warn("the mesh 'arm.stl' was not found\nsecond line", UserWarning, stacklevel=1)
        return {"arm_frequencies_hz": [1.0], "links": {}}

    monkeypatch.setattr(flexpin.cli, "natural_frequencies", modes)
    assert main_code(["modes", STUDY]) == 0
    err = capsys.readouterr().err
    assert err == "flexpin: warning: the mesh 'arm.stl' was not found second line\n", err


def test_labels_from_user_data_are_plain_text():
    from matplotlib.figure import Figure

    for name in ["$\\sqrt{$", "$\\alpha$", "a$b", "_hidden"]:
        fig = Figure()
        ax = fig.add_subplot()
        ax.plot([0, 1], [0, 1], label=plain_text(name))
        ax.set_title(plain_text(name))
        ax.legend()
        fig.canvas.draw()  # mathtext would raise ValueError on '$\\sqrt{$'
        assert ax.get_title().replace("\\$", "$").strip() == name


def test_plots_with_mathtext_characters_in_joint_names(tmp_path, capsys):
    urdf = URDF.read_text().replace('name="j2"', 'name="$\\sqrt{$"').replace('name="j3"', 'name="$\\alpha$"')
    (tmp_path / "arm.urdf").write_text(urdf)
    study = tmp_path / "study.toml"
    study.write_text(STUDY.read_text().replace('"../robots/two_link.urdf"', '"arm.urdf"'))
    code = main_code(["run", study, *FAST, "--plots", tmp_path / "figs"])
    assert code == 0, capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == sorted(PLOT_NAMES)
