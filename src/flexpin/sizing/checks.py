"""Checks of a design before any analysis: its variables, its metrics, the tube geometry (wall, D/t)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from flexpin.errors import StudyError, UsageError, nearest, one_line
from flexpin.sizing.spec import LINK_METRICS, MAX_D_OVER_T, MAX_VARIABLES, Variable
from flexpin.study.parse import with_overrides
from flexpin.study.spec import Study
from flexpin.sweep import SCALAR_METRICS, Vary, check_varies

__all__ = [
    "Tube",
    "check_metric",
    "tubes_of",
    "geometry_margins",
    "check_geometry",
    "check_variables",
]


def check_metric(name: str, flag: str, links: Sequence[str]) -> None:
    """Refuse an unknown metric (a sweep metric or ``links.NAME.FIELD``), naming ``flag``.

    Raises:
        UsageError: An unknown metric, link or link field (with the nearest valid one).
    """
    if name in SCALAR_METRICS and name != "warning_count":
        return
    if name.startswith("links."):
        link, _, item = name[len("links.") :].rpartition(".")
        if link not in links:
            hint = nearest(link, links)
            tip = f"did you mean {hint!r}? " if hint else ""
            raise UsageError(
                f"{flag} {name}: {link!r} is not a flexible link ({tip}flexible: {', '.join(links)})",
                key=flag,
            )
        if item not in LINK_METRICS:
            raise UsageError(
                f"{flag} {name}: {item!r} is not a link metric (one of {', '.join(LINK_METRICS)})", key=flag
            )
        return
    valid = [m for m in SCALAR_METRICS if m != "warning_count"]
    hint = nearest(name, valid)
    tip = f"did you mean {hint!r}? " if hint else ""
    raise UsageError(
        f"{flag} {name}: unknown metric ({tip}metrics: {', '.join(valid)}, links.NAME.FIELD with FIELD one "
        f"of {', '.join(LINK_METRICS)})",
        key=flag,
    )


@dataclass(frozen=True)
class Tube:
    """A tube section a variable changes: its diameter and wall, each a variable index or fixed."""

    table: str
    diameter: int | float
    wall: int | float


def tubes_of(study: Study, variables: Sequence[Variable]) -> list[Tube]:
    """The tube sections whose diameter or wall is a variable."""
    index = {v.key: k for k, v in enumerate(variables)}
    tables = {v.key.rpartition(".")[0] for v in variables}
    out = []
    for table in sorted(tables):
        if study.value(f"{table}.shape") != "tube":
            continue
        parts: list[int | float] = []
        for item in ("outer_diameter_m", "wall_m"):
            key = f"{table}.{item}"
            parts.append(index[key] if key in index else float(study.value(key)))
        if isinstance(parts[0], int) or isinstance(parts[1], int):
            out.append(Tube(table, parts[0], parts[1]))
    return out


def geometry_margins(tubes: Sequence[Tube], variables: Sequence[Variable], x: np.ndarray) -> list[float]:
    """Margins of the geometric limits at ``x`` (>= 0: met), two per tube, relative to the diameter."""
    out = []
    for tube in tubes:
        D = (
            variables[tube.diameter].value(x[tube.diameter])
            if isinstance(tube.diameter, int)
            else tube.diameter
        )
        t = variables[tube.wall].value(x[tube.wall]) if isinstance(tube.wall, int) else tube.wall
        out += [(D / 2 - t) / D, (MAX_D_OVER_T * t - D) / D]
    return out


def check_geometry(tubes: Sequence[Tube], variables: Sequence[Variable]) -> None:
    """Refuse a box in which some tube has no diameter and wall meeting the geometric limits."""
    grid = np.linspace(0.0, 1.0, 101)
    for tube in tubes:
        x = np.zeros(len(variables))
        ok = False
        for a in grid if isinstance(tube.diameter, int) else [0.0]:
            for b in grid if isinstance(tube.wall, int) else [0.0]:
                if isinstance(tube.diameter, int):
                    x[tube.diameter] = a
                if isinstance(tube.wall, int):
                    x[tube.wall] = b
                ok = ok or min(geometry_margins([tube], variables, x)) >= 0.0
        if not ok:
            raise UsageError(
                f"--var {tube.table}: no tube in the ranges has wall <= radius and D/t <= {MAX_D_OVER_T:g} "
                "(widen the outer_diameter_m or wall_m range)",
                key="--var",
            )


def _partner(study: Study, key: str, value: float) -> dict[str, float]:
    """For a tube's diameter or wall, the other one made compatible (the box's geometry is checked apart)."""
    table, _, item = key.rpartition(".")
    if study.value(f"{table}.shape") != "tube" or item not in ("outer_diameter_m", "wall_m"):
        return {}
    if item == "wall_m":
        return {f"{table}.outer_diameter_m": max(float(study.value(f"{table}.outer_diameter_m")), 2 * value)}
    return {f"{table}.wall_m": min(float(study.value(f"{table}.wall_m")), value / 2)}


def check_variables(study: Study, variables: Sequence[Variable]) -> None:
    """Refuse variables that are too many or too few, named twice, unknown, not numeric or integer.

    Each bound must give a valid study (a tube's other dimension made compatible, see
    :func:`check_geometry`).

    Raises:
        UsageError: Naming ``--var`` and the key.
    """
    if not 1 <= len(variables) <= MAX_VARIABLES:
        raise UsageError(
            f"--var: give 1 to {MAX_VARIABLES} design variables, got {len(variables)}", key="--var"
        )
    keys = [v.key for v in variables]
    if len(set(keys)) != len(keys):
        raise UsageError(f"--var names a key twice: {keys}", key="--var")
    absent = [Vary(v.key, (v.low, v.high)) for v in variables if study.value(v.key) is None]
    try:
        check_varies(study, absent)  # a misspelt key, with the nearest valid one
    except UsageError as exc:
        raise UsageError(str(exc).replace("--vary", "--var", 1), key="--var") from None
    for v in variables:
        current = study.value(v.key)
        if isinstance(current, bool) or not isinstance(current, int | float):
            raise UsageError(
                f"--var {v.key}: not a numeric key of the study (its value: {current!r})", key="--var"
            )
        if isinstance(current, int):  # 7800 for a density is a number; 16 samples is a count
            middle = v.low + (v.high - v.low) * 0.5
            middle = middle if not float(middle).is_integer() else middle + 0.5 * min(1.0, v.high - v.low)
            try:
                with_overrides(study, {v.key: float(middle)})
            except StudyError as exc:
                if "integer" in str(exc):
                    raise UsageError(
                        f"--var {v.key}: the key takes integers; a design varies continuous keys", key="--var"
                    ) from None
        for bound in (v.low, v.high):
            try:
                with_overrides(study, {v.key: bound, **_partner(study, v.key, bound)})
            except StudyError as exc:
                raise UsageError(
                    f"--var {v.key}={v.low:g}:{v.high:g}: {one_line(str(exc), 200)}", key="--var"
                ) from None
