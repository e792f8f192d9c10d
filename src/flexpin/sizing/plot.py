"""The faces of a design: its convergence plot, the summary and the progress lines."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from flexpin.sizing.spec import FEASIBLE_TOL, Design, Variable

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = ["convergence_plot", "summary_lines", "progress_line"]


def convergence_plot(result: Design) -> Figure:
    """The objective and the largest limit violation against the evaluation number (the optimum marked)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.8))
    top, bottom = fig.subplots(2, 1, sharex=True)
    rows = result.evaluations
    k = np.arange(1, len(rows) + 1)
    f = np.array([np.nan if r.get("objective") is None else float(r["objective"]) for r in rows])
    v = np.array([np.nan if r["status"] != "ok" else float(r["max_violation"]) for r in rows])
    met = v <= FEASIBLE_TOL
    top.plot(k, f, "-", color="0.7")
    top.plot(k[met], f[met], "o", ms=4, label="meets the limits")
    top.plot(k[~met], f[~met], "x", ms=4, label="violates a limit")
    top.axhline(float(result.metrics[result.objective] or np.nan), ls="--", lw=0.8, label="optimum")
    top.set_ylabel(result.objective.replace("$", r"\$"))
    top.legend(fontsize=7, loc="best")
    bottom.semilogy(k, np.maximum(v, 1e-12), "o-", ms=3)
    bottom.set_ylabel("max limit violation (relative)")
    bottom.set_xlabel("analysis")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    top.set_title(f"design: {result.analyses} analyses, {result.method}")
    return fig


def summary_lines(result: Design) -> list[str]:
    """The human summary: the optimum, its objective and limit metrics, the active limits and bounds."""
    point = ", ".join(f"{k}={v:.6g}" for k, v in result.optimum.items())
    lines = [
        f"flexpin design: {result.method}, {result.analyses} analyses ({result.message})",
        f"  optimum: {point}",
    ]
    shown = dict.fromkeys([result.objective, *(lim.metric for lim in result.limits)])
    for name in shown:
        value = result.metrics.get(name)
        lines.append(f"  {name}: {'n/a' if value is None else f'{value:.6g}'}")
    lines.append(f"  active limits: {', '.join(result.active_limits) or 'none'}")
    lines.append(f"  active bounds: {', '.join(result.active_bounds) or 'none'}")
    return lines


def progress_line(number: int, row: Mapping[str, Any], variables: Sequence[Variable]) -> str:
    """One line of progress for an analysis: its point, objective and largest violation."""
    point = ", ".join(f"{v.key}={row[v.key]:.5g}" for v in variables)
    if row["status"] != "ok":
        return f"design: analysis {number}: {point}: {row['status']}"
    objective = row.get("objective")
    text = "n/a" if objective is None else f"{objective:.6g}"
    return f"design: analysis {number}: {point}: objective {text}, max violation {row['max_violation']:.3g}"
