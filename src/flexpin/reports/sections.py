"""The sections of an analysis and of a sweep: study, headline numbers, warnings, figures, tables, animation.

:func:`result_sections` gives every figure of ``flexpin run --plots`` (:func:`flexpin.plots.result_figures`)
and the offline animation of ``flexpin animate`` (:func:`flexpin.viz.page_html`); :func:`sweep_sections`
the runs' table and the plot of ``flexpin sweep --plot``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from flexpin.analysis.result import Result
from flexpin.errors import UsageError
from flexpin.plots import result_figures, sweep_plot, torque_plot
from flexpin.reports.page import Embed, Image, Section, Table, image
from flexpin.sweep import SCALAR_METRICS
from flexpin.viz.animation import page_html as animation_page
from flexpin.viz.data import animation_data

__all__ = ["ANIMATION_BUDGET_BYTES", "result_sections", "study_section", "sweep_sections"]

#: An animation page larger than this [bytes] is rebuilt without the arm's visual meshes (the ghost).
ANIMATION_BUDGET_BYTES = 3_000_000
#: The frames a move's animation keeps when its page would still be too large.
MOVE_FRAMES = 200


def _flatten(prefix: str, value: Any) -> list[tuple[str, Any]]:
    if isinstance(value, Mapping) and value:
        return [row for k, v in value.items() for row in _flatten(f"{prefix}.{k}" if prefix else str(k), v)]
    return [(prefix, value)]


def study_section(
    study: Mapping[str, Any], path: Any = None, overrides: Mapping[str, Any] | None = None
) -> Section:
    """The resolved study: one table per top-level table, keys dotted below it."""
    tables = tuple(
        Table(
            ("key", "value"),
            tuple(_flatten("", value) if isinstance(value, Mapping) else [("", value)]),
            f"[{name}]",
        )
        for name, value in study.items()
    )
    text = [f"Study file: {path if path is not None else '(embedded seed circle)'}"]
    if overrides:
        text.append("Overrides: " + ", ".join(f"{k} = {v!r}" for k, v in overrides.items()))
    return Section("Study (resolved)", tuple(text), tables=tables)


def _mm(x: float | None) -> str:
    return "n/a" if x is None else f"{x * 1e3:.4g} mm"


def _headline(result: Result) -> Section:
    rows: list[tuple[str, Any, str]] = []
    if result.max_abs_deflection_m is not None:
        turn = (
            float(np.linalg.norm(result.end_rotation_rad, axis=1).max())
            if result.end_rotation_rad is not None
            else None
        )
        rows += [
            (
                "max_abs_deflection_m",
                _mm(result.max_abs_deflection_m),
                "largest 3-D end-point error |FB - RB|",
            ),
            (
                "max_abs_deviation_m",
                _mm(result.max_abs_deviation_m),
                "deviation: the in-plane normal component"
                if result.study.get("trajectory", {}).get("kind")
                not in ("joint", "joint_file", "joint_array")
                else "deviation: |deflection| (a joint motion has no path plane)",
            ),
            (
                "rms_deviation_m",
                _mm(result.rms_deviation_m),
                "in-plane normal component, RMS over the samples",
            ),
        ]
        if turn is not None:
            rows.append(
                ("end rotation", f"{turn * 1e3:.4g} mrad", "largest elastic rotation of the end frame")
            )
    for key, unit in (
        ("max_deflection_during_move_m", "mm"),
        ("residual_vibration_m", "mm"),
        ("settling_time_s", "s"),
    ):
        if result.motion == "move":
            value = getattr(result, key)
            shown = "n/a" if value is None else (_mm(value) if unit == "mm" else f"{value:.4g} s")
            rows.append((key, shown, "move from rest"))
    if result.arm_frequencies_hz is not None:
        freqs = ", ".join(f"{f:.4g}" for f in result.arm_frequencies_hz)
        rows.append(("arm_frequencies_hz", freqs + " Hz", "whole arm frozen at the first sample"))
    end = getattr(result, "arm_frequencies_end_hz", None)
    if end is not None:
        rows.append(
            ("arm_frequencies_end_hz", ", ".join(f"{f:.4g}" for f in end) + " Hz", "at the last pose")
        )
    if result.model is not None:
        rows.append(("model", result.model, result.model_reason or ""))
    rows.append(("equilibrium_residual", f"{result.equilibrium_residual:.3g}", "cut wrenches against RNEA"))
    period = getattr(result.path, "period_s", None)
    text = (f"{result.time_s.size} samples" + (f", period {period:g} s" if period else ""),)
    return Section("Headline numbers", text, tables=(Table(("quantity", "value", "note"), tuple(rows)),))


def _links_table(result: Result) -> Table:
    keys = (
        "length_m",
        "mass_kg",
        "first_frequency_hz",
        "max_stress_pa",
        "max_tip_deflection_m",
        "safety_factor",
    )
    links = result.links or {}
    shown = [k for k in keys if any(k in v for v in links.values())]
    rows = tuple((name, *(v.get(k, "") for k in shown)) for name, v in links.items())
    return Table(
        ("link", *shown), rows, "Flexible links (first_frequency_hz: the link alone, clamped at its root)"
    )


def _joints_table(result: Result) -> Table:
    rows = []
    for i, name in enumerate(result.joint_names):
        w = result.joint_wrench[name]
        rows.append(
            (
                name,
                float(np.abs(result.tau_nm[:, i]).max()),
                float(np.linalg.norm(w[:, :3], axis=1).max()),
                float(np.linalg.norm(w[:, 3:], axis=1).max()),
            )
        )
    return Table(
        ("joint", "peak |tau| [N m]", "peak joint force [N]", "peak joint moment [N m]"),
        tuple(rows),
        "Joints",
    )


def _animation(result: Result, title: str, scale: float) -> tuple[Embed, str]:
    import pinocchio as pin

    data = animation_data(result, title=title)
    page = animation_page(data, scale, 1.0)
    note = ""
    if len(page.encode("utf-8")) > ANIMATION_BUDGET_BYTES:
        data = replace(data, visual_model=pin.GeometryModel())
        page = animation_page(data, scale, 1.0)
        note = "the arm's visual meshes are left out of the animation (they would make the page too large)"
    if len(page.encode("utf-8")) > ANIMATION_BUDGET_BYTES and data.period_s is None:
        stride = -(-data.time_s.size // MOVE_FRAMES)  # a move of many samples: fewer frames
        page = animation_page(data.every(stride), scale, 1.0)
        note += f"; the animation shows one sample in {stride} of the move's {data.time_s.size}"
    caption = (
        f"The arm bending along its path (deflection x{scale:g}, real time; drag to turn, controls top right)"
    )
    return Embed("animation", page, caption), note


def result_sections(
    result: Result,
    *,
    study_path: Any = None,
    overrides: Mapping[str, Any] | None = None,
    scale: float = 100.0,
    animation: bool = True,
    title: str = "",
) -> list[Section]:
    """The sections of one analysis: study, headline numbers, warnings, figures, tables, animation.

    Args:
        result: The analysis result.
        study_path: The study file, for the study section (``None``: the embedded study).
        overrides: The ``--set`` overrides applied to it, shown beside its tables.
        scale: Magnification of the deflection in the path figure and the animation.
        animation: Embed the animation.
        title: Shown in the animation's legend.

    Returns:
        The sections, in page order.
    """
    sections = [_headline(result)]
    warnings = list(result.warnings)
    if result.flexible_path_m is not None:
        figures = tuple(image(name, fig) for name, fig in result_figures(result, scale).items())
    else:
        figures = (image("torques.png", torque_plot(result.time_s, result.tau_nm, result.joint_names)),)
        warnings.append("rigid-only result: no deflection, figures and animation of the flexible arm")
    embed = None
    if animation and result.flexible_path_m is not None:
        embed, note = _animation(result, title, scale)
        if note:
            warnings.append(note)
    sections.append(Section("Warnings", () if warnings else ("None.",), items=tuple(warnings)))
    sections.append(Section("Figures", figures=figures))
    tables = (_links_table(result),) if result.links else ()
    sections.append(Section("Links and joints", tables=(*tables, _joints_table(result))))
    if embed is not None:
        sections.append(Section("Animation", embed=embed))
    sections.append(study_section(result.study, study_path, overrides))
    return sections


def sweep_sections(sweep: Mapping[str, Any]) -> list[Section]:
    """The sections of a sweep (``flexpin.sweep/1``): its table of runs, its plot, the study.

    The plot is the one of ``flexpin sweep --plot``: each metric against the first varied key, one
    curve per value of the second.
    """
    if not isinstance(sweep, Mapping) or sweep.get("schema") != "flexpin.sweep/1":
        raise UsageError("report: a sweep must be the content of a flexpin.sweep/1 file")
    varied = list(sweep["varied"])
    runs = list(sweep["runs"])
    header = (*varied, *SCALAR_METRICS, "status")
    rows = tuple(tuple(r.get(k, "") for k in header) for r in runs)
    ok = [r for r in runs if r.get("status") == "ok"]
    failed = [
        f"{', '.join(f'{k}={r[k]:g}' for k in varied)}: {r['status']}"
        for r in runs
        if r.get("status") != "ok"
    ]
    figures: tuple[Image, ...] = ()
    if ok:
        key, *others = varied
        metrics = {m: np.array([r[m] for r in ok], dtype=float) for m in SCALAR_METRICS}
        groups = np.array([r[others[0]] for r in ok], dtype=float) if others else None
        x = np.array([r[key] for r in ok], dtype=float)
        figures = (
            image("sweep.png", sweep_plot(x, metrics, key, groups, others[0] if others else ""), "The sweep"),
        )
    text = (f"{len(runs)} runs over {', '.join(varied)}, {len(runs) - len(ok)} failed.",)
    sections = [
        Section("Sweep", text, items=tuple(failed), tables=(Table(header, rows, "Runs"),), figures=figures),
    ]
    study = sweep.get("study")
    if isinstance(study, Mapping):
        sections.append(study_section(study, None, sweep.get("overrides")))
    return sections
