"""Re-create the seed paper's studies: its Figures 2, 3 and 4.

Figure 2: RB and FB paths of the circle for A = 500 and 1050 mm^2 (deflection x100). Figures 3 (circle)
and 4 (line): the largest deviation against the cross-section area (300 to 1200 mm^2), the link-length
ratio l3/l2 (0.75 to 2.0 at l2 + l3 = 0.7 m) and the speed (60 to 1200 cpm), each with the other
parameters at the seed's values (A = 500 mm^2, l3/l2 = 4/3, 600 cpm). Writes PNG figures and CSV
numbers (:data:`SEED_FILES`), all of them or none (:class:`flexpin.io.OutputSet`); :func:`seed_study`
returns the numbers.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from flexpin.analysis.pipeline import analyze
from flexpin.io import OutputSet
from flexpin.plots import draw_path_overlay, plain_text, stage_figure
from flexpin.study.parse import load_study
from flexpin.sweep import Vary, run_sweep, sweep_csv

__all__ = ["SEED_SWEEPS", "SEED_FILES", "seed_files", "seed_study_path", "seed_study"]

#: (name, study key, values, axis label, factor from key unit to axis unit)
SEED_SWEEPS: tuple[tuple[str, str, tuple[float, ...], str, float], ...] = (
    (
        "area",
        "section.area_m2",
        tuple(float(a) * 1e-6 for a in np.linspace(300, 1200, 10)),
        "cross-section area [mm^2]",
        1e6,
    ),
    ("ratio", "geometry.length_ratio", tuple(float(r) for r in np.linspace(0.75, 2.0, 6)), "l3 / l2", 1.0),
    ("speed", "trajectory.speed_cpm", tuple(float(n) for n in np.linspace(60, 1200, 11)), "speed [cpm]", 1.0),
)


def seed_files(
    sweeps: Iterable[tuple[str, str, tuple[float, ...], str, float]] = SEED_SWEEPS,
) -> tuple[str, ...]:
    """The file names :func:`seed_study` writes for ``sweeps``: three figures and a CSV per case and sweep."""
    names = [f"seed_figure{k}.png" for k in (2, 3, 4)]
    names += [f"seed_{case}_{sweep[0]}.csv" for case in ("circle", "line") for sweep in sweeps]
    return tuple(names)


#: The files of the default seed study.
SEED_FILES = seed_files()


def seed_study_path(case: str) -> Path:
    """The embedded study file of a seed case, ``"circle"`` or ``"line"``."""
    return Path(str(resources.files("flexpin") / "data" / f"seed_{case}.toml"))


def seed_study(
    out_dir: str | os.PathLike[str] | None = None,
    sweeps: Iterable[tuple[str, str, tuple[float, ...], str, float]] = SEED_SWEEPS,
    workers: int = 1,
    progress: Callable[[Iterable[Any], int], Iterable[Any]] | None = None,
    outputs: OutputSet | None = None,
) -> dict[str, Any]:
    """Run the seed's studies and (with ``out_dir``) write figures and CSV files there.

    The files (:func:`seed_files`) are checked before the first analysis and written all together at
    the end: a failure or an interruption leaves the folder as it was.

    Args:
        out_dir: Output directory (created if missing, in an existing parent), or ``None`` to only
            compute.
        sweeps: The sweeps to run (default :data:`SEED_SWEEPS`).
        workers: Processes for the sweeps.
        progress: Progress wrapper passed to :func:`flexpin.sweep.run_sweep`.
        outputs: Stage the files into this set (whose :meth:`~flexpin.io.OutputSet.folder` already
            declared ``out_dir`` and the names) and leave the commit to the caller; by default the
            files are committed here.

    Returns:
        ``{"figure2": {area_mm2: (rigid, flexible) paths}, "<case>_<sweep>": sweep dict, ...}``.

    Raises:
        OutputError: ``out_dir`` or a file in it cannot be written (before any analysis).
    """
    sweeps = tuple(sweeps)
    own = None
    if out_dir is not None and outputs is None:
        own = outputs = OutputSet()
        outputs.folder(out_dir, "out_dir", seed_files(sweeps))
    try:
        out = _compute(sweeps, workers, progress)
        if out_dir is not None and outputs is not None:
            _stage_outputs(outputs, Path(out_dir), out, sweeps)
        if own is not None:
            own.commit()
    finally:
        if own is not None:
            own.discard()
    return out


def _compute(
    sweeps: tuple[Any, ...], workers: int, progress: Callable[[Iterable[Any], int], Iterable[Any]] | None
) -> dict[str, Any]:
    out: dict[str, Any] = {"figure2": {}}
    for area_mm2 in (500.0, 1050.0):
        r = analyze(load_study(seed_study_path("circle"), {"section.area_m2": area_mm2 * 1e-6}))
        out["figure2"][area_mm2] = (np.asarray(r.rigid_path_m), np.asarray(r.flexible_path_m))
    for case in ("circle", "line"):
        for name, key, values, _, _ in sweeps:
            out[f"{case}_{name}"] = run_sweep(
                seed_study_path(case), [Vary(key, values)], workers=workers, progress=progress
            )
    return out


def _stage_outputs(outputs: OutputSet, folder: Path, out: dict[str, Any], sweeps: tuple[Any, ...]) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.6), layout="constrained")
    for k, (area, (rb, fb)) in enumerate(out["figure2"].items()):
        draw_path_overlay(fig.add_subplot(1, 2, k + 1), rb, fb, 100.0, f"{'ab'[k]}) A = {area:.0f} mm²")
    stage_figure(outputs, fig, folder / "seed_figure2.png")
    for number, case in ((3, "circle"), (4, "line")):
        fig = Figure(figsize=(12, 3.8), layout="constrained")
        for k, (name, key, _, label, factor) in enumerate(sweeps):
            sweep = out[f"{case}_{name}"]
            outputs.stage(folder / f"seed_{case}_{name}.csv", sweep_csv(sweep))
            rows = [r for r in sweep["runs"] if r["status"] == "ok"]
            ax = fig.add_subplot(1, len(sweeps), k + 1)
            ax.plot([r[key] * factor for r in rows], [r["max_abs_deviation_m"] * 1e3 for r in rows], "o-")
            ax.set_xlabel(plain_text(label))
            ax.set_ylabel("max deviation [mm]")
            ax.set_title(f"{'abc'[k]}) {case}")
            ax.grid(True, alpha=0.3)
        stage_figure(outputs, fig, folder / f"seed_figure{number}.png")
