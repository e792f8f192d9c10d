r"""Lightest arm under limits: minimise the flexible mass (or a metric) over continuous study keys.

The problem, in the variables scaled to the unit box (:math:`x_i = (v_i - lo_i) / (hi_i - lo_i)`):

.. math::  \min_x f(x) / f_0 \quad \text{s.t.} \quad g_j(x) = \pm (V_j - m_j(x)) / |V_j| \ge 0,
           \quad 0 \le x \le 1

where ``f`` is the objective metric (``flexible_mass_kg``: the flexible links' beam masses), ``f_0`` its
value at the start, ``m_j`` a result metric and ``V_j`` its limit (``<=``: the plus sign). Geometric
sanity adds linear constraints on every tube section a variable changes: the wall at most the radius
(``t <= D/2``, a solid bar at equality) and ``D/t <=`` :data:`MAX_D_OVER_T` (thinner walls buckle locally
before the beam's stresses matter); a box with no point meeting them is refused before any analysis.

**Method.** ``scipy.optimize.minimize(method="SLSQP")``: the objective and the limits of a few
continuous section keys are smooth, SLSQP takes bounds and inequality constraints directly, and with
gradients it converges in a handful of iterations. Its gradients are forward differences of the
analysis (step :data:`FD_STEP` of the unit box, backwards at the upper bound), ``n`` analyses per
gradient run as one batch (in parallel on a sweep executor when ``workers > 1``). COBYLA, derivative
free, needs several times more analyses for the same tolerance; trust-constr more still. SLSQP starts
from the best point of a coarse sample of the box (a 5-point grid for one variable, else a seeded Latin
hypercube of ``4 n`` points and the centre): the feasible one of least objective, else the one of least
violation. The optimum is the best *evaluated* point that meets every limit to :data:`FEASIBLE_TOL`;
a limit is active when its margin is below :data:`ACTIVE_TOL` (relative).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import minimize
from scipy.stats import qmc

from flexpin.analysis.cache import AnalysisCache
from flexpin.analysis.pipeline import analyze, arm_of
from flexpin.analysis.result import Result
from flexpin.base import interrupt
from flexpin.base.workers import stop_pool
from flexpin.errors import FlexpinError, Infeasible, StudyError, UsageError, nearest, one_line
from flexpin.study.parse import load_study, with_overrides
from flexpin.study.spec import Study
from flexpin.sweep import SCALAR_METRICS, Vary, check_varies, make_executor, scalar_metrics

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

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
    "parse_variable",
    "parse_limit",
    "design",
    "convergence_plot",
    "summary_lines",
    "progress_line",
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
_OBJECTIVES = {"mass": "flexible_mass_kg"}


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
            "metrics": _finite(self.metrics),
            "active_limits": list(self.active_limits),
            "active_bounds": list(self.active_bounds),
            "analyses": self.analyses,
            "message": self.message,
            "evaluations": [_finite(row) for row in self.evaluations],
        }

    def __repr__(self) -> str:
        point = ", ".join(f"{k}={v:.6g}" for k, v in self.optimum.items())
        return (
            f"Design({point}; {self.objective}={self.metrics.get(self.objective)}, analyses={self.analyses})"
        )


def _finite(row: Mapping[str, Any]) -> dict[str, Any]:
    """A row for the JSON file: a non-finite number (no arm frequency, an unstressed link) as null."""
    return {k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in row.items()}


def _metrics_of(result: Result, names: Sequence[str]) -> dict[str, float | None]:
    """The scalar metrics and the named per-link ones (``None`` where the result has none)."""
    out: dict[str, float | None] = dict(scalar_metrics(result))
    for name in names:
        if name.startswith("links."):
            link, _, item = name[len("links.") :].rpartition(".")
            value = (result.links or {}).get(link, {}).get(item)
            out[name] = None if value is None else float(value)
    return out


def _evaluate(
    study: Study, point: dict[str, float], names: Sequence[str], cache: AnalysisCache
) -> dict[str, Any]:
    """One design point's row: the values, the metrics, ``status`` (never raises for the point)."""
    row: dict[str, Any] = dict(point)
    try:
        row.update(_metrics_of(analyze(with_overrides(study, point), cache=cache), names))
        row["status"] = "ok"
    except FlexpinError as exc:
        row["status"] = f"error: {one_line(str(exc), 300)}"
    except Exception as exc:  # one point's bug must not end the search
        row["status"] = f"internal error: {type(exc).__name__}: {one_line(str(exc), 300)}"
    return row


def _evaluate_many(
    study: Study, points: list[dict[str, float]], names: Sequence[str]
) -> list[dict[str, Any]]:
    """Several points in one worker task, sharing a cache."""
    cache = AnalysisCache()
    return [_evaluate(study, p, names, cache) for p in points]


def _lookup(study: Study, key: str) -> Any:
    node: Any = study.raw
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _check_metric(name: str, flag: str, links: Sequence[str]) -> None:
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
class _Tube:
    """A tube section a variable changes: its diameter and wall, each a variable index or fixed."""

    table: str
    diameter: int | float
    wall: int | float


def _tubes(study: Study, variables: Sequence[Variable]) -> list[_Tube]:
    index = {v.key: k for k, v in enumerate(variables)}
    tables = {v.key.rpartition(".")[0] for v in variables}
    out = []
    for table in sorted(tables):
        if _lookup(study, f"{table}.shape") != "tube":
            continue
        parts: list[int | float] = []
        for item in ("outer_diameter_m", "wall_m"):
            key = f"{table}.{item}"
            parts.append(index[key] if key in index else float(_lookup(study, key)))
        if isinstance(parts[0], int) or isinstance(parts[1], int):
            out.append(_Tube(table, parts[0], parts[1]))
    return out


def _geometry(tubes: Sequence[_Tube], variables: Sequence[Variable], x: np.ndarray) -> list[float]:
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


def _check_geometry(tubes: Sequence[_Tube], variables: Sequence[Variable]) -> None:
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
                ok = ok or min(_geometry([tube], variables, x)) >= 0.0
        if not ok:
            raise UsageError(
                f"--var {tube.table}: no tube in the ranges has wall <= radius and D/t <= {MAX_D_OVER_T:g} "
                "(widen the outer_diameter_m or wall_m range)",
                key="--var",
            )


def _partner(study: Study, key: str, value: float) -> dict[str, float]:
    """For a tube's diameter or wall, the other one made compatible (the box's geometry is checked apart)."""
    table, _, item = key.rpartition(".")
    if _lookup(study, f"{table}.shape") != "tube" or item not in ("outer_diameter_m", "wall_m"):
        return {}
    if item == "wall_m":
        return {
            f"{table}.outer_diameter_m": max(float(_lookup(study, f"{table}.outer_diameter_m")), 2 * value)
        }
    return {f"{table}.wall_m": min(float(_lookup(study, f"{table}.wall_m")), value / 2)}


def _check_variables(study: Study, variables: Sequence[Variable]) -> None:
    if not 1 <= len(variables) <= MAX_VARIABLES:
        raise UsageError(
            f"--var: give 1 to {MAX_VARIABLES} design variables, got {len(variables)}", key="--var"
        )
    keys = [v.key for v in variables]
    if len(set(keys)) != len(keys):
        raise UsageError(f"--var names a key twice: {keys}", key="--var")
    try:
        check_varies(study, [Vary(v.key, (v.low, v.high)) for v in variables])
    except UsageError as exc:
        raise UsageError(str(exc).replace("--vary", "--var", 1), key="--var") from None
    for v in variables:
        current = _lookup(study, v.key)
        if isinstance(current, bool) or not isinstance(current, int | float):
            raise UsageError(
                f"--var {v.key}: not a numeric key of the study (its value: {current!r})", key="--var"
            )
        if isinstance(current, int):
            raise UsageError(
                f"--var {v.key}: the key takes integers; a design varies continuous keys", key="--var"
            )
        for bound in (v.low, v.high):
            try:
                with_overrides(study, {v.key: bound, **_partner(study, v.key, bound)})
            except StudyError as exc:
                raise UsageError(
                    f"--var {v.key}={v.low:g}:{v.high:g}: {one_line(str(exc), 200)}", key="--var"
                ) from None


class _Budget(Exception):
    """The evaluation budget is spent (ends the optimiser's loop)."""


class _Search:
    """The evaluations of one design run, memoised by point; batches run on the executor if any."""

    def __init__(
        self,
        study: Study,
        variables: Sequence[Variable],
        limits: Sequence[Limit],
        objective: str,
        executor: Executor | None,
        budget: int,
        progress: Callable[[int, dict[str, Any]], None] | None,
    ) -> None:
        self.study, self.variables, self.limits, self.objective = study, variables, limits, objective
        self.names = [lim.metric for lim in limits] + [objective]
        self.executor, self.budget, self.progress = executor, budget, progress
        self.rows: list[dict[str, Any]] = []
        self.memo: dict[tuple[float, ...], dict[str, Any]] = {}
        self.cache = AnalysisCache()
        self.scale = 1.0

    def point(self, x: np.ndarray) -> dict[str, float]:
        return {v.key: v.value(float(xi)) for v, xi in zip(self.variables, x, strict=True)}

    def rows_at(self, xs: Sequence[np.ndarray]) -> list[dict[str, Any]]:
        keys = [tuple(float(xi) for xi in np.clip(x, 0.0, 1.0)) for x in xs]
        todo = list(dict.fromkeys(k for k in keys if k not in self.memo))
        if len(self.rows) + len(todo) > self.budget:
            raise _Budget
        points = [self.point(np.array(k)) for k in todo]
        if self.executor is None or len(points) < 2:
            done = []
            for p in points:
                done.append(_evaluate(self.study, p, self.names, self.cache))
                interrupt.check()
        else:
            futures = [self.executor.submit(_evaluate_many, self.study, [p], self.names) for p in points]
            done = [f.result()[0] for f in futures]
            interrupt.check()
        for k, row in zip(todo, done, strict=True):
            row["objective"] = row.get(self.objective)
            margins = (
                [lim.margin(row.get(lim.metric)) for lim in self.limits] if row["status"] == "ok" else [-10.0]
            )
            row["max_violation"] = float(max(0.0, -min(margins, default=0.0)))
            self.memo[k] = row
            self.rows.append(row)
            if self.progress is not None:
                self.progress(len(self.rows), row)
        return [self.memo[k] for k in keys]

    def values(self, row: dict[str, Any]) -> np.ndarray:
        """``[f / f0, g_1, ..., g_m]`` of a row (a failed point: f0 and every limit violated)."""
        if row["status"] != "ok" or row.get(self.objective) is None:
            return np.array([1.0] + [-10.0] * len(self.limits))
        f = float(row[self.objective]) / self.scale
        return np.array([f] + [lim.margin(row.get(lim.metric)) for lim in self.limits])

    def at(self, x: np.ndarray) -> np.ndarray:
        return self.values(self.rows_at([x])[0])

    def gradient(self, x: np.ndarray) -> np.ndarray:
        """(1 + m, n) forward differences of :meth:`at` (backwards at the upper bound), one batch."""
        steps = []
        for i in range(len(x)):
            h = FD_STEP if x[i] + FD_STEP <= 1.0 else -FD_STEP
            e = np.array(x, dtype=float)
            e[i] = min(max(e[i] + h, 0.0), 1.0)
            steps.append((e, h))
        rows = self.rows_at([x] + [e for e, _ in steps])
        base = self.values(rows[0])
        return np.stack(
            [(self.values(r) - base) / h for r, (_, h) in zip(rows[1:], steps, strict=True)], axis=1
        )


def _sample(n: int) -> list[np.ndarray]:
    if n == 1:
        return [np.array([v]) for v in np.linspace(0.0, 1.0, 5)]
    points = qmc.LatinHypercube(d=n, seed=0).random(4 * n)
    return [np.full(n, 0.5)] + [np.asarray(p, dtype=float) for p in points]


def design(
    study: Study | str | None,
    variables: Sequence[Variable | str],
    limits: Sequence[Limit | str],
    objective: str = "mass",
    overrides: Mapping[str, Any] | None = None,
    workers: int = 1,
    max_analyses: int = 200,
    progress: Callable[[int, dict[str, Any]], None] | None = None,
) -> Design:
    """The design of least objective in the variables' box that meets every limit (SLSQP, see above).

    Args:
        study: A loaded study, its file, or ``None`` for the embedded seed circle.
        variables: ``Variable`` or ``"KEY=LO:HI"`` (1 to :data:`MAX_VARIABLES` continuous study keys).
        limits: ``Limit`` or ``"METRIC<=VALUE"`` / ``"METRIC>=VALUE"``; a metric of the sweep
            (:data:`flexpin.sweep.SCALAR_METRICS`) or ``links.NAME.FIELD`` (:data:`LINK_METRICS`).
        objective: ``"mass"`` (the flexible mass [kg]) or a metric to minimise.
        overrides: Fixed overrides (as ``--set``).
        workers: Processes for the batches of analyses (1: in this process, sharing one cache).
        max_analyses: Most analyses to run (the search stops there and keeps its best point).
        progress: Called after each analysis with its number and row.

    Returns:
        The optimum, its metrics, the active limits and bounds, every evaluated point.

    Raises:
        UsageError: A bad variable, limit, metric, objective or geometric range, before any analysis.
        Infeasible: No evaluated point meets every limit (names the limit and its best value).
    """
    base = study if isinstance(study, Study) else load_study(study)
    if overrides:
        base = with_overrides(base, dict(overrides))
    vars_ = tuple(v if isinstance(v, Variable) else parse_variable(v) for v in variables)
    lims = tuple(lim if isinstance(lim, Limit) else parse_limit(lim) for lim in limits)
    if not isinstance(max_analyses, int) or max_analyses < 2:
        raise UsageError(
            f"max_analyses must be a whole number >= 2, got {max_analyses!r}", key="max_analyses"
        )
    _check_variables(base, vars_)
    links = [b.name for b in arm_of(base).beams]
    name = _OBJECTIVES.get(objective, objective)
    _check_metric(name, "--objective", links)
    for lim in lims:
        _check_metric(lim.metric, "--limit", links)
    tubes = _tubes(base, vars_)
    _check_geometry(tubes, vars_)
    executor, closer = make_executor(workers, None) if workers != 1 else (None, None)
    search = _Search(base, vars_, lims, name, executor, max_analyses, progress)
    try:
        message = _optimise(search, tubes)
    except BaseException:
        if executor is not None:
            stop_pool(executor)
        raise
    finally:
        if closer is not None:
            closer.shutdown()
    return _outcome(search, message)


def _optimise(search: _Search, tubes: Sequence[_Tube]) -> str:
    """Sample the box, start SLSQP from the best sample, return its message."""
    n = len(search.variables)
    sample = [x for x in _sample(n) if min(_geometry(tubes, search.variables, x), default=0.0) >= 0.0]
    rows = search.rows_at(sample)
    _check_missing(search, rows)
    ok = [r for r in rows if r["status"] == "ok"]
    feasible = [
        (r["objective"], k) for k, r in enumerate(rows) if r["status"] == "ok" and r["max_violation"] == 0.0
    ]
    if feasible:
        start = sample[min(feasible)[1]]
    else:
        start = sample[min(range(len(rows)), key=lambda k: rows[k]["max_violation"])]
    search.scale = abs(float(search.memo[tuple(float(v) for v in start)]["objective"] or 1.0)) if ok else 1.0
    search.scale = search.scale or 1.0
    cons: list[dict[str, Any]] = [
        {
            "type": "ineq",
            "fun": lambda x, j=j: search.at(x)[1 + j],
            "jac": lambda x, j=j: search.gradient(x)[1 + j],
        }
        for j in range(len(search.limits))
    ]
    if tubes:
        cons.append({"type": "ineq", "fun": lambda x: np.array(_geometry(tubes, search.variables, x))})
    try:
        out = minimize(
            lambda x: float(search.at(x)[0]),
            start,
            jac=lambda x: search.gradient(x)[0],
            method="SLSQP",
            bounds=[(0.0, 1.0)] * n,
            constraints=cons,
            options={"maxiter": 50, "ftol": 1e-7},
        )
    except _Budget:
        return f"stopped after {len(search.rows)} analyses (the budget)"
    return str(out.message)


def _check_missing(search: _Search, rows: Sequence[dict[str, Any]]) -> None:
    """A limit on a metric the analysis does not give (a safety factor without a yield strength)."""
    ok = [r for r in rows if r["status"] == "ok"]
    for lim in search.limits:
        if ok and all(r.get(lim.metric) is None for r in ok):
            raise UsageError(
                f"--limit {lim.text}: the analysis gives no {lim.metric} (a safety factor needs "
                "material.yield_strength_pa)",
                key="--limit",
            )


def _outcome(search: _Search, message: str) -> Design:
    rows = search.rows
    good = [r for r in rows if r["status"] == "ok" and r["max_violation"] <= FEASIBLE_TOL]
    if not good:
        _infeasible(search)
    best = min(good, key=lambda r: float(r["objective"]))
    optimum = {v.key: float(best[v.key]) for v in search.variables}
    metrics = {k: best.get(k) for k in (*SCALAR_METRICS, *dict.fromkeys(search.names)) if k in best}
    active = tuple(lim.text for lim in search.limits if lim.margin(best.get(lim.metric)) <= ACTIVE_TOL)
    bounds = []
    for v in search.variables:
        x = (optimum[v.key] - v.low) / (v.high - v.low)
        if x <= ACTIVE_TOL or x >= 1.0 - ACTIVE_TOL:
            bounds.append(f"{v.key}={'low' if x <= ACTIVE_TOL else 'high'}")
    return Design(
        tuple(search.variables),
        tuple(search.limits),
        search.objective,
        optimum,
        metrics,
        active,
        tuple(bounds),
        tuple(rows),
        len(rows),
        "SLSQP",
        message,
    )


def _infeasible(search: _Search) -> None:
    ok = [r for r in search.rows if r["status"] == "ok"]
    if not ok:
        first = search.rows[0]
        raise Infeasible(
            f"every one of the {len(search.rows)} designs failed to analyse; the first: {first['status']}",
            key=search.limits[0].text if search.limits else "--var",
            best=math.nan,
        )
    row = min(ok, key=lambda r: r["max_violation"])
    lim = min(search.limits, key=lambda lim: lim.margin(row.get(lim.metric)))
    best = row.get(lim.metric)
    values = [float(r[lim.metric]) for r in ok if r.get(lim.metric) is not None]
    if values:
        best = min(values) if lim.op == "<=" else max(values)
    point = ", ".join(f"{v.key}={row[v.key]:.4g}" for v in search.variables)
    raise Infeasible(
        f"--limit {lim.text}: no design in the box meets it; the best {lim.metric} found is {best:.4g} "
        f"(least violation at {point}, {len(search.rows)} analyses); widen a --var range or relax the limit",
        key=lim.text,
        best=float(best) if best is not None else math.nan,
    )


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
