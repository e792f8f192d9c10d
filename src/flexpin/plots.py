r"""Figures of an analysis: paths, the end-point error, torques, internal forces and stresses along links.

matplotlib is imported inside the functions (``matplotlib.figure.Figure``, no pyplot, no display), so
``import flexpin`` stays light. Every figure is returned; :func:`write_plots` saves them as PNG files,
all or none (:class:`flexpin.io.OutputSet`). Text that comes from the user's data (joint, link and key
names, titles) is drawn as plain text: a ``$`` is escaped (:func:`plain_text`), so a name never turns
on matplotlib's mathtext (``$\alpha$`` stays those characters, ``$\sqrt{$`` is no error).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from flexpin.analysis.result import Result
from flexpin.elastic.links import link_diagrams
from flexpin.io import OutputSet, atomic_write

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = [
    "path_overlay",
    "draw_path_overlay",
    "deviation_plot",
    "move_plot",
    "torque_plot",
    "link_diagram_plot",
    "sweep_plot",
    "plain_text",
    "PLOT_NAMES",
    "result_figures",
    "save_figure",
    "stage_figure",
    "write_plots",
]

#: The files :func:`write_plots` writes, in order.
PLOT_NAMES = ("path.png", "deviation.png", "torques.png", "links.png")

FloatArray = NDArray[np.float64]


def plain_text(text: str) -> str:
    """``text`` as matplotlib draws it literally: every ``$`` escaped, so mathtext never starts.

    A label starting with ``_`` would be hidden from a legend; it gets a leading space.
    """
    out = str(text).replace("$", r"\$")
    return " " + out if out.startswith("_") else out


def _figure(width_in: float = 6.4, height_in: float = 4.8) -> Figure:
    from matplotlib.figure import Figure

    return Figure(figsize=(width_in, height_in), layout="constrained")


def _plane_axes(points_m: FloatArray) -> tuple[int, int]:
    """The two world axes along which the points spread most (the path's plane for planar arms)."""
    spread = np.ptp(points_m, axis=0)
    order = np.argsort(spread)[::-1]
    first, second = sorted(int(i) for i in order[:2])
    return first, second


def path_overlay(
    rigid_path_m: FloatArray, flexible_path_m: FloatArray, scale: float = 100.0, title: str = ""
) -> Figure:
    """RB path and FB path, the elastic part magnified ``scale`` times (the seed's Figure 2).

    Args:
        rigid_path_m: (N, 3) rigid-body path [m].
        flexible_path_m: (N, 3) flexible-body path, true scale [m].
        scale: Magnification of the deflection in the drawing (results stay true scale).
        title: Optional title.

    Returns:
        The figure.
    """
    fig = _figure()
    draw_path_overlay(fig.add_subplot(), rigid_path_m, flexible_path_m, scale, title or "End-point path")
    return fig


def draw_path_overlay(
    ax: Any, rigid_path_m: FloatArray, flexible_path_m: FloatArray, scale: float = 100.0, title: str = ""
) -> None:
    """Draw the RB and the magnified FB path of :func:`path_overlay` into the matplotlib axes ``ax``."""
    i, j = _plane_axes(rigid_path_m)
    drawn = rigid_path_m + scale * (flexible_path_m - rigid_path_m)
    closed = np.vstack([rigid_path_m, rigid_path_m[:1]])
    closed_fb = np.vstack([drawn, drawn[:1]])
    names = "xyz"
    ax.plot(closed[:, i] * 1e3, closed[:, j] * 1e3, "k--", lw=1.2, label="RB path")
    ax.plot(
        closed_fb[:, i] * 1e3,
        closed_fb[:, j] * 1e3,
        "o-",
        color="C3",
        ms=3,
        lw=1.2,
        label=f"FB path (deflection x{scale:g})",
    )
    ax.set_xlabel(f"{names[i]} [mm]")
    ax.set_ylabel(f"{names[j]} [mm]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    ax.set_title(plain_text(title))


def deviation_plot(
    time_s: FloatArray,
    deviation_m: FloatArray,
    title: str = "",
    deflection_path_m: FloatArray | None = None,
) -> Figure:
    """The end-point error against time [mm]: the 3-D error, its path-frame components, the deviation.

    Args:
        time_s: (N,) sample instants [s].
        deviation_m: (N,) signed in-plane normal component of the deflection [m].
        title: Optional title.
        deflection_path_m: (N, 3) the deflection along the path, in-plane normal, out of plane [m];
            with it the 3-D error ``|FB - RB|`` is drawn first and the other two components too.

    Returns:
        The figure.
    """
    fig = _figure(6.4, 3.6)
    ax = fig.add_subplot()
    t_ms = time_s * 1e3
    if deflection_path_m is not None:
        split = np.asarray(deflection_path_m) * 1e3
        ax.plot(t_ms, np.linalg.norm(split, axis=1), "-", lw=2.2, color="k", label="|FB - RB| (3-D error)")
        ax.plot(t_ms, split[:, 0], "--", lw=1.2, color="C2", label="along the path")
        ax.plot(t_ms, split[:, 2], ":", lw=1.5, color="C1", label="out of plane")
    ax.plot(t_ms, deviation_m * 1e3, "o-", ms=3, color="C0", label="deviation (in-plane normal component)")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("time [ms]")
    ax.set_ylabel("end-point error [mm]" if deflection_path_m is not None else "deviation [mm]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    default = "End-point error" if deflection_path_m is not None else "Deviation (in-plane normal component)"
    ax.set_title(plain_text(title) if title else default)
    return fig


def move_plot(
    time_s: FloatArray,
    deflection_m: FloatArray,
    move_end_s: float,
    tolerance_m: float,
    static_end_m: FloatArray | None = None,
    settling_time_s: float | None = None,
) -> Figure:
    """A move's end-point deflection against time [mm], the move phase shaded and the settle band drawn.

    Args:
        time_s: (N,) sample instants [s].
        deflection_m: (N, 3) the end point's deflection [m].
        move_end_s: When the move ends [s].
        tolerance_m: The settle band's half-width about the final static deflection [m].
        static_end_m: (3,) the final pose's static deflection [m] (default zero).
        settling_time_s: When it settles after the move end [s], or ``None``.

    Returns:
        The figure.
    """
    fig = _figure(6.4, 3.6)
    ax = fig.add_subplot()
    t_ms = np.asarray(time_s) * 1e3
    d = np.asarray(deflection_m) * 1e3
    static = np.zeros(3) if static_end_m is None else np.asarray(static_end_m) * 1e3
    ax.axvspan(0.0, move_end_s * 1e3, color="C0", alpha=0.08, label="move")
    ax.plot(t_ms, np.linalg.norm(d, axis=1), "-", lw=2.0, color="k", label="|deflection| (3-D)")
    for i, axis in enumerate("xyz"):
        ax.plot(t_ms, d[:, i], lw=1.0, color=f"C{i + 1}", label=f"{axis} (world)")
    after = t_ms >= move_end_s * 1e3
    ring = np.linalg.norm(d[after] - static, axis=1)
    ax.plot(t_ms[after], ring, "--", lw=1.2, color="C4", label="distance from the final static deflection")
    ax.fill_between(
        [move_end_s * 1e3, t_ms[-1]],
        0.0,
        tolerance_m * 1e3,
        color="C2",
        alpha=0.25,
        label=f"settle band {tolerance_m * 1e3:.3g} mm",
    )
    if settling_time_s is not None:
        ax.axvline((move_end_s + settling_time_s) * 1e3, color="C2", lw=1.0, ls="--", label="settled")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("time [ms]")
    ax.set_ylabel("end-point deflection [mm]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=7)
    ax.set_title("End-point deflection during and after the move")
    return fig


def torque_plot(time_s: FloatArray, tau_nm: FloatArray, joint_names: Sequence[str]) -> Figure:
    """Motor torque of each joint against time [N m]."""
    fig = _figure(6.4, 3.6)
    ax = fig.add_subplot()
    for k, name in enumerate(joint_names):
        ax.plot(time_s * 1e3, tau_nm[:, k], lw=1.5, label=plain_text(name))
    ax.set_xlabel("time [ms]")
    ax.set_ylabel("torque [N m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    ax.set_title("Joint torques (rigid dynamics)")
    return fig


def link_diagram_plot(diagrams: Mapping[str, Mapping[str, FloatArray]], time_s: float) -> Figure:
    """Axial force, shear force, bending moment and stress along each link at one instant.

    Args:
        diagrams: Per link, arrays over the element ends: ``s_m`` (distance from the link's root),
            ``axial_n``, ``shear_n``, ``moment_nm``, ``stress_pa``.
        time_s: The instant shown [s].

    Returns:
        The figure (four stacked panels).
    """
    fig = _figure(6.4, 8.0)
    axes = fig.subplots(4, 1, sharex=True)
    panels = [
        ("axial_n", "N [N]", 1.0),
        ("shear_n", "V [N]", 1.0),
        ("moment_nm", "M [N m]", 1.0),
        ("stress_pa", "stress [MPa]", 1e-6),
    ]
    offset = 0.0
    for name, d in diagrams.items():
        s = np.asarray(d["s_m"]) + offset
        for ax, (key, label, factor) in zip(axes, panels, strict=True):
            ax.plot(s * 1e3, np.asarray(d[key]) * factor, lw=1.5, label=plain_text(name))
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        offset = float(s[-1])
    if diagrams:
        axes[0].legend(loc="best")
    else:  # an arm of rigid links on joint springs
        axes[0].text(0.5, 0.5, "no flexible link", ha="center", va="center", transform=axes[0].transAxes)
    axes[-1].set_xlabel("distance along the arm from the base [mm]")
    axes[0].set_title(f"Internal forces at the worst instant, t = {time_s * 1e3:.2f} ms")
    return fig


def sweep_plot(
    values: FloatArray,
    metrics: Mapping[str, FloatArray],
    key: str,
    groups: FloatArray | None = None,
    group_key: str = "",
) -> Figure:
    """Each scalar metric of a sweep against the varied key, one panel each (metres drawn in mm).

    Args:
        values: (n,) the first varied key's value at each run.
        metrics: Metric name to its (n,) values.
        key: The first varied key (the x axis).
        groups: (n,) the second varied key's value at each run: one curve per value, with a legend.
        group_key: The second varied key (the legend's title).

    Returns:
        The figure.
    """
    fig = _figure(6.4, 1.9 * max(len(metrics), 1) + 0.6)
    axes = fig.subplots(len(metrics), 1, sharex=True, squeeze=False)[:, 0]
    x = np.asarray(values, dtype=float)
    g = np.zeros_like(x) if groups is None else np.asarray(groups, dtype=float)
    levels = np.unique(g)
    for ax, (name, series) in zip(axes, metrics.items(), strict=True):
        factor, label = (1e3, name[:-2] + " [mm]") if name.endswith("_m") else (1.0, name)
        y = np.asarray(series, dtype=float) * factor
        for level in levels:
            pick = g == level
            order = np.argsort(x[pick], kind="stable")
            text = None if groups is None else plain_text(f"{level:g}")
            ax.plot(x[pick][order], y[pick][order], "o-", ms=4, label=text)
        ax.set_ylabel(plain_text(label), fontsize=8)
        ax.grid(True, alpha=0.3)
    if groups is not None:
        axes[0].legend(title=plain_text(group_key), fontsize=7, title_fontsize=7, loc="best")
    axes[-1].set_xlabel(plain_text(key))
    return fig


def _png(fig: Figure, dpi: int) -> Any:
    return lambda stream: fig.savefig(stream, format="png", dpi=dpi)


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = 120) -> Path:
    """Save a figure as PNG atomically (temporary file in the same directory, then rename).

    Args:
        fig: The figure.
        path: Destination ``.png``.
        dpi: Resolution.

    Returns:
        The path written.
    """
    return atomic_write(path, _png(fig, dpi))


def stage_figure(outputs: OutputSet, fig: Figure, path: str | os.PathLike[str], dpi: int = 120) -> None:
    """Render a figure as PNG into the temporary file of ``path`` in ``outputs`` (committed later)."""
    outputs.stage(path, _png(fig, dpi))


def result_figures(result: Result, scale: float = 100.0) -> dict[str, Figure]:
    """The standard figures of a result, by file name (:data:`PLOT_NAMES`).

    Args:
        result: A :class:`flexpin.Result` with its flexible part.
        scale: Magnification of the deflection in the path figure.

    Returns:
        ``{"path.png": ..., "deviation.png": ..., "torques.png": ..., "links.png": ...}``.
    """
    flexible = result.flexible_parts("the figures")
    split = result.deflection_path_m
    error = np.abs(flexible.deviation_m) if split is None else np.linalg.norm(split, axis=1)
    worst = int(np.argmax(error))  # the instant of the largest 3-D end-point error
    diagrams = link_diagrams(flexible.structure, flexible.elastic, worst * result.stride)
    figures = {
        "path.png": path_overlay(result.rigid_path_m, flexible.flexible_path_m, scale),
        "deviation.png": _error_figure(result, flexible.deviation_m, split),
        "torques.png": torque_plot(result.time_s, result.tau_nm, result.joint_names),
        "links.png": link_diagram_plot(diagrams, float(result.time_s[worst])),
    }
    assert tuple(figures) == PLOT_NAMES
    return figures


def _error_figure(result: Result, deviation_m: FloatArray, split: FloatArray | None) -> Figure:
    """The end-point error against time: a cycle's path-frame split, or a move's phases and settle band."""
    if result.motion == "move" and result.deflection_m is not None and result.move_end_s is not None:
        tolerance = float(result.study.get("analysis", {}).get("settle_tolerance_m", 5e-5))
        return move_plot(
            result.time_s,
            result.deflection_m,
            result.move_end_s,
            tolerance,
            result.static_end_deflection_m,
            result.settling_time_s,
        )
    return deviation_plot(result.time_s, deviation_m, deflection_path_m=split)


def write_plots(result: Result, directory: str | os.PathLike[str], scale: float = 100.0) -> list[Path]:
    """Write the standard figures of a result into ``directory``, all of them or none.

    Args:
        result: A :class:`flexpin.Result` with its flexible part.
        directory: Output directory (created if missing, in an existing parent).
        scale: Magnification of the deflection in the path figure.

    Returns:
        The PNG files written: ``path.png``, ``deviation.png``, ``torques.png``, ``links.png``.

    Raises:
        OutputError: A file cannot be written; then no file was replaced.
    """
    with OutputSet() as outputs:
        out = outputs.folder(directory, "plots", PLOT_NAMES)
        for name, fig in result_figures(result, scale).items():
            stage_figure(outputs, fig, out / name)
        return outputs.commit()
