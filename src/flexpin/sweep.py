"""Parameter sweeps: run a study over a grid of values of one or more study keys.

``--vary KEY=START:STOP:COUNT`` gives COUNT equally spaced values from START to STOP (integers stay
integers when the step is whole); several ``--vary`` span the full grid. The study is read once: each
point is one :func:`flexpin.analyze` of that snapshot with the point's values as overrides
(:func:`flexpin.study.with_overrides`), so editing the files during the sweep changes nothing. Points
run in chunks of neighbours, each chunk with its own :class:`~flexpin.analysis.AnalysisCache` (a sweep
over sections re-sections one arm and reuses the IK). A failing point is recorded with its parameters
and message (``status``) and the others are kept.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexpin.analysis.cache import AnalysisCache
from flexpin.analysis.pipeline import analyze
from flexpin.analysis.result import Result
from flexpin.base.heap import retain_freed_memory
from flexpin.errors import FlexpinError, UsageError
from flexpin.study.parse import load_study, with_overrides
from flexpin.study.spec import Study

__all__ = [
    "Vary",
    "parse_vary",
    "grid",
    "run_point",
    "run_sweep",
    "make_executor",
    "SCALAR_METRICS",
    "sweep_csv",
]

SCALAR_METRICS = (
    "max_abs_deviation_m",
    "rms_deviation_m",
    "equilibrium_residual",
    "first_arm_frequency_hz",
    "max_stress_pa",
    "peak_torque_nm",
)


@dataclass(frozen=True)
class Vary:
    """One varied key and its values."""

    key: str
    values: tuple[Any, ...]


def _number(text: str, where: str) -> float | int:
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        raise UsageError(f"--vary {where}: {text!r} is not a number", key=where) from None
    if not math.isfinite(value):
        raise UsageError(f"--vary {where}: {text!r} is not finite", key=where)
    return value


def parse_vary(text: str) -> Vary:
    """Parse ``KEY=START:STOP:COUNT``.

    Raises:
        UsageError: Missing ``=``, not three numbers, COUNT < 1, START > STOP, or COUNT = 1 with
            START != STOP (an empty or inverted range).
    """
    key, sep, spec = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise UsageError(f"--vary {text!r}: expected KEY=START:STOP:COUNT", key=key or None)
    parts = spec.split(":")
    if len(parts) != 3:
        raise UsageError(f"--vary {key}: expected START:STOP:COUNT, got {spec!r}", key=key)
    start, stop = _number(parts[0], key), _number(parts[1], key)
    count = _number(parts[2], key)
    if not isinstance(count, int) or count < 1:
        raise UsageError(f"--vary {key}: COUNT must be a whole number >= 1, got {parts[2]!r}", key=key)
    if start > stop:
        raise UsageError(f"--vary {key}: inverted range {start} > {stop} (give START <= STOP)", key=key)
    if count > 1 and start == stop:
        raise UsageError(f"--vary {key}: empty range {start}:{stop} with {count} points", key=key)
    if count == 1:
        return Vary(key, (start,))
    step = (stop - start) / (count - 1)
    if isinstance(start, int) and isinstance(stop, int) and float(step).is_integer():
        return Vary(key, tuple(int(start + k * step) for k in range(count)))
    return Vary(key, tuple(float(v) for v in np.linspace(float(start), float(stop), count)))


def grid(varies: Sequence[Vary]) -> list[dict[str, Any]]:
    """All combinations of the varied values, the last key varying fastest."""
    keys = [v.key for v in varies]
    if len(set(keys)) != len(keys):
        raise UsageError(f"--vary names a key twice: {keys}")
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*(v.values for v in varies))]


def _metrics(result: Result) -> dict[str, float]:
    links = result.links or {}
    freqs = result.arm_frequencies_hz if result.arm_frequencies_hz is not None else [float("nan")]
    return {
        "max_abs_deviation_m": float(result.max_abs_deviation_m or 0.0),
        "rms_deviation_m": float(result.rms_deviation_m or 0.0),
        "equilibrium_residual": result.equilibrium_residual,
        "first_arm_frequency_hz": float(freqs[0]),
        "max_stress_pa": max((link["max_stress_pa"] for link in links.values()), default=0.0),
        "peak_torque_nm": float(np.max(np.abs(result.tau_nm))),
    }


def run_point(study: Study, point: dict[str, Any], cache: AnalysisCache | None = None) -> dict[str, Any]:
    """Analyse one grid point; never raises for a user error (it becomes the point's ``status``).

    Args:
        study: The sweep's study (its snapshot; the point's values are applied as overrides).
        point: Dotted keys to values.
        cache: Reuse across the points of a chunk.
    """
    row: dict[str, Any] = dict(point)
    try:
        row.update(_metrics(analyze(with_overrides(study, point), cache=cache)))
        row["status"] = "ok"
    except FlexpinError as exc:
        row.update({name: None for name in SCALAR_METRICS})
        row["status"] = f"error: {exc}"
    return row


def run_points(study: Study, points: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Several neighbouring grid points in one task, sharing one :class:`AnalysisCache`."""
    cache = AnalysisCache()
    return [run_point(study, p, cache) for p in points]


def make_executor(workers: int | None = None, scheduler: str | None = None) -> tuple[Executor | None, Any]:
    """The executor a sweep runs on: in-process, a local process pool, or Dask distributed.

    Args:
        workers: Processes of the local pool (``None``: all cores; 1: in this process, no pool).
        scheduler: A Dask scheduler address (``tcp://host:8786``), or ``"local"`` to start a
            ``LocalCluster`` of ``workers`` processes; needs the ``flexpin[dask]`` extra.

    Returns:
        ``(executor, closer)``: the executor (``None`` = in this process) and what to close afterwards.

    Raises:
        UsageError: Dask requested but not installed, or no scheduler at the address.
    """
    n = (os.cpu_count() or 1) if workers is None else int(workers)
    if n < 1:
        raise UsageError(f"--workers must be >= 1, got {workers}", key="workers")
    if scheduler is None:
        if n == 1:
            return None, None
        # the pool's processes are flexpin's own: they keep the memory their analyses free
        pool = ProcessPoolExecutor(max_workers=n, initializer=retain_freed_memory)
        return pool, pool
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise UsageError(
            "--scheduler needs Dask: pip install 'flexpin[dask]' (dask[distributed])", key="scheduler"
        ) from None
    try:
        if scheduler == "local":
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
            client = Client(cluster)
            closer: Any = _Closers(client, cluster)
            client.run(retain_freed_memory)  # the cluster's workers are flexpin's own too
        else:
            client = Client(scheduler, timeout="10s")
            closer = client
    except OSError as exc:
        raise UsageError(
            f"--scheduler {scheduler!r}: cannot reach the Dask scheduler ({exc})", key="scheduler"
        ) from None
    return client.get_executor(), closer


class _Closers:
    def __init__(self, *items: Any) -> None:
        self.items = items

    def close(self) -> None:
        for item in self.items:
            item.close()

    def shutdown(self) -> None:
        self.close()


def _chunks(points: list[dict[str, Any]], workers: int) -> list[list[dict[str, Any]]]:
    """Contiguous chunks, a few per worker: neighbouring points share rigid stages."""
    size = max(1, math.ceil(len(points) / (4 * max(workers, 1))))
    return [points[k : k + size] for k in range(0, len(points), size)]


def run_sweep(
    study: Study | str | os.PathLike[str] | None,
    varies: Sequence[Vary],
    overrides: dict[str, Any] | None = None,
    workers: int = 1,
    executor: Executor | None = None,
    progress: Callable[[Iterable[Any], int], Iterable[Any]] | None = None,
) -> dict[str, Any]:
    """Run the grid and return the sweep file's content (schema ``flexpin.sweep/1``).

    Args:
        study: A loaded study, or its file (read once here), or ``None`` for the embedded seed circle.
        varies: The varied keys.
        overrides: Fixed overrides applied to every point (as ``--set``).
        workers: Processes of the default local pool (1 = in this process).
        executor: A ``concurrent.futures.Executor`` to use instead (e.g. a Dask client's).
        progress: Wraps the stream of finished points, e.g. ``lambda it, n: tqdm(it, total=n)``.

    Returns:
        ``{"schema", "study", "varied", "runs"}``; ``runs`` in grid order.
    """
    base = study if isinstance(study, Study) else load_study(study)
    if overrides:
        base = with_overrides(base, overrides)  # fails early on a bad study, before any point runs
    points = grid(varies)
    wrap = progress or (lambda it, n: it)
    closer = None
    if executor is None and workers > 1:
        executor, closer = make_executor(workers)
    try:
        if executor is None:
            cache = AnalysisCache()
            runs = list(wrap((run_point(base, p, cache) for p in points), len(points)))
        else:
            chunks = _chunks(points, workers if closer is not None else 8)
            futures = [executor.submit(run_points, base, chunk) for chunk in chunks]
            runs = [row for rows in wrap((f.result() for f in futures), len(futures)) for row in rows]
    finally:
        if closer is not None:
            closer.shutdown()
    return {
        "schema": "flexpin.sweep/1",
        "study": None if study is None or base.path is None else str(base.path),
        "varied": [v.key for v in varies],
        "runs": runs,
    }


def sweep_csv(sweep: dict[str, Any]) -> str:
    """The runs of a sweep as CSV text: varied keys, metrics, status."""
    cols = list(sweep["varied"]) + list(SCALAR_METRICS) + ["status"]
    lines = [",".join(cols)]
    for row in sweep["runs"]:
        cells = []
        for c in cols:
            v = row.get(c)
            text = "" if v is None else (repr(v) if isinstance(v, float) else str(v))
            cells.append('"' + text.replace('"', '""') + '"' if ("," in text or '"' in text) else text)
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"
