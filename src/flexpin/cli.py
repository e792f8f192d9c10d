"""Command line: ``flexpin run [STUDY] [--set KEY=VALUE ...] [--json OUT] [--debug]``.

Exit codes: 0 success; 2 user error (one line ``flexpin: error: ...`` on stderr, nothing written);
1 internal error (a traceback only with ``--debug``). Subcommands live in ``COMMANDS``.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from flexpin.errors import FlexpinError

__all__ = ["main", "build_parser", "COMMANDS"]


def _overrides(items: Sequence[str]) -> dict[str, Any]:
    from flexpin.study import parse_assignment

    return dict(parse_assignment(item) for item in items)


def cmd_run(args: argparse.Namespace) -> int:
    """Run one study and print its summary; write the result file with ``--json``."""
    from flexpin.analysis import analyze
    from flexpin.io import check_output_path, write_json
    from flexpin.study import load_study

    study = load_study(args.study, _overrides(args.set))
    if args.json:
        check_output_path(args.json)
    result = analyze(study)
    if args.json:
        write_json(args.json, result.to_json_dict())
    print(f"flexpin run: {study.path}  ({result.time_s.size} samples, period {result.path.period_s:g} s)")  # type: ignore[union-attr]
    for i, name in enumerate(result.joint_names):
        w = result.joint_wrench[name]
        print(
            f"  joint {name:>10}: peak |tau| = {np.abs(result.tau_nm[:, i]).max():10.4g} N m   "
            f"peak joint force = {np.linalg.norm(w[:, :3], axis=1).max():10.4g} N"
        )
    print(f"  equilibrium residual: {result.equilibrium_residual:.3g}")
    print("  timing_s: " + ", ".join(f"{k} {v:.3f}" for k, v in result.timing_s.items()))
    if args.json:
        print(f"  wrote {args.json}")
    return 0


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {"run": cmd_run}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with one sub-parser per command."""
    parser = argparse.ArgumentParser(
        prog="flexpin", description="Kineto-elastodynamic analysis of robot arms."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="analyse one study")
    run.add_argument("study", nargs="?", default=None, help="study file (default: the embedded seed circle)")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a study key")
    run.add_argument("--json", metavar="OUT", help="write the result file")
    run.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flexpin`` command; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else 2
    try:
        return COMMANDS[args.command](args)
    except FlexpinError as exc:
        print(f"flexpin: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except Exception as exc:  # an internal error: a bug
        if getattr(args, "debug", False):
            traceback.print_exc()
        else:
            print(
                f"flexpin: internal error: {type(exc).__name__}: {exc} (rerun with --debug)", file=sys.stderr
            )
        return 1
