"""Command line: ``flexpin run | sweep | modes | animate | seed-study`` (see docs/cli.md).

Exit codes: 0 success; 2 user error (one line ``flexpin: error: ...`` on stderr, nothing written);
1 internal error (a traceback only with ``--debug``); 130 interrupted (SIGINT), 143 terminated
(SIGTERM): both unwind through the writers' cleanup, so no partial or temporary file is left.
Subcommands live in ``COMMANDS``; the error catalogue is docs/errors.md.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import traceback
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from flexpin.analysis.pipeline import analyze, natural_frequencies
from flexpin.base.heap import retain_freed_memory
from flexpin.errors import FlexpinError, OutputError
from flexpin.io import check_output_path, write_json, write_text
from flexpin.plots import save_figure, sweep_plot, write_plots
from flexpin.seed_study import seed_study
from flexpin.study.parse import load_study, parse_assignment
from flexpin.sweep import SCALAR_METRICS, make_executor, parse_vary, run_sweep, sweep_csv
from flexpin.viz.animation import serve, write_html
from flexpin.viz.data import animation_data, check_playback

__all__ = ["main", "build_parser", "COMMANDS"]


def _overrides(items: Sequence[str]) -> dict[str, Any]:

    return dict(parse_assignment(item) for item in items)


def _print_summary(study: Any, result: Any) -> None:
    print(
        f"flexpin run: {study.path}  ({result.time_s.size} samples, period {result.path.period_s:g} s, "
        f"method {study.analysis.method})"
    )
    if result.max_abs_deviation_m is not None:
        print(
            f"  deviation: max {result.max_abs_deviation_m * 1e3:.4g} mm, "
            f"rms {result.rms_deviation_m * 1e3:.4g} mm"
        )
        freqs = ", ".join(f"{f:.4g}" for f in result.arm_frequencies_hz[:3])
        print(f"  arm frequencies: {freqs} Hz")
        for name, link in (result.links or {}).items():
            print(
                f"  link {name:>8}: alone {link['first_frequency_hz']:8.4g} Hz, max stress "
                f"{link['max_stress_pa'] / 1e6:8.4g} MPa, max tip deflection "
                f"{link['max_tip_deflection_m'] * 1e3:.4g} mm"
            )
    rigid = getattr(result.arm, "rigid_links", ())
    if rigid:
        print(f"  rigid links (not analysed as beams): {', '.join(rigid)}")
    for i, name in enumerate(result.joint_names):
        w = result.joint_wrench[name]
        print(
            f"  joint {name:>8}: peak |tau| = {np.abs(result.tau_nm[:, i]).max():10.4g} N m   "
            f"peak joint force = {np.linalg.norm(w[:, :3], axis=1).max():10.4g} N"
        )
    print(f"  equilibrium residual: {result.equilibrium_residual:.3g}")
    for text in result.warnings:
        print(f"  warning: {text}")
    print("  timing_s: " + ", ".join(f"{k} {v:.3f}" for k, v in result.timing_s.items()))


def _output_dir(path: str) -> Path:

    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"output directory {path!r} is a file")
    if not folder.parent.is_dir():
        raise OutputError(f"output directory {str(folder.parent)!r} does not exist")
    if not os.access(folder if folder.exists() else folder.parent, os.W_OK):
        raise OutputError(f"output directory {path!r} is not writable")
    return folder


def cmd_run(args: argparse.Namespace) -> int:
    """Run one study and print its summary; ``--json`` writes the result file, ``--plots`` figures."""
    study = load_study(args.study, _overrides(args.set))
    if args.json:
        check_output_path(args.json)
    plots = _output_dir(args.plots) if args.plots else None
    result = analyze(study)
    if args.json:
        data = result.to_json_dict()
        if not args.timing:
            data["timing_s"] = {}  # measured seconds vary run to run: the file stays reproducible
        write_json(args.json, data)
    if plots is not None:
        plots.mkdir(exist_ok=True)
        written = write_plots(result, plots)
    _print_summary(study, result)
    if args.json:
        print(f"  wrote {args.json}")
    if plots is not None:
        print(f"  wrote {len(written)} figures to {plots}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run a study over a grid of values; write the sweep file, a CSV and a plot."""
    varies = [parse_vary(v) for v in args.vary]
    for out in (args.json, args.csv, args.plot):
        if out:
            check_output_path(out)
    progress = None
    if not args.quiet:
        from tqdm import tqdm

        def progress(it: Any, n: int) -> Any:
            return tqdm(it, total=n, desc="sweep", unit="run", file=sys.stderr)

    executor, closer = make_executor(args.workers, args.scheduler)
    try:
        sweep = run_sweep(
            args.study,
            varies,
            _overrides(args.set),
            workers=args.workers or 1,
            executor=executor,
            progress=progress,
        )
    finally:
        if closer is not None:
            (closer.shutdown if hasattr(closer, "shutdown") else closer.close)()
    if args.json:
        write_json(args.json, sweep)
    if args.csv:
        write_text(args.csv, sweep_csv(sweep))
    if args.plot:
        key = varies[0].key
        ok = [r for r in sweep["runs"] if r["status"] == "ok"]
        metrics = {m: np.array([r[m] for r in ok]) for m in SCALAR_METRICS}
        save_figure(sweep_plot(np.array([r[key] for r in ok]), metrics, key), args.plot)
    failed = [r for r in sweep["runs"] if r["status"] != "ok"]
    print(f"flexpin sweep: {len(sweep['runs'])} runs over {', '.join(sweep['varied'])}, {len(failed)} failed")
    for row in sweep["runs"]:
        point = ", ".join(f"{k}={row[k]:g}" for k in sweep["varied"])
        if row["status"] == "ok":
            print(f"  {point}: max deviation {row['max_abs_deviation_m'] * 1e3:.4g} mm")
        else:
            print(f"  {point}: {row['status']}")
    return 0


def cmd_modes(args: argparse.Namespace) -> int:
    """Print the natural frequencies of the whole arm and of each link alone."""
    study = load_study(args.study, _overrides(args.set))
    if args.json:
        check_output_path(args.json)
    modes = natural_frequencies(study)
    if args.json:
        write_json(args.json, modes)
    print("flexpin modes: the arm frozen at the first sample, base clamped")
    for k, f in enumerate(modes["arm_frequencies_hz"]):
        print(f"  arm mode {k + 1}: {f:10.4g} Hz")
    for name, link in modes["links"].items():
        print(f"  link {name} alone (clamped at its root): {link['first_frequency_hz']:10.4g} Hz")
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    """Animate the bending arm: a self-contained HTML page, or a live meshcat server."""
    check_playback(args.scale, args.speed, args.port)
    study = load_study(args.study, _overrides(args.set))
    if args.html:
        check_output_path(args.html)
    result = analyze(study)
    data = animation_data(result, title=f"{Path(str(study.path)).name}")
    if args.html:
        write_html(data, args.html, args.scale, args.speed)
        print(f"flexpin animate: wrote {args.html} (deflection x{args.scale:g}, speed x{args.speed:g})")
        if args.open:
            import webbrowser

            webbrowser.open(Path(args.html).resolve().as_uri())
        return 0
    try:
        serve(data, args.scale, args.speed, port=args.port, open_browser=args.open)
    except KeyboardInterrupt:
        print("flexpin animate: stopped")
    return 0


def cmd_seed_study(args: argparse.Namespace) -> int:
    """Re-create the seed paper's Figures 2, 3 and 4 (PNG) with their numbers (CSV)."""
    folder = _output_dir(args.out)
    progress = None
    if not args.quiet:
        from tqdm import tqdm

        def progress(it: Any, n: int) -> Any:
            return tqdm(it, total=n, desc="seed study", unit="run", file=sys.stderr)

    out = seed_study(folder, workers=args.workers, progress=progress)
    print(f"flexpin seed-study: wrote figures and CSV files to {folder}")
    for key, sweep in out.items():
        if key == "figure2":
            continue
        best = [r["max_abs_deviation_m"] for r in sweep["runs"] if r["status"] == "ok"]
        print(f"  {key}: max deviation {min(best) * 1e3:.4g} to {max(best) * 1e3:.4g} mm")
    return 0


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "run": cmd_run,
    "sweep": cmd_sweep,
    "modes": cmd_modes,
    "animate": cmd_animate,
    "seed-study": cmd_seed_study,
}


def _study_args(p: argparse.ArgumentParser, optional: bool) -> None:
    if optional:
        p.add_argument(
            "study", nargs="?", default=None, help="study file (default: the embedded seed circle)"
        )
    else:
        p.add_argument("study", help="study file")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a study key")
    p.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with one sub-parser per command."""
    parser = argparse.ArgumentParser(
        prog="flexpin", description="Kineto-elastodynamic analysis of robot arms."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="analyse one study")
    _study_args(run, optional=True)
    run.add_argument("--json", metavar="OUT", help="write the result file")
    run.add_argument("--plots", metavar="DIR", help="write figures (path, deviation, torques, links) to DIR")
    run.add_argument(
        "--timing",
        action="store_true",
        help="write the measured timing_s into the result file (else {}: the file is reproducible)",
    )
    sweep = sub.add_parser("sweep", help="run a study over a grid of key values")
    _study_args(sweep, optional=False)
    sweep.add_argument(
        "--vary",
        action="append",
        required=True,
        metavar="KEY=START:STOP:COUNT",
        help="a varied key (repeat for a grid)",
    )
    sweep.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="worker processes (default: all cores; 1 = in this process)",
    )
    sweep.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="run on Dask: a scheduler address, or 'local' for a LocalCluster (flexpin[dask])",
    )
    sweep.add_argument("--json", metavar="OUT", help="write the sweep file")
    sweep.add_argument("--csv", metavar="OUT", help="write the runs as CSV")
    sweep.add_argument("--plot", metavar="FILE", help="plot each metric against the first varied key (PNG)")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    modes = sub.add_parser("modes", help="natural frequencies of the arm and of each link")
    _study_args(modes, optional=True)
    modes.add_argument("--json", metavar="OUT", help="write the frequencies as JSON")
    anim = sub.add_parser("animate", help="animate the bending arm in the browser (meshcat)")
    _study_args(anim, optional=True)
    anim.add_argument("--html", metavar="OUT", help="write one self-contained HTML page instead of serving")
    anim.add_argument("--scale", type=float, default=100.0, help="deflection magnification (default 100)")
    anim.add_argument("--speed", type=float, default=1.0, help="playback speed, 1 = real time (default 1)")
    anim.add_argument("--port", type=int, default=None, help="web port of the live server (default 7000)")
    anim.add_argument("--open", action="store_true", help="open the page in a browser")
    seed = sub.add_parser("seed-study", help="re-create the seed paper's Figures 2-4")
    seed.add_argument("--out", required=True, metavar="DIR", help="output directory")
    seed.add_argument("--workers", type=int, default=1, metavar="N", help="worker processes (default 1)")
    seed.add_argument("--quiet", action="store_true", help="no progress bar")
    seed.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    return parser


class Terminated(SystemExit):
    """Raised by the SIGTERM handler so that ``finally`` blocks and the writers' cleanup run."""


def _on_sigterm(signum: int, frame: Any) -> None:
    raise Terminated(128 + signum)


def _install_signals() -> Any:
    """SIGINT raises KeyboardInterrupt (Python's default), SIGTERM raises :class:`Terminated`.

    Returns:
        The previous handlers, to restore (``None`` outside the main thread, where nothing is installed).
    """
    try:
        return (
            signal.signal(signal.SIGINT, signal.default_int_handler),
            signal.signal(signal.SIGTERM, _on_sigterm),
        )
    except ValueError:  # not the main thread (e.g. called from a worker thread)
        return None


@contextlib.contextmanager
def _single_threaded_blas() -> Iterator[None]:
    """BLAS on one thread in this process and in the worker processes it starts.

    The analysis works on many small dense matrices: threaded BLAS only contends for the cores there
    (``docs/performance.md``); sweeps run in parallel over processes instead.
    """
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")  # for spawned workers, before they load numpy
    with threadpool_limits(limits=1, user_api="blas"):  # this process has loaded numpy already
        yield


def _one_line(text: str, limit: int = 400) -> str:
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[: limit - 3] + "..."


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flexpin`` command; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else 2
    previous = _install_signals()
    retain_freed_memory()  # this process runs flexpin only: keep freed memory for the next analysis
    try:
        with _single_threaded_blas():
            return COMMANDS[args.command](args)
    except FlexpinError as exc:
        print(f"flexpin: error: {_one_line(str(exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("flexpin: interrupted; no partial file was left", file=sys.stderr)
        return 130
    except Terminated as exc:
        print("flexpin: terminated; no partial file was left", file=sys.stderr)
        return int(exc.code) if isinstance(exc.code, int) else 143
    except Exception as exc:  # an internal error: a bug
        if getattr(args, "debug", False):
            traceback.print_exc()
        else:
            print(
                f"flexpin: internal error: {type(exc).__name__}: {_one_line(str(exc), 200)} "
                "(a bug; rerun with --debug for the traceback)",
                file=sys.stderr,
            )
        return 1
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous[0])
            signal.signal(signal.SIGTERM, previous[1])
