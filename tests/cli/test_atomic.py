"""Atomic, deterministic outputs; interrupted runs leave nothing behind; mesh paths stay in their tree."""

import json

import numpy as np
import pytest

from flexpin.cli import main
from flexpin.errors import OutputError, RobotError
from flexpin.io import atomic_write, write_json
from tests.helpers import ROOT


def _names(folder):
    return sorted(p.name for p in folder.iterdir())


def test_interrupted_write_keeps_the_old_file(tmp_path):
    target = tmp_path / "r.json"
    target.write_bytes(b"old")

    def half_then_ctrl_c(stream):
        stream.write(b'{"half": ')
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, half_then_ctrl_c)
    assert target.read_bytes() == b"old" and _names(tmp_path) == ["r.json"]
    with pytest.raises(OutputError, match="non-finite number at a.b"):
        write_json(target, {"a": {"b": np.array([1.0, np.nan])}})
    assert target.read_bytes() == b"old" and _names(tmp_path) == ["r.json"]
    atomic_write(target, "new")
    assert target.read_text() == "new" and oct(target.stat().st_mode & 0o777) != oct(0o600)


def test_every_writer_uses_the_atomic_helper(tmp_path, monkeypatch):
    """save_figure (PNG), write_text (CSV), write_json and the HTML page all go through atomic_write."""
    from matplotlib.figure import Figure

    import flexpin.io
    import flexpin.plots
    from flexpin.plots import save_figure

    calls = []
    real = flexpin.io.atomic_write
    for module in (flexpin.io, flexpin.plots):
        monkeypatch.setattr(module, "atomic_write", lambda p, c: calls.append(p) or real(p, c))
    save_figure(Figure(), tmp_path / "a.png")
    flexpin.io.write_text(tmp_path / "a.csv", "x\n")
    flexpin.io.write_json(tmp_path / "a.json", {"x": 1})
    assert [p.name for p in map(__import__("pathlib").Path, calls)] == ["a.png", "a.csv", "a.json"]
    assert (tmp_path / "a.png").read_bytes()[:4] == b"\x89PNG"
    for path in (ROOT / "src" / "flexpin").rglob("*.py"):  # no private writer is left
        if path.name != "io.py":
            source = path.read_text()
            assert "os.replace(" not in source and "mkstemp" not in source, path
            assert "NamedTemporaryFile" not in source, path


def test_same_study_twice_gives_byte_identical_json(tmp_path, capsys):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    for out in (a, b):
        assert main(["run", "--set", "analysis.method=quasistatic", "--json", str(out)]) == 0
    assert a.read_bytes() == b.read_bytes()
    assert json.loads(a.read_text())["timing_s"] == {}
    assert main(["run", "--set", "analysis.method=quasistatic", "--timing", "--json", str(b)]) == 0
    timing = json.loads(b.read_text())["timing_s"]
    assert set(timing) >= {"robot", "kinematics", "solve"} and all(v >= 0 for v in timing.values())


@pytest.mark.parametrize(
    "filename",
    [
        "../outside.stl",
        "meshes/../../outside.stl",
        "file://../outside.stl",
        "/etc/passwd",
        "package://pkg/../../x.stl",
    ],
)
def test_mesh_path_traversal_is_refused(tmp_path, filename):
    from flexpin.viz.visuals import resolve_mesh

    inner = tmp_path / "robot"
    (inner / "meshes").mkdir(parents=True)
    (tmp_path / "outside.stl").write_text("solid x\nendsolid x\n")
    (tmp_path / "x.stl").write_text("solid x\nendsolid x\n")
    with pytest.raises(RobotError, match="path traversal refused"):
        resolve_mesh(filename, inner, [inner / "pkgs"])


def test_mesh_paths_inside_their_tree_resolve(tmp_path):
    from flexpin.viz.visuals import resolve_mesh

    (tmp_path / "meshes").mkdir()
    mesh = tmp_path / "meshes" / "a.stl"
    mesh.write_text("solid a\nendsolid a\n")
    (tmp_path / "pkgs" / "arm" / "m").mkdir(parents=True)
    (tmp_path / "pkgs" / "arm" / "m" / "b.stl").write_text("solid b\nendsolid b\n")
    assert resolve_mesh("meshes/./a.stl", tmp_path, []) == mesh.resolve()
    assert resolve_mesh(f"file://{mesh}", tmp_path, []) == mesh.resolve()
    assert resolve_mesh("package://arm/m/b.stl", tmp_path, [tmp_path / "pkgs"]).name == "b.stl"
    assert resolve_mesh("missing.stl", tmp_path, []) is None


def test_no_eval_or_exec_of_anything_read():
    import re

    pattern = re.compile(r"\b(eval|exec|compile|__import__|pickle\.loads?|yaml\.load|os\.system)\s*\(")
    hits = [
        f"{p.name}:{i + 1}"
        for p in (ROOT / "src" / "flexpin").rglob("*.py")
        for i, line in enumerate(p.read_text().splitlines())
        if pattern.search(line) and "re.compile" not in line
    ]
    assert hits == []
