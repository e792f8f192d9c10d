"""Command line: the ``flexpin`` commands (run, sweep, design, compensate, modes, pose, animate, ...).

The commands: run, sweep, design, compensate, modes, pose, export, animate, resonance, report and
seed-study (docs/cli.md).

Exit codes: 0 success; 2 user error (one line ``flexpin: error: ...`` on stderr, nothing written);
1 internal error (a traceback only with ``--debug``); 130 interrupted (SIGINT), 143 terminated
(SIGTERM): whatever the phase, nothing new is written (:mod:`flexpin.base.interrupt`); 141 standard
output closed early (``flexpin run | head -1``), quietly. Every command declares and checks all its
outputs before the work (:class:`flexpin.io.OutputSet`), renders them to temporary files, prints its
summary and commits them all at once at the end. Subcommands live in ``COMMANDS``; the error catalogue
is docs/errors.md.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import traceback
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import IO, Any, TextIO

import numpy as np
from threadpoolctl import threadpool_limits

from flexpin import __version__
from flexpin.analysis.pipeline import analyze, natural_frequencies
from flexpin.analysis.table import table_csv
from flexpin.base import interrupt
from flexpin.base.heap import retain_freed_memory
from flexpin.base.interrupt import Terminated
from flexpin.compensation import DEFAULT_MAX_ITERATIONS, compensate
from flexpin.errors import FlexpinError, StudyError, UsageError, one_line
from flexpin.export import FORMATS, deck_files
from flexpin.io import OutputSet, json_text
from flexpin.motion.pose import arm_pose
from flexpin.plots import PLOT_NAMES, result_figures, stage_figure, sweep_plot
from flexpin.reports import report_html
from flexpin.resonance_map import campbell_figure, parse_speeds, resonance
from flexpin.robot.arm import build_arm
from flexpin.seed_study import SEED_FILES, seed_study
from flexpin.sizing import convergence_plot, design, parse_limit, parse_variable, progress_line, summary_lines
from flexpin.study.parse import load_study, parse_assignment
from flexpin.sweep import SCALAR_METRICS, parse_vary, run_sweep, sweep_csv
from flexpin.viz.animation import page_html, serve
from flexpin.viz.data import animation_data, check_playback

__all__ = ["main", "build_parser", "COMMANDS", "Terminated"]


def _overrides(items: Sequence[str]) -> dict[str, Any]:

    return dict(parse_assignment(item) for item in items)


def _load(args: argparse.Namespace) -> Any:
    """The command's study: its file, ``--unset`` keys removed, ``--set`` overrides applied."""
    return load_study(args.study, _overrides(args.set), unset=args.unset)


class _Console:
    """Where the human summary goes: stdout, or stderr when an output is standard output.

    A closed standard output (the reader of a pipe has gone) is noted, not raised: the rest of the
    command (its files) still completes, and the exit code becomes 141 (128 + SIGPIPE).
    """

    broken = False

    def __init__(self, to_stderr: bool = False) -> None:
        self.stream: TextIO = sys.stderr if to_stderr else sys.stdout

    def __call__(self, text: str = "") -> None:
        if self.stream is sys.stdout and _Console.broken:
            return
        try:
            print(text, file=self.stream)
        except BrokenPipeError:
            _stdout_closed()

    def flush(self) -> None:
        try:
            self.stream.flush()
        except BrokenPipeError:
            _stdout_closed()


def _stdout_closed() -> None:
    """Standard output's reader has gone: point fd 1 at /dev/null so no later flush fails."""
    _Console.broken = True
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


def _move_lines(study: Any, result: Any) -> list[str]:
    """The summary lines of a move from rest: during the move, the ringing after it, the settling."""
    tol = study.analysis.settle_tolerance_m
    residual = result.residual_vibration_m
    if result.settling_time_s is not None:
        settle = f"{result.settling_time_s * 1e3:.4g} ms after the move (band {tol * 1e3:.3g} mm)"
    elif residual is None:
        settle = "n/a (no sample after the move)"
    else:
        settle = f"not within the hold (band {tol * 1e3:.3g} mm)"
    freqs_end = ", ".join(f"{f:.4g}" for f in result.arm_frequencies_end_hz[:3])
    return [
        f"  during the move (0 to {result.move_end_s:g} s): largest deflection "
        f"{result.max_deflection_during_move_m * 1e3:.4g} mm",
        "  residual vibration after it: "
        + ("n/a (no sample after the move)" if residual is None else f"{residual * 1e3:.4g} mm"),
        f"  settled: {settle}",
        f"  arm frequencies at the last pose: {freqs_end} Hz",
    ]


def _print_summary(say: _Console, study: Any, result: Any) -> None:
    move = result.motion == "move"
    span = (
        f"{result.time_s.size} samples every {result.time_s[1] - result.time_s[0]:g} s over "
        f"{result.time_s[-1]:g} s"
        if move
        else f"{result.time_s.size} samples, period {result.path.period_s:g} s"
    )
    say(f"flexpin run: {study.path}  ({span}, method {study.analysis.method})")
    if result.max_abs_deflection_m is not None:
        turn = np.linalg.norm(result.end_rotation_rad, axis=1).max()
        say(f"  end-point error |FB - RB|: max {result.max_abs_deflection_m * 1e3:.4g} mm (3-D)")
        if move:
            for line in _move_lines(study, result):
                say(line)
        what = (
            "|deflection| (a joint motion)"
            if study.trajectory.in_joint_space
            else "its in-plane normal component"
        )
        say(
            f"  deviation: max {result.max_abs_deviation_m * 1e3:.4g} mm, "
            f"rms {result.rms_deviation_m * 1e3:.4g} mm ({what})"
        )
        say(f"  end rotation: max {turn * 1e3:.4g} mrad (elastic, small-angle)")
        freqs = ", ".join(f"{f:.4g}" for f in result.arm_frequencies_hz[:3])
        say(f"  arm frequencies{' at the first pose' if move else ''}: {freqs} Hz")
        if result.model is not None:
            say(f"  model: {result.model}" + (f" ({result.model_reason})" if result.model_reason else ""))
        for name, link in (result.links or {}).items():
            say(
                f"  link {name:>8}: alone {link['first_frequency_hz']:8.4g} Hz, max stress "
                f"{link['max_stress_pa'] / 1e6:8.4g} MPa, max tip deflection "
                f"{link['max_tip_deflection_m'] * 1e3:.4g} mm"
                + (f", safety factor {link['safety_factor']:.3g}" if "safety_factor" in link else "")
            )
    rigid = getattr(result.arm, "rigid_links", ())
    if rigid:
        say(f"  rigid links (not analysed as beams): {', '.join(rigid)}")
    for i, name in enumerate(result.joint_names):
        w = result.joint_wrench[name]
        say(
            f"  joint {name:>8}: peak |tau| = {np.abs(result.tau_nm[:, i]).max():10.4g} N m   "
            f"peak joint force = {np.linalg.norm(w[:, :3], axis=1).max():10.4g} N"
        )
    say(f"  equilibrium residual: {result.equilibrium_residual:.3g}")
    for text in result.warnings:
        say(f"  warning: {text}")
    say("  timing_s: " + ", ".join(f"{k} {v:.3f}" for k, v in result.timing_s.items()))


def _output_file(outputs: OutputSet, path: str, flag: str, stdout: bool = False) -> Path | None:
    """Declare an output file; a missing parent folder is created at staging (as ``--plots`` does).

    The folder's own parent must exist; a folder created this way is removed again when the command
    fails and leaves it empty (:class:`flexpin.io.OutputSet`).
    """
    target = Path(path)
    parent = target.parent
    try:
        missing = path != "-" and not parent.exists() and not parent.is_symlink()
    except OSError:  # a name too long, a loop: OutputSet.file names the problem
        missing = False
    if missing:
        return outputs.folder(parent, flag, [target.name]) / target.name
    return outputs.file(path, flag, stdout=stdout)


def _commit(outputs: OutputSet, say: _Console) -> list[Path]:
    """The command's last act: print what is pending, then rename every output at once."""
    say.flush()
    interrupt.arm_finish()
    return outputs.commit()


def _workers(args: argparse.Namespace) -> int:
    """The ``--workers`` count (default: all cores), refused below 1 before any work."""
    if args.workers is None:
        return os.cpu_count() or 1
    if args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}", key="workers")
    return int(args.workers)


def cmd_run(args: argparse.Namespace) -> int:
    """Run one study and print its summary; ``--json`` writes the result file, ``--plots`` figures."""
    study = _load(args)
    with OutputSet(study.files) as outputs:
        json_out = _output_file(outputs, args.json, "--json", stdout=True) if args.json else None
        plots = outputs.folder(args.plots, "--plots", PLOT_NAMES) if args.plots else None
        table_out = outputs.file(args.table, "--table", stdout=True) if args.table else None
        result = analyze(study)
        if args.table:
            outputs.stage(table_out, table_csv(result.table()))
        if args.json:
            data = result.to_json_dict()
            if not args.timing:
                data["timing_s"] = {}  # measured seconds vary run to run: the file stays reproducible
            outputs.stage(json_out, json_text(data))
        if plots is not None:
            for name, fig in result_figures(result).items():
                stage_figure(outputs, fig, plots / name)
        say = _Console(to_stderr=outputs.stdout_flag is not None)
        _print_summary(say, study, result)
        _commit(outputs, say)
    if json_out is not None:
        say(f"  wrote {args.json}")
    if plots is not None:
        say(f"  wrote {len(PLOT_NAMES)} figures to {plots}")
    if table_out is not None:
        say(f"  wrote {args.table}")
    return 0


def _sweep_lines(sweep: dict[str, Any]) -> list[str]:
    failed = [r for r in sweep["runs"] if r["status"] != "ok"]
    lines = [
        f"flexpin sweep: {len(sweep['runs'])} runs over {', '.join(sweep['varied'])}, {len(failed)} failed"
    ]
    for row in sweep["runs"]:
        point = ", ".join(f"{k}={row[k]:g}" for k in sweep["varied"])
        if row["status"] == "ok":
            lines.append(
                f"  {point}: max error {row['max_abs_deflection_m'] * 1e3:.4g} mm (3-D), max deviation "
                f"{row['max_abs_deviation_m'] * 1e3:.4g} mm (in-plane normal)"
            )
        else:
            lines.append(f"  {point}: {row['status']}")
    return lines


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run a study over a grid of values; write the sweep file, a CSV and a plot (all or none)."""
    varies = [parse_vary(v) for v in args.vary]
    study = _load(args)
    with OutputSet(study.files) as outputs:
        json_out = _output_file(outputs, args.json, "--json", stdout=True) if args.json else None
        csv_out = _output_file(outputs, args.csv, "--csv", stdout=True) if args.csv else None
        plot_out = _output_file(outputs, args.plot, "--plot") if args.plot else None
        progress = None
        if not args.quiet:
            from tqdm import tqdm

            def progress(it: Any, n: int) -> Any:
                return tqdm(it, total=n, desc="sweep", unit="run", file=sys.stderr)

        sweep = run_sweep(study, varies, workers=_workers(args), progress=progress, scheduler=args.scheduler)
        sweep["overrides"] = _overrides(args.set)
        ok = [r for r in sweep["runs"] if r["status"] == "ok"]
        if not ok:
            first = sweep["runs"][0]
            raise UsageError(
                f"every one of the {len(sweep['runs'])} points failed, nothing was written; the first "
                f"({', '.join(f'{k}={first[k]:g}' for k in sweep['varied'])}): {first['status']}",
                key=sweep["varied"][0],
            )
        if args.json:
            outputs.stage(json_out, json_text(sweep))
        if args.csv:
            outputs.stage(csv_out, sweep_csv(sweep))
        if plot_out is not None:
            key, *others = sweep["varied"]
            metrics = {m: np.array([r[m] for r in ok]) for m in SCALAR_METRICS}
            groups = np.array([r[others[0]] for r in ok]) if others else None
            x = np.array([r[key] for r in ok])
            figure = sweep_plot(x, metrics, key, groups, others[0] if others else "")
            stage_figure(outputs, figure, plot_out)
        say = _Console(to_stderr=outputs.stdout_flag is not None)
        for line in _sweep_lines(sweep):
            say(line)
        _commit(outputs, say)
    return 0


def cmd_design(args: argparse.Namespace) -> int:
    """The lightest design (or least objective) under limits; ``--json`` the design file, ``--plot``."""
    variables = [parse_variable(v) for v in args.var]
    limits = [parse_limit(lim) for lim in args.limit]
    study = _load(args)
    with OutputSet(study.files) as outputs:
        json_out = _output_file(outputs, args.json, "--json", stdout=True) if args.json else None
        plot_out = _output_file(outputs, args.plot, "--plot") if args.plot else None

        def progress(number: int, row: dict[str, Any]) -> None:
            if not args.quiet:
                print(progress_line(number, row, variables), file=sys.stderr, flush=True)

        workers = 1 if args.workers is None else _workers(args)
        found = design(
            study,
            variables,
            limits,
            args.objective,
            workers=workers,
            max_analyses=args.max_analyses,
            progress=progress,
        )
        if json_out is not None:
            outputs.stage(json_out, json_text(found.to_json_dict()))
        if plot_out is not None:
            stage_figure(outputs, convergence_plot(found), plot_out)
        say = _Console(to_stderr=outputs.stdout_flag is not None)
        for line in summary_lines(found):
            say(line)
        _commit(outputs, say)
    return 0


def cmd_modes(args: argparse.Namespace) -> int:
    """Print the natural frequencies of the whole arm and of each link alone."""
    study = _load(args)
    with OutputSet(study.files) as outputs:
        json_out = _output_file(outputs, args.json, "--json", stdout=True) if args.json else None
        modes = natural_frequencies(study)
        if args.json:
            outputs.stage(json_out, json_text(modes))
        say = _Console(to_stderr=outputs.stdout_flag is not None)
        say("flexpin modes: the arm frozen at the first sample, base clamped")
        for k, f in enumerate(modes["arm_frequencies_hz"]):
            say(f"  arm mode {k + 1}: {f:10.4g} Hz")
        for name, link in modes["links"].items():
            say(f"  link {name} alone (clamped at its root): {link['first_frequency_hz']:10.4g} Hz")
        _commit(outputs, say)
    return 0


def _angles(text: str | None) -> list[float] | None:
    """``--q Q1,Q2,...``: one angle per joint [rad], or ``None`` (not given)."""
    if text is None:
        return None
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        raise UsageError(f"--q expects comma-separated numbers (rad), got {text!r}") from None
    if not all(np.isfinite(values)):
        raise UsageError(f"--q expects finite numbers (rad), got {text!r}")
    return values


def cmd_pose(args: argparse.Namespace) -> int:
    """Print the end frame's position and orientation at a pose, and the arm's reach."""
    angles = _angles(args.q)
    study = _load(args)
    with OutputSet(study.files) as outputs:
        json_out = outputs.file(args.json, "--json", stdout=True) if args.json else None
        arm = build_arm(study)
        where = "--q" if angles is not None else "robot.initial_q_rad"
        if angles is None and study.initial_q_rad is not None:
            angles = list(study.initial_q_rad)
        try:
            pose = arm_pose(arm, angles)
        except StudyError as exc:
            if where == "--q":
                raise UsageError(str(exc).replace("robot.initial_q_rad", "--q")) from None
            raise
        if json_out is not None:
            outputs.stage(json_out, json_text(pose.as_dict()))
        say = _Console(to_stderr=outputs.stdout_flag is not None)
        f = lambda v: ", ".join(f"{x + 0.0:.6g}" for x in v)  # noqa: E731
        origin = "neutral" if angles is None else where
        say(f"flexpin pose: end frame {pose.end_frame!r} at q = [{f(pose.angles_rad)}] rad ({origin})")
        say(f"  joints: {', '.join(pose.joint_names)}")
        say(f"  position_m: [{f(pose.position_m)}]")
        say(f"  rpy_rad: [{f(pose.rpy_rad)}]   (roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll))")
        for k, row in enumerate(pose.rotation):
            say(f"  {'rotation:' if k == 0 else '         '} [{f(row)}]")
        inner = f", inner reach {pose.inner_reach_m:.6g} m" if pose.inner_reach_m > 0 else ""
        say(
            f"  reach: {pose.reach_m:.6g} m from the first joint's origin [{f(pose.base_m)}] m{inner}; "
            f"the end frame is {pose.distance_m:.6g} m from it"
        )
        if pose.plane_normal is not None:
            say(
                f"  planar arm: paths lie in the plane through [{f(pose.position_m)}] m with normal "
                f"[{f(pose.plane_normal)}]"
            )
        for line in arm.notes:
            say(f"  note: {line}")
        for line in pose.beyond_limits:
            say(f"  warning: {line}")
        _commit(outputs, say)
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    """Write the whole-arm structure of one output sample as a CalculiX deck and an ANSYS script."""
    study = _load(args)
    formats = tuple(FORMATS) if args.format == "both" else (args.format,)
    with OutputSet(study.files) as outputs:
        folder = outputs.folder(args.out, "--out", [FORMATS[f] for f in formats])
        result = analyze(study)
        structure = result.flexible_parts("flexpin export").structure
        files, notes = deck_files(
            structure,
            args.sample,
            result.stride,
            formats,
            f"flexpin {Path(study.path).name if study.path else 'study'}",
        )
        for name, text in files.items():
            outputs.stage(folder / name, text)
        say = _Console(to_stderr=False)
        t = float(result.time_s[args.sample])
        say(f"flexpin export: {study.path}, output sample {args.sample} (t = {t:.6g} s)")
        for name in files:
            say(f"  wrote {folder / name}")
        for note in notes:
            say(f"  note: {note}")
        _commit(outputs, say)
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    """Animate the bending arm: a self-contained HTML page, or a live meshcat server.

    The live server runs until Ctrl-C (exit 130) or SIGTERM (143), like every interrupted command.
    """
    check_playback(args.scale, args.speed, args.port)
    study = _load(args)
    if args.html:
        with OutputSet(study.files) as outputs:
            page = _output_file(outputs, args.html, "--html")  # checked before the analysis
            data = animation_data(
                analyze(study), title=f"{Path(str(study.path)).name}", loop=args.loop or None
            )
            outputs.stage(page, page_html(data, args.scale, args.speed))
            say = _Console()
            _commit(outputs, say)
        say(f"flexpin animate: wrote {args.html} (deflection x{args.scale:g}, speed x{args.speed:g})")
        if args.open:
            import webbrowser

            webbrowser.open(Path(args.html).resolve().as_uri())
        return 0
    data = animation_data(analyze(study), title=f"{Path(str(study.path)).name}", loop=args.loop or None)
    serve(data, args.scale, args.speed, port=args.port, open_browser=args.open)
    return 0


def cmd_resonance(args: argparse.Namespace) -> int:
    """The resonance map over ``--speeds``: a Campbell PNG and the resonance file (all or none)."""
    speeds = parse_speeds(args.speeds, "--speeds")
    study = _load(args)
    with OutputSet(study.files) as outputs:
        json_out = _output_file(outputs, args.json, "--json", stdout=True) if args.json else None
        png_out = _output_file(outputs, args.out, "--out") if args.out else None
        progress = None
        if not args.quiet:
            from tqdm import tqdm

            def progress(it: Any, n: int) -> Any:
                return tqdm(it, total=n, desc="resonance", unit="speed", file=sys.stderr)

        rmap = resonance(study, speeds, workers=_workers(args), progress=progress)
        if args.json:  # json_out is None for standard output
            outputs.stage(json_out, json_text(rmap.to_json_dict()))
        if png_out is not None:
            stage_figure(outputs, campbell_figure(rmap, Path(str(study.path or "seed circle")).name), png_out)
        say = _Console(to_stderr=outputs.stdout_flag is not None)
        for line in rmap.summary_lines():
            say(line)
        _commit(outputs, say)
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """Write one self-contained HTML report of a study, or of a sweep with ``--vary`` (all or none)."""
    check_playback(args.scale, 1.0)
    varies = [parse_vary(v) for v in args.vary]
    study = _load(args)
    with OutputSet(study.files) as outputs:
        page = _output_file(outputs, args.out, "--out")  # checked before the analysis
        if varies:
            subject: Any = run_sweep(study, varies, workers=_workers(args))
            subject["overrides"] = _overrides(args.set)
        else:
            subject = study
        text = report_html(subject, scale=args.scale, animation=not args.no_animation, study=study)
        outputs.stage(page, text)
        say = _Console()
        _commit(outputs, say)
    what = f"a sweep of {len(subject['runs'])} runs" if varies else "the analysis"
    say(f"flexpin report: wrote {args.out} ({len(text.encode('utf-8')) / 1e6:.2f} MB, {what})")
    return 0


def cmd_compensate(args: argparse.Namespace) -> int:
    """The deflection-compensated joint trajectory: the joint file and the summary, all or none."""
    if args.max_iterations < 1:
        raise UsageError(f"--max-iterations must be >= 1, got {args.max_iterations}", key="max-iterations")
    if args.tolerance_m is not None and not (np.isfinite(args.tolerance_m) and args.tolerance_m > 0):
        raise UsageError(f"--tolerance-m must be a number > 0, got {args.tolerance_m:g}", key="tolerance-m")
    study = _load(args)
    with OutputSet(study.files) as outputs:
        csv_out = _output_file(outputs, args.out, "--out", stdout=True)
        json_out = _output_file(outputs, args.json, "--json", stdout=True) if args.json else None
        comp = compensate(study, max_iterations=args.max_iterations, tolerance_m=args.tolerance_m)
        outputs.stage(csv_out, comp.csv_text())
        if args.json:
            outputs.stage(json_out, json_text(comp.to_json_dict()))
        say = _Console(to_stderr=outputs.stdout_flag is not None)
        for line in comp.summary_lines():
            say(line)
        periodic = " with trajectory.periodic = true" if comp.periodic else ""
        where = "standard output" if args.out == "-" else args.out
        say(f'  wrote {where}: run it as trajectory.kind = "joint_file"{periodic}')
        _commit(outputs, say)
    return 0


def cmd_seed_study(args: argparse.Namespace) -> int:
    """Re-create the seed paper's Figures 2, 3 and 4 (PNG) with their numbers (CSV), all or none."""
    workers = _workers(args)
    with OutputSet() as outputs:
        folder = outputs.folder(args.out, "--out", SEED_FILES)
        progress = None
        if not args.quiet:
            from tqdm import tqdm

            def progress(it: Any, n: int) -> Any:
                return tqdm(it, total=n, desc="seed study", unit="run", file=sys.stderr)

        out = seed_study(folder, workers=workers, progress=progress, outputs=outputs)
        say = _Console()
        say(f"flexpin seed-study: figures and CSV files in {folder}")
        for key, sweep in out.items():
            if key == "figure2":
                continue
            best = [r["max_abs_deviation_m"] for r in sweep["runs"] if r["status"] == "ok"]
            if best:
                say(f"  {key}: max deviation {min(best) * 1e3:.4g} to {max(best) * 1e3:.4g} mm")
        _commit(outputs, say)
    return 0


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "run": cmd_run,
    "sweep": cmd_sweep,
    "design": cmd_design,
    "modes": cmd_modes,
    "pose": cmd_pose,
    "export": cmd_export,
    "animate": cmd_animate,
    "report": cmd_report,
    "seed-study": cmd_seed_study,
    "resonance": cmd_resonance,
    "compensate": cmd_compensate,
}


def _study_args(p: argparse.ArgumentParser, optional: bool) -> None:
    if optional:
        p.add_argument(
            "study", nargs="?", default=None, help="study file (default: the embedded seed circle)"
        )
    else:
        p.add_argument("study", help="study file")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a study key")
    p.add_argument(
        "--unset", action="append", default=[], metavar="KEY", help="remove a study key (its default applies)"
    )
    p.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with one sub-parser per command."""
    parser = argparse.ArgumentParser(
        prog="flexpin", description="Kineto-elastodynamic analysis of robot arms."
    )
    parser.add_argument("--version", action="version", version=f"flexpin {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="analyse one study")
    _study_args(run, optional=True)
    run.add_argument("--json", metavar="OUT", help="write the result file")
    run.add_argument(
        "--table",
        metavar="OUT",
        help="write the seed program's table (angles, rates, torques, joint forces) as CSV",
    )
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
    sweep.add_argument(
        "--plot",
        metavar="FILE",
        help="plot each metric against the first varied key, a curve per value of the second (PNG)",
    )
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    des = sub.add_parser("design", help="the lightest arm (or least objective) under limits")
    _study_args(des, optional=True)
    des.add_argument(
        "--var", action="append", required=True, metavar="KEY=LO:HI", help="a design variable (1-6)"
    )
    des.add_argument("--limit", action="append", default=[], metavar="METRIC<=VALUE", help="a limit (or >=)")
    des.add_argument("--objective", default="mass", help="'mass' (the flexible mass) or a metric to minimise")
    des.add_argument(
        "--max-analyses", type=int, default=200, metavar="N", help="analysis budget (default 200)"
    )
    des.add_argument("--workers", type=int, default=None, metavar="N", help="worker processes (default 1)")
    des.add_argument("--json", metavar="OUT", help="write the design file")
    des.add_argument("--plot", metavar="FILE", help="write the convergence plot (PNG)")
    des.add_argument("--quiet", action="store_true", help="no progress on stderr")
    modes = sub.add_parser("modes", help="natural frequencies of the arm and of each link")
    _study_args(modes, optional=True)
    modes.add_argument("--json", metavar="OUT", help="write the frequencies as JSON")
    pose = sub.add_parser("pose", help="the end frame's position and orientation at a pose, and the reach")
    _study_args(pose, optional=True)
    pose.add_argument(
        "--q", metavar="Q1,Q2,...", help="one angle per joint [rad] (default robot.initial_q_rad)"
    )
    pose.add_argument("--json", metavar="OUT", help="write the pose as JSON")
    export = sub.add_parser("export", help="write one sample's beam model for CalculiX and ANSYS")
    _study_args(export, optional=True)
    export.add_argument("--sample", type=int, default=0, metavar="K", help="output sample index (default 0)")
    export.add_argument(
        "--format", choices=(*FORMATS, "both"), default="both", help="arm.inp (ccx), arm.apdl, or both"
    )
    export.add_argument("--out", required=True, metavar="DIR", help="folder for arm.inp / arm.apdl")
    anim = sub.add_parser("animate", help="animate the bending arm in the browser (meshcat)")
    _study_args(anim, optional=True)
    anim.add_argument("--html", metavar="OUT", help="write one self-contained HTML page instead of serving")
    anim.add_argument("--scale", type=float, default=100.0, help="deflection magnification (default 100)")
    anim.add_argument("--speed", type=float, default=1.0, help="playback speed, 1 = real time (default 1)")
    anim.add_argument("--port", type=int, default=None, help="web port of the live server (default 7000)")
    anim.add_argument("--open", action="store_true", help="open the page in a browser")
    anim.add_argument(
        "--loop", action="store_true", help="play a move over and over (a periodic motion always loops)"
    )
    res = sub.add_parser("resonance", help="frequency bands along the path against load harmonics, by speed")
    _study_args(res, optional=True)
    res.add_argument("--speeds", required=True, metavar="LO:HI:N", help="N speeds from LO to HI [cycles/min]")
    res.add_argument("--out", metavar="PNG", help="write the Campbell diagram")
    res.add_argument("--json", metavar="OUT", help="write the resonance file")
    res.add_argument(
        "--workers", type=int, default=1, metavar="N", help="worker processes (default 1: one shared cache)"
    )
    res.add_argument("--quiet", action="store_true", help="no progress bar")
    rep = sub.add_parser("report", help="one self-contained HTML page: study, numbers, figures, animation")
    _study_args(rep, optional=True)
    rep.add_argument("--out", required=True, metavar="FILE", help="the report's HTML file")
    rep.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="KEY=START:STOP:COUNT",
        help="report a sweep instead (as flexpin sweep --vary; repeat for a grid)",
    )
    rep.add_argument(
        "--workers", type=int, default=None, metavar="N", help="sweep worker processes (default: all cores)"
    )
    rep.add_argument("--scale", type=float, default=100.0, help="deflection magnification (default 100)")
    rep.add_argument("--no-animation", action="store_true", help="leave the animation out")
    comp = sub.add_parser("compensate", help="joint angles whose flexible end point follows the rigid path")
    _study_args(comp, optional=True)
    comp.add_argument(
        "--out", required=True, metavar="CSV", help="write the joint file (t_s, joints, _v, _a)"
    )
    comp.add_argument("--json", metavar="OUT", help="write the summary (flexpin.compensate/1)")
    comp.add_argument(
        "--max-iterations", type=int, default=DEFAULT_MAX_ITERATIONS, metavar="N", help="iterations at most"
    )
    comp.add_argument(
        "--tolerance-m",
        type=float,
        default=None,
        metavar="X",
        help="stop below this max |FB - required| [m] (default 1 %% of the uncompensated error)",
    )
    seed = sub.add_parser("seed-study", help="re-create the seed paper's Figures 2-4")
    seed.add_argument("--out", required=True, metavar="DIR", help="output directory")
    seed.add_argument("--workers", type=int, default=1, metavar="N", help="worker processes (default 1)")
    seed.add_argument("--quiet", action="store_true", help="no progress bar")
    seed.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    return parser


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


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: IO[str] | None = None,
    line: str | None = None,
) -> None:
    """Python warnings as one line ``flexpin: warning: ...`` on stderr (no source line)."""
    with contextlib.suppress(OSError, ValueError):
        print(f"flexpin: warning: {one_line(str(message))}", file=sys.stderr)


def _interrupted(signum: int) -> int:
    name = "interrupted (SIGINT)" if signum == signal.SIGINT else "terminated (SIGTERM)"
    print(f"flexpin: {name}; nothing was written", file=sys.stderr)
    return 128 + signum


def _run(argv: Sequence[str] | None) -> int:
    """Parse the command line and run the command; every exception becomes an exit code."""
    args: Any = None
    try:
        interrupt.check()  # a signal that landed while flexpin was imported
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:
            if isinstance(exc, Terminated):
                raise
            return int(exc.code) if isinstance(exc.code, int) else 2
        retain_freed_memory()  # this process runs flexpin only: keep freed memory for the next analysis
        with _single_threaded_blas():
            return COMMANDS[args.command](args)
    except FlexpinError as exc:
        print(f"flexpin: error: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, Terminated) as exc:
        if interrupt.finished():
            return 0  # the outputs were all committed before the signal came
        signum = signal.SIGINT if isinstance(exc, KeyboardInterrupt) else signal.SIGTERM
        return _interrupted(interrupt.received() or signum)
    except BrokenPipeError:
        _stdout_closed()
        return 141
    except MemoryError:
        print(
            "flexpin: error: the machine ran out of memory; reduce trajectory.samples, links.elements, "
            "analysis.cycles or --workers",
            file=sys.stderr,
        )
        return 2
    except Exception as exc:  # an internal error: a bug
        if getattr(args, "debug", False):
            traceback.print_exc()
        else:
            print(
                f"flexpin: internal error: {type(exc).__name__}: {one_line(str(exc), 200)} "
                "(a bug; rerun with --debug for the traceback)",
                file=sys.stderr,
            )
        return 1


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flexpin`` command; returns the exit code.

    SIGINT and SIGTERM are handled from the first line (:mod:`flexpin.base.interrupt`); a signal that
    arrived before the outputs were committed gives 130 or 143 even when a library swallowed its
    exception, and nothing new is written.
    """
    previous = interrupt.install()
    shown = warnings.showwarning
    warnings.showwarning = _show_warning
    _Console.broken = False
    try:
        code = _run(argv)
        late = interrupt.exit_code()
        if late is not None and code != late:
            code = _interrupted(late)  # a library swallowed the signal's exception
        if _Console.broken and code == 0:
            code = 141
        with contextlib.suppress(BrokenPipeError):
            sys.stdout.flush()
        return code
    except BrokenPipeError:
        _stdout_closed()
        return 141
    finally:
        warnings.showwarning = shown
        interrupt.reset()
        interrupt.restore(previous)
