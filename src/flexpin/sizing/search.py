"""The design search: a coarse sample of the box, then SLSQP with forward-difference gradients."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from typing import Any

import numpy as np
from scipy.optimize import minimize
from scipy.stats import qmc

from flexpin.analysis.cache import AnalysisCache
from flexpin.analysis.pipeline import analyze, arm_of
from flexpin.analysis.result import Result
from flexpin.base import interrupt
from flexpin.base.workers import stop_pool
from flexpin.errors import FlexpinError, Infeasible, UsageError, one_line
from flexpin.sizing.checks import (
    Tube,
    check_geometry,
    check_metric,
    check_variables,
    geometry_margins,
    tubes_of,
)
from flexpin.sizing.spec import (
    ACTIVE_TOL,
    FD_STEP,
    FEASIBLE_TOL,
    MAX_D_OVER_T,
    OBJECTIVES,
    Design,
    Limit,
    Variable,
    parse_limit,
    parse_variable,
)
from flexpin.study.parse import load_study, with_overrides
from flexpin.study.spec import Study
from flexpin.sweep import SCALAR_METRICS, make_executor, scalar_metrics

__all__ = ["design"]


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


def _collect(future: Any, point: dict[str, float]) -> dict[str, Any]:
    """A worker's row; a worker that died records that in its point."""
    try:
        row: dict[str, Any] = future.result()[0]
    except Exception as exc:
        interrupt.check()  # a worker killed by the user's signal: the parent's own signal decides
        row = {**point, "status": f"internal error: {type(exc).__name__}: {one_line(str(exc), 300)}"}
    interrupt.check()
    return row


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
        self.tubes: Sequence[Tube] = ()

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
            done = [_collect(f, p) for f, p in zip(futures, points, strict=True)]
        for k, row in zip(todo, done, strict=True):
            for name in (*SCALAR_METRICS, *self.names):
                row.setdefault(name, None)  # a failed point: its metrics null, as in a sweep
            row["objective"] = row.get(self.objective)
            margins = (
                [lim.margin(row.get(lim.metric)) for lim in self.limits] if row["status"] == "ok" else [-10.0]
            )
            margins += geometry_margins(self.tubes, self.variables, np.array(k))
            row["max_violation"] = float(max(0.0, -min(margins, default=0.0)))
            self.memo[k] = row
            self.rows.append(row)
            if self.progress is not None:
                self.progress(len(self.rows), row)
        return [self.memo[k] for k in keys]

    def values(self, row: dict[str, Any]) -> np.ndarray:
        """``[f / f0, g_1, ..., g_m]`` of a row (a failed point: f0 and every limit violated)."""
        objective = row.get(self.objective) if row["status"] == "ok" else None
        if objective is None or not math.isfinite(objective):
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


def _sane(x: np.ndarray, tubes: Sequence[Tube], variables: Sequence[Variable]) -> np.ndarray:
    """``x``, or the nearest point of the box whose tubes meet the geometric limits (no analysis)."""
    if min(geometry_margins(tubes, variables, x), default=0.0) >= 0.0:
        return x
    out = minimize(
        lambda y: float(np.sum((y - x) ** 2)),
        x,
        jac=lambda y: 2.0 * (y - x),
        method="SLSQP",
        bounds=[(0.0, 1.0)] * len(x),
        constraints=[{"type": "ineq", "fun": lambda y: np.array(geometry_margins(tubes, variables, y))}],
    )
    return np.clip(np.asarray(out.x, dtype=float), 0.0, 1.0)


def _sample(n: int) -> list[np.ndarray]:
    """The coarse sample of the unit box: 5 points on a line, or the centre and a Latin hypercube."""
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
    variables = [variables] if isinstance(variables, str | Variable) else variables
    limits = [limits] if isinstance(limits, str | Limit) else limits
    vars_ = tuple(v if isinstance(v, Variable) else parse_variable(v) for v in variables)
    lims = tuple(lim if isinstance(lim, Limit) else parse_limit(lim) for lim in limits)
    if not isinstance(max_analyses, int) or max_analyses < 2:
        raise UsageError(
            f"--max-analyses (max_analyses) must be a whole number >= 2, got {max_analyses!r}",
            key="max_analyses",
        )
    check_variables(base, vars_)
    links = [b.name for b in arm_of(base).beams]
    name = OBJECTIVES.get(objective, objective)
    check_metric(name, "--objective", links)
    for lim in lims:
        check_metric(lim.metric, "--limit", links)
    tubes = tubes_of(base, vars_)
    check_geometry(tubes, vars_)
    executor, closer = make_executor(workers, None) if workers != 1 else (None, None)
    search = _Search(base, vars_, lims, name, executor, max_analyses, progress)
    search.tubes = tubes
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


def _optimise(search: _Search, tubes: Sequence[Tube]) -> str:
    """Sample the box, start SLSQP from the best sample, return its message."""
    n = len(search.variables)
    sample = [_sane(x, tubes, search.variables) for x in _sample(n)][: max(1, search.budget - 1)]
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
        cons.append({"type": "ineq", "fun": lambda x: np.array(geometry_margins(tubes, search.variables, x))})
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
    active = [lim.text for lim in search.limits if lim.margin(best.get(lim.metric)) <= ACTIVE_TOL]
    x_best = np.array([(optimum[v.key] - v.low) / (v.high - v.low) for v in search.variables])
    for tube in search.tubes:  # the geometric limits, as written in docs/sizing.md
        wall, slender = geometry_margins([tube], search.variables, x_best)
        active += [f"{tube.table}.wall_m<=D/2"] if wall <= ACTIVE_TOL else []
        active += [f"{tube.table}: D/t<={MAX_D_OVER_T:g}"] if slender <= ACTIVE_TOL else []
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
        tuple(active),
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
