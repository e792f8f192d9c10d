"""SIGINT and SIGTERM in every phase of a run end it with 130 or 143 and write nothing new.

The signal is driven into each phase on purpose, not by timing: a function of the phase is wrapped so
that it sends the signal to this process (``signal.raise_signal``, delivered before the call returns)
and then does its work. The ``swallowed`` variant catches ``BaseException`` around the signal, as a
hostile library does (trimesh wraps its imports so): the run then goes on, and must still end with
130/143 and leave every old file byte-identical. One subprocess test signals the command while it
imports its modules.
"""

import contextlib
import os
import signal
import subprocess
import sys
import textwrap

import pytest

import flexpin.analysis.pipeline
import flexpin.cli
from flexpin.cli import main
from tests.helpers import EXAMPLES, ROOT

STUDY = str(EXAMPLES / "seed_circle.toml")
FAST = ["--set", "trajectory.samples=16", "--set", "analysis.method=quasistatic"]

#: phase -> (module, function name) whose call the signal lands in.
PHASES = {
    "study load": (flexpin.cli, "load_study"),
    "urdf load": (flexpin.analysis.pipeline, "build_arm"),
    "ik": (flexpin.analysis.pipeline, "solve_ik"),
    "fe": (flexpin.analysis.pipeline, "elastic_response"),
    "render": (flexpin.cli, "stage_figure"),
    "commit": (os, "replace"),
}
SIGNALS = [(signal.SIGINT, 130), (signal.SIGTERM, 143)]


def _old_files(tmp_path):
    """An old result file and an old figure folder, with their bytes."""
    (tmp_path / "figs").mkdir()
    old = {tmp_path / "r.json": b'{"old": true}\n', tmp_path / "figs" / "path.png": b"old png"}
    for path, data in old.items():
        path.write_bytes(data)
    return old


def _tree(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def _signalling(real, sig, swallowed, calls, on_call=1):
    def wrapper(*args, **kwargs):
        calls.append(1)
        if len(calls) == on_call:
            if swallowed:
                with contextlib.suppress(BaseException):  # a hostile library swallows everything
                    signal.raise_signal(sig)
            else:
                signal.raise_signal(sig)
        return real(*args, **kwargs)

    return wrapper


def _run_with_signal_in(phase, sig, swallowed, tmp_path, monkeypatch, tiny=False):
    module, name = PHASES[phase]
    calls: list[int] = []
    on_call = 2 if phase in ("render", "commit") else 1  # the second figure, the second rename
    monkeypatch.setattr(module, name, _signalling(getattr(module, name), sig, swallowed, calls, on_call))
    argv = ["run", STUDY, *FAST, "--json", str(tmp_path / "r.json")]
    if phase in ("render", "commit"):  # several outputs: the signal lands after the first is done
        argv += ["--plots", str(tmp_path / "figs")]
    if tiny:
        monkeypatch.setattr(flexpin.cli, "result_figures", _tiny_figures)
    code = main(argv)
    monkeypatch.undo()
    assert len(calls) >= on_call, f"the phase {phase} was not reached"
    return code


def _check_run(phase, sig, code, swallowed, tmp_path, monkeypatch, capsys, tiny=False):
    old = _old_files(tmp_path)
    before = _tree(tmp_path)
    got = _run_with_signal_in(phase, sig, swallowed, tmp_path, monkeypatch, tiny)
    err = capsys.readouterr().err
    assert got == code, (phase, err)
    assert "nothing was written" in err and "Traceback" not in err, err
    for path, data in old.items():
        assert path.read_bytes() == data, (phase, path)
    assert _tree(tmp_path) == before, phase  # no new file, no temporary file left


@pytest.mark.parametrize("swallowed", [False, True], ids=["raised", "swallowed"])
@pytest.mark.parametrize("sig, code", SIGNALS, ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("phase", list(PHASES))
def test_signal_in_each_phase_ends_the_run_and_writes_nothing(
    phase, sig, code, swallowed, tmp_path, monkeypatch, capsys
):
    _check_run(phase, sig, code, swallowed, tmp_path, monkeypatch, capsys)


def _tiny_figures(result):
    from matplotlib.figure import Figure

    return {name: Figure(figsize=(0.5, 0.5)) for name in flexpin.cli.PLOT_NAMES}


@pytest.mark.slow
@pytest.mark.parametrize("phase", list(PHASES))
def test_signal_in_each_phase_twenty_times(phase, tmp_path, monkeypatch, capsys):
    """The same, 20 times per phase, signal and variant (small figures, to keep it quick)."""
    for k in range(20):
        for sig, code in SIGNALS:
            for swallowed in (False, True):
                folder = tmp_path / f"{k}-{sig}-{swallowed}"
                folder.mkdir()
                _check_run(phase, sig, code, swallowed, folder, monkeypatch, capsys, tiny=True)


def test_a_signal_after_the_commit_leaves_the_complete_files_and_exit_0(tmp_path, monkeypatch, capsys):
    out = tmp_path / "r.json"
    said = []
    real = flexpin.cli._Console.__call__

    def say(self, text=""):
        said.append(text)
        if text.startswith("  wrote"):
            signal.raise_signal(signal.SIGTERM)
        real(self, text)

    monkeypatch.setattr(flexpin.cli._Console, "__call__", say)
    assert main(["run", STUDY, *FAST, "--json", str(out)]) == 0
    assert out.read_bytes().startswith(b"{") and any(t.startswith("  wrote") for t in said)


def test_the_live_server_stopped_by_ctrl_c_exits_130(monkeypatch, capsys):
    def serve(*args, **kwargs):
        signal.raise_signal(signal.SIGINT)

    monkeypatch.setattr(flexpin.cli, "serve", serve)
    assert main(["animate", *FAST]) == 130
    assert "interrupted (SIGINT)" in capsys.readouterr().err


#: Runs ``python -m flexpin`` with an import hook that signals the process when MODULE is first
#: imported (optionally swallowing the exception, as trimesh does around its imports).
EARLY = textwrap.dedent(
    """
    import importlib.abc, runpy, signal, sys

    MODULE, SIG, SWALLOW = sys.argv[1], int(sys.argv[2]), sys.argv[3] == "1"

    class Hook(importlib.abc.MetaPathFinder):
        fired = False

        def find_spec(self, name, path=None, target=None):
            if name == MODULE and not Hook.fired:
                Hook.fired = True
                try:
                    signal.raise_signal(SIG)
                except BaseException:
                    if not SWALLOW:
                        raise
            return None

    sys.meta_path.insert(0, Hook())
    sys.argv = ["flexpin", *sys.argv[4:]]
    runpy.run_module("flexpin", run_name="__main__", alter_sys=True)
    """
)


@pytest.mark.parametrize(
    "module, swallow",
    [("numpy", False), ("matplotlib", False), ("yourdfpy", True), ("trimesh", True)],
)
@pytest.mark.parametrize("sig, code", SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_a_signal_while_the_command_imports_its_modules(module, swallow, sig, code, tmp_path):
    """numpy loads with the CLI, before the handlers of a plain ``import flexpin.cli`` would exist;
    yourdfpy and trimesh load inside the first analysis (and the hook swallows the exception)."""
    out = tmp_path / "r.json"
    out.write_bytes(b"keep")
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    argv = ["run", STUDY, *FAST, "--json", str(out)]
    if module == "matplotlib":
        argv += ["--plots", str(tmp_path / "figs")]
    proc = subprocess.run(
        [sys.executable, "-c", EARLY, module, str(int(sig)), "1" if swallow else "0", *argv],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == code, proc.stderr
    assert "Traceback" not in proc.stderr and "nothing was written" in proc.stderr, proc.stderr
    assert out.read_bytes() == b"keep" and sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]
