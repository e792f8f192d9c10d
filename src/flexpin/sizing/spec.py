"""Design variables, limits and the outcome of a design search (the ``flexpin.design/1`` file)."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from flexpin.errors import UsageError

__all__ = [
    "Variable",
    "Limit",
    "Design",
    "SCHEMA",
    "LINK_METRICS",
    "MAX_VARIABLES",
    "MAX_D_OVER_T",
    "FD_STEP",
    "FEASIBLE_TOL",
    "ACTIVE_TOL",
    "OBJECTIVES",
    "parse_variable",
    "parse_limit",
    "finite",
]

SCHEMA = "flexpin.design/1"
#: Per-link metrics a limit or the objective may name as ``links.NAME.FIELD``.
LINK_METRICS = ("mass_kg", "first_frequency_hz", "max_stress_pa", "max_tip_deflection_m", "safety_factor")
#: At most this many design variables.
MAX_VARIABLES = 6
#: Largest outer diameter to wall ratio of a tube a design may take.
MAX_D_OVER_T = 100.0
#: Forward-difference step in the unit box.
FD_STEP = 1e-3
#: A limit is met when its relative margin is at least minus this.
FEASIBLE_TOL = 1e-6
#: A limit is active at the optimum when its relative margin is below this.
ACTIVE_TOL = 1e-2
#: Objective aliases.
OBJECTIVES = {"mass": "flexible_mass_kg"}


@dataclass(frozen=True)
class Variable:
    """A design variable: a numeric study key and its range ``low <= value <= high``."""

    key: str
    low: float
    high: float

    def value(self, x: float) -> float:
        """The key's value at the scaled coordinate ``x`` in [0, 1]."""
        return float(self.low + min(max(x, 0.0), 1.0) * (self.high - self.low))


@dataclass(frozen=True)
class Limit:
    """A limit on a result metric: ``metric <= value`` or ``metric >= value``."""

    metric: str
    op: str
    value: float

    @property
    def text(self) -> str:
        """The limit as written on the command line."""
        return f"{self.metric}{self.op}{self.value:g}"

    def margin(self, measured: float | None) -> float:
        """The relative margin: >= 0 when met, -1 per limit's value of violation (NaN/None: -10)."""
        if measured is None or not math.isfinite(measured):
            return 10.0 if measured == math.inf and self.op == ">=" else -10.0
        scale = abs(self.value) or 1.0
        gap = self.value - measured if self.op == "<=" else measured - self.value
        return float(gap / scale)


def _float(text: str, flag: str, key: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise UsageError(f"{flag} {key}: {text.strip()[:40]!r} is not a number", key=flag) from None
    if not math.isfinite(value):
        raise UsageError(f"{flag} {key}: {text.strip()[:40]!r} is not a finite number", key=flag)
    return value


def parse_variable(text: str) -> Variable:
    """Parse ``KEY=LO:HI`` (``LO < HI``).

    Raises:
        UsageError: Missing ``=`` or ``:``, a bound that is not a finite number, or ``LO >= HI``.
    """
    key, sep, spec = str(text).partition("=")
    key = key.strip()
    parts = spec.split(":")
    if not sep or not key or len(parts) != 2:
        raise UsageError(f"--var {str(text)[:80]!r}: expected KEY=LO:HI", key="--var")
    low, high = (_float(p, "--var", key) for p in parts)
    if not low < high:
        raise UsageError(f"--var {key}: empty or inverted range {low:g}:{high:g} (give LO < HI)", key="--var")
    return Variable(key, low, high)


_LIMIT = re.compile(r"\s*([A-Za-z0-9_.\-]+)\s*(<=|>=)\s*(\S+)\s*")


def parse_limit(text: str) -> Limit:
    """Parse ``METRIC<=VALUE`` or ``METRIC>=VALUE`` (the metric's name is checked by :func:`design`).

    Raises:
        UsageError: No ``<=`` or ``>=``, or a value that is not a finite number.
    """
    match = _LIMIT.fullmatch(str(text))
    if match is None:
        raise UsageError(
            f"--limit {str(text)[:80]!r}: expected METRIC<=VALUE or METRIC>=VALUE", key="--limit"
        )
    metric, op, value = match.groups()
    return Limit(metric, op, _float(value, "--limit", metric))


@dataclass(frozen=True)
class Design:
    """The outcome of :func:`design` (``to_json_dict`` gives the ``flexpin.design/1`` file)."""

    variables: tuple[Variable, ...]
    limits: tuple[Limit, ...]
    objective: str
    optimum: dict[str, float]
    metrics: dict[str, float | None]
    active_limits: tuple[str, ...]
    active_bounds: tuple[str, ...]
    evaluations: tuple[dict[str, Any], ...] = field(repr=False)
    analyses: int
    method: str
    message: str

    def to_json_dict(self) -> dict[str, Any]:
        """The design file's object."""
        return {
            "schema": SCHEMA,
            "objective": self.objective,
            "method": self.method,
            "variables": [{"key": v.key, "low": v.low, "high": v.high} for v in self.variables],
            "limits": [lim.text for lim in self.limits],
            "optimum": dict(self.optimum),
            "metrics": finite(self.metrics),
            "active_limits": list(self.active_limits),
            "active_bounds": list(self.active_bounds),
            "analyses": self.analyses,
            "message": self.message,
            "evaluations": [finite(row) for row in self.evaluations],
        }

    def __repr__(self) -> str:
        point = ", ".join(f"{k}={v:.6g}" for k, v in self.optimum.items())
        return (
            f"Design({point}; {self.objective}={self.metrics.get(self.objective)}, analyses={self.analyses})"
        )


def finite(row: Mapping[str, Any]) -> dict[str, Any]:
    """A row for the JSON file: a non-finite number (no arm frequency, an unstressed link) as null."""
    return {k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in row.items()}
