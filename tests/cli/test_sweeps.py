"""Sweeps survive their points and their user: a failing point, a misspelt key, integer keys, a grid too
large, all points failing, a bad scheduler, files edited mid-sweep, Ctrl-C to the process group and a
killed parent.

The process tests wait on conditions (a file each worker writes when its point starts, the worker
processes' exit), never on a fixed sleep; the 2 s bounds are the promise being tested.
"""

import hashlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import psutil
import pytest

import flexpin.sweep
from flexpin.cli import main
from flexpin.errors import UsageError
from flexpin.sweep import MAX_POINTS, Vary, parse_vary, run_sweep
from tests.helpers import EXAMPLES, ROOT

STUDY = EXAMPLES / "seed_circle.toml"
URDF = (EXAMPLES.parent / "robots" / "two_link.urdf").resolve()
FAST = ["--set", "trajectory.samples=16", "--set", "analysis.method=quasistatic"]
SWEEP = ["sweep", str(STUDY), *FAST, "--quiet", "--workers", "1"]


def _no_point(monkeypatch):
    def analyze(*args, **kwargs):
        raise AssertionError("a point ran before the sweep was checked")

    monkeypatch.setattr(flexpin.sweep, "analyze", analyze)


def _refused(code, err, *words):
    assert code == 2, err
    assert err.startswith("flexpin: error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    for word in words:
        assert word in err, (word, err)


def test_an_internal_error_in_one_point_is_recorded_and_the_others_run(tmp_path, monkeypatch, capsys):
    real = flexpin.sweep.analyze

    def analyze(study, cache=None):
        if study.raw["section"]["area_m2"] == 5e-4:
            raise RuntimeError("a bug at this point")
        return real(study, cache=cache)

    monkeypatch.setattr(flexpin.sweep, "analyze", analyze)
    out = tmp_path / "s.json"
    assert main([*SWEEP, "--vary", "section.area_m2=4e-4:6e-4:3", "--json", str(out)]) == 0
    runs = json.loads(out.read_text())["runs"]
    assert [r["status"] for r in runs] == ["ok", "internal error: RuntimeError: a bug at this point", "ok"]
    assert "1 failed" in capsys.readouterr().out


@pytest.mark.parametrize(
    "vary, words",
    [
        ("section.aera_m2=1e-4:2e-4:2", ["--vary section.aera_m2", "did you mean 'area_m2'"]),
        (
            "trajectory.radios_m=0.1:0.2:2",
            ["--vary trajectory.radios_m", "did you mean 'trajectory.radius_m'"],
        ),
    ],
)
def test_a_misspelt_key_fails_at_once(vary, words, tmp_path, monkeypatch, capsys):
    _no_point(monkeypatch)
    code = main([*SWEEP, "--vary", vary, "--json", str(tmp_path / "s.json")])
    _refused(code, capsys.readouterr().err, *words)
    assert "(from --set" not in capsys.readouterr().err and list(tmp_path.iterdir()) == []


def test_integer_keys_keep_integer_steps(tmp_path, capsys):
    out = tmp_path / "s.json"
    argv = ["sweep", str(STUDY), "--set", "analysis.method=quasistatic", "--quiet", "--workers", "1"]
    assert main([*argv, "--vary", "trajectory.samples=16:24:3", "--json", str(out)]) == 0
    runs = json.loads(out.read_text())["runs"]
    assert [r["trajectory.samples"] for r in runs] == [16, 20, 24] and all(r["status"] == "ok" for r in runs)
    assert '"trajectory.samples": 20,' in out.read_text()


def test_a_non_whole_step_of_an_integer_key_is_refused(monkeypatch, capsys):
    _no_point(monkeypatch)
    code = main([*SWEEP, "--vary", "trajectory.samples=16:24:4"])
    _refused(code, capsys.readouterr().err, "--vary trajectory.samples", "integers", "COUNT 2, 3, 5, 9")


def test_all_points_failing_exits_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "s.json"
    out.write_bytes(b"old")
    code = main([*SWEEP, "--vary", "section.area_m2=-2:-1:2", "--json", str(out)])
    _refused(code, capsys.readouterr().err, "every one of the 2 points failed", "must be positive")
    assert out.read_bytes() == b"old" and len(list(tmp_path.iterdir())) == 1


@pytest.mark.parametrize(
    "varies, words",
    [
        (["section.area_m2=1e-4:2e-4:1000000", "material.density_kg_m3=7000:8000:10"], ["10000000 points"]),
        (["section.area_m2=1e-4:2e-4:1000000000"], ["COUNT 1000000000 is more than the 1000000"]),
        (["section.area_m2=1e-4:2e-4:" + "9" * 400], ["is more than the 1000000"]),
        (["trajectory.samples=4:" + "9" * 400 + ":3"], ["not a finite number"]),
    ],
    ids=["product", "count 1e9", "count of 400 digits", "stop of 400 digits"],
)
def test_a_grid_too_large_is_refused_before_it_is_built(varies, words, monkeypatch, capsys):
    _no_point(monkeypatch)
    monkeypatch.setattr(flexpin.sweep, "grid", lambda v: pytest.fail("the grid was built"))
    args = [x for v in varies for x in ("--vary", v)]
    _refused(main([*SWEEP, *args]), capsys.readouterr().err, *words)
    assert MAX_POINTS == 1_000_000


@pytest.mark.parametrize("address", ["", "localhost", "tcp://", "tcp://localhost:abc", "tcp://h:99999"])
def test_a_malformed_scheduler_address_is_a_usage_error(address, monkeypatch, capsys):
    _no_point(monkeypatch)
    code = main([*SWEEP[:-2], "--vary", "section.area_m2=1e-4:2e-4:2", "--scheduler", address])
    _refused(code, capsys.readouterr().err, "--scheduler", "HOST:PORT")


def test_workers_below_one_are_refused(monkeypatch, capsys):
    _no_point(monkeypatch)
    _refused(
        main([*SWEEP[:-2], "--workers", "0", "--vary", "section.area_m2=1e-4:2e-4:2"]),
        capsys.readouterr().err,
        "--workers",
    )
    with pytest.raises(UsageError, match="--workers"):
        run_sweep(STUDY, [Vary("section.area_m2", (1e-4,))], workers=True)


def test_editing_the_study_and_its_urdf_mid_sweep_changes_nothing(tmp_path, monkeypatch):
    urdf = tmp_path / "arm.urdf"
    urdf.write_bytes(URDF.read_bytes())
    study = tmp_path / "study.toml"
    study.write_text(STUDY.read_text().replace('"../robots/two_link.urdf"', '"arm.urdf"'))
    original = {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in (study, urdf)}
    reference = run_sweep(study, [parse_vary("section.area_m2=4e-4:6e-4:3")], {"trajectory.samples": 16})
    real, calls = flexpin.sweep.run_point, []

    def run_point(*args, **kwargs):
        row = real(*args, **kwargs)
        calls.append(1)
        if len(calls) == 1:  # after the first point, the user edits both files
            study.write_text(study.read_text().replace("area_m2 = 5e-4", "area_m2 = 9e-4"))
            urdf.write_text("<robot name='broken'>")
        return row

    monkeypatch.setattr(flexpin.sweep, "run_point", run_point)
    sweep = run_sweep(
        tmp_path / "study.toml", [parse_vary("section.area_m2=4e-4:6e-4:3")], {"trajectory.samples": 16}
    )
    assert len(calls) == 3
    assert sweep["runs"] == reference["runs"]
    assert set(original.values()) <= set(sweep["inputs"].values())
    assert sweep["study_digest"] == reference["study_digest"] and sweep["overrides"] == {
        "trajectory.samples": 16
    }


def test_the_sweep_file_records_its_inputs(tmp_path, capsys):
    out = tmp_path / "s.json"
    assert main([*SWEEP, "--vary", "section.area_m2=4e-4:5e-4:2", "--json", str(out)]) == 0
    sweep = json.loads(out.read_text())
    hashes = set(sweep["inputs"].values())
    assert hashlib.sha256(STUDY.read_bytes()).hexdigest() in hashes
    assert hashlib.sha256(URDF.read_bytes()).hexdigest() in hashes
    assert len(sweep["study_digest"]) >= 32
    assert sweep["overrides"] == {"trajectory.samples": 16, "analysis.method": "quasistatic"}


#: ``python -m flexpin sweep ...`` whose points write ``FOLDER/<pid>`` when they start, then hang.
HANGING = textwrap.dedent(
    """
    import os, runpy, sys, threading

    import flexpin.sweep

    FOLDER = sys.argv[1]

    def analyze(study, cache=None):
        with open(os.path.join(FOLDER, str(os.getpid())), "w"):
            pass
        threading.Event().wait()  # a point that never ends

    flexpin.sweep.analyze = analyze
    sys.argv = ["flexpin", *sys.argv[2:]]
    runpy.run_module("flexpin", run_name="__main__", alter_sys=True)
    """
)


def _hanging_sweep(tmp_path):
    started = tmp_path / "started"
    started.mkdir()
    argv = ["sweep", str(STUDY), *FAST, "--quiet", "--workers", "2", "--vary", "section.area_m2=4e-4:7e-4:4"]
    proc = subprocess.Popen(
        [sys.executable, "-c", HANGING, str(started), *argv, "--json", str(tmp_path / "s.json")],
        env={**os.environ, "PYTHONPATH": str(ROOT / "src")},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a shell gives a job
    )
    deadline = time.monotonic() + 180
    while len(list(started.iterdir())) < 2:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the workers did not start their points"
        time.sleep(0.05)
    return proc, [int(p.name) for p in started.iterdir()]


def _alive(pid):
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def _gone_within(pids, seconds):
    deadline = time.monotonic() + seconds
    while any(_alive(p) for p in pids):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


@pytest.mark.parametrize(
    "sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"]
)
def test_a_signal_to_the_group_stops_a_parallel_sweep_within_2_s(sig, code, tmp_path):
    proc, workers = _hanging_sweep(tmp_path)
    try:
        t0 = time.monotonic()
        os.killpg(proc.pid, sig)
        _, err = proc.communicate(timeout=60)
        elapsed = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == code, err
    assert elapsed < 2.0, elapsed
    assert "nothing was written" in err and "Traceback" not in err, err
    assert _gone_within(workers, 2.0)
    assert not (tmp_path / "s.json").exists()


def test_killing_the_parent_leaves_no_worker_after_2_s(tmp_path):
    proc, workers = _hanging_sweep(tmp_path)
    try:
        proc.kill()
        proc.communicate(timeout=60)
        assert _gone_within(workers, 2.0), [p for p in workers if _alive(p)]
    finally:
        for pid in workers:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
