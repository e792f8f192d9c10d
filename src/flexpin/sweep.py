"""Parameter sweeps: run a study over a grid of values of one or more study keys.

``--vary KEY=START:STOP:COUNT`` gives COUNT equally spaced values from START to STOP; several
``--vary`` span the full grid (at most :data:`MAX_POINTS` points, refused before anything is built).
Before any point runs, every varied key is checked against the study (a misspelt key fails at once,
with the nearest valid key) and a key whose value is an integer takes whole values only. The study is
read once: each point is one :func:`flexpin.analyze` of that snapshot with the point's values as
overrides (:func:`flexpin.study.with_overrides`), so editing the files during the sweep changes
nothing; the sweep file records the snapshot's content digest. Points run in chunks of neighbours, each
chunk with its own :class:`~flexpin.analysis.AnalysisCache`. A failing point, a user error or an
internal one, is recorded with its parameters and message (``status``) and the others are kept. Worker
processes stop with their parent (:mod:`flexpin.base.workers`).
"""

from __future__ import annotations

import hashlib
import itertools
import math
import os
import re
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Executor
from contextlib import contextmanager
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from flexpin.analysis.cache import AnalysisCache
from flexpin.analysis.limits import estimate_bytes, free_dofs, memory_limit_bytes
from flexpin.analysis.pipeline import analyze, arm_of
from flexpin.analysis.result import Result
from flexpin.base import interrupt
from flexpin.base.heap import retain_freed_memory
from flexpin.base.workers import process_pool, stop_pool
from flexpin.errors import FlexpinError, StudyError, UsageError, one_line
from flexpin.study.parse import load_study, with_overrides
from flexpin.study.spec import Study

__all__ = [
    "Vary",
    "MAX_POINTS",
    "ROW_BYTES",
    "parse_vary",
    "grid_size",
    "grid",
    "check_varies",
    "run_point",
    "run_sweep",
    "make_executor",
    "executor_in_use",
    "SCALAR_METRICS",
    "scalar_metrics",
    "sweep_csv",
]

SCALAR_METRICS = (
    "max_abs_deflection_m",
    "max_abs_deviation_m",
    "rms_deviation_m",
    "equilibrium_residual",
    "first_arm_frequency_hz",
    "max_stress_pa",
    "peak_torque_nm",
    "flexible_mass_kg",
    "warning_count",
)

#: Largest grid a sweep runs (the product of the COUNTs).
MAX_POINTS = 1_000_000
#: Memory planned per grid point for its values, its row of results and its share of the files [bytes].
ROW_BYTES = 4096


@dataclass(frozen=True)
class Vary:
    """One varied key and its values."""

    key: str
    values: tuple[Any, ...]


def _number(text: str, where: str) -> float | int:
    """A START, STOP or COUNT: an int when written as one, else a finite float."""
    text = text.strip()
    if re.fullmatch(r"[+-]?\d+", text) and len(text) <= 30:
        value: float | int = int(text)
        if math.isfinite(float(value)):
            return value
    try:
        number = float(text)
    except ValueError:
        raise UsageError(f"--vary {where}: {text[:40]!r} is not a number", key=where) from None
    if not math.isfinite(number):
        raise UsageError(f"--vary {where}: {text[:40]!r} is not a finite number", key=where)
    return number


def parse_vary(text: str) -> Vary:
    """Parse ``KEY=START:STOP:COUNT``.

    Raises:
        UsageError: Missing ``=``, not three numbers, COUNT not a whole number in 1 .. MAX_POINTS,
            START > STOP, or COUNT > 1 with START = STOP (an empty or inverted range).
    """
    key, sep, spec = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise UsageError(f"--vary {text[:80]!r}: expected KEY=START:STOP:COUNT", key=key or None)
    parts = spec.split(":")
    if len(parts) != 3:
        raise UsageError(f"--vary {key}: expected START:STOP:COUNT, got {spec[:80]!r}", key=key)
    start, stop = _number(parts[0], key), _number(parts[1], key)
    count_text = parts[2].strip()
    if not re.fullmatch(r"\+?\d+", count_text) or int(count_text[:12]) < 1:
        raise UsageError(f"--vary {key}: COUNT must be a whole number >= 1, got {count_text[:40]!r}", key=key)
    if len(count_text) > 9 or int(count_text) > MAX_POINTS:
        raise UsageError(
            f"--vary {key}: COUNT {count_text[:40]} is more than the {MAX_POINTS} points a sweep may have",
            key=key,
        )
    count = int(count_text)
    if start > stop:
        raise UsageError(f"--vary {key}: inverted range {start} > {stop} (give START <= STOP)", key=key)
    if count > 1 and start == stop:
        raise UsageError(f"--vary {key}: empty range {start}:{stop} with {count} points", key=key)
    if count == 1:
        return Vary(key, (start,))
    if isinstance(start, int) and isinstance(stop, int) and (stop - start) % (count - 1) == 0:
        step = (stop - start) // (count - 1)
        return Vary(key, tuple(start + k * step for k in range(count)))
    return Vary(key, tuple(float(v) for v in np.linspace(float(start), float(stop), count)))


def grid_size(varies: Sequence[Vary]) -> int:
    """The number of grid points (the product of the value counts), checked against MAX_POINTS.

    Raises:
        UsageError: A key is named twice, or the grid has more than :data:`MAX_POINTS` points.
    """
    keys = [v.key for v in varies]
    if len(set(keys)) != len(keys):
        raise UsageError(f"--vary names a key twice: {keys}")
    size = math.prod(len(v.values) for v in varies)
    if size > MAX_POINTS:
        counts = " x ".join(f"{len(v.values)} ({v.key})" for v in varies)
        raise UsageError(
            f"--vary: the grid {counts} has {size} points, more than the {MAX_POINTS} a sweep may have; "
            "reduce a COUNT",
            key=varies[0].key,
        )
    return size


def grid(varies: Sequence[Vary]) -> list[dict[str, Any]]:
    """All combinations of the varied values, the last key varying fastest (size checked first)."""
    grid_size(varies)
    keys = [v.key for v in varies]
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*(v.values for v in varies))]


def _whole(vary: Vary) -> Vary:
    """The values of an integer key as ints; refused when a step is not whole."""
    values = vary.values
    if all(float(v).is_integer() for v in values):
        return replace(vary, values=tuple(int(v) for v in values))
    span = values[-1] - values[0]
    counts = [c for c in range(2, 10_000) if float(span / (c - 1)).is_integer()][:8]
    hint = f" (e.g. COUNT {', '.join(map(str, counts))})" if counts and float(span).is_integer() else ""
    shown = ", ".join(f"{v:g}" for v in values[:4]) + (", ..." if len(values) > 4 else "")
    raise UsageError(
        f"--vary {vary.key}: the key takes integers, but the range gives {shown}; choose START, STOP and "
        f"COUNT so that every step is whole{hint}",
        key=vary.key,
    )


#: Words of a study error about the key itself (not about its value).
_KEY_WORDS = ("unknown study key", "cannot set", "is not a key", "did you mean")


def check_varies(study: Study, varies: Sequence[Vary]) -> list[Vary]:
    """Check each varied key against the study before any point runs; integer keys get int values.

    Args:
        study: The sweep's study (with its fixed overrides).
        varies: The varied keys.

    Returns:
        The varies, the values of integer keys as ints.

    Raises:
        UsageError: An unknown key (with the nearest valid one), or a non-whole step for an integer key.
    """
    out = []
    for vary in varies:
        if study.value(vary.key) is None:  # not a key with a value: an optional one, or a typo
            try:
                with_overrides(study, {vary.key: vary.values[0]})
            except StudyError as exc:
                text = re.sub(r" \(from --set [^()]*\)$", "", str(exc))
                if any(word in text for word in _KEY_WORDS):
                    raise UsageError(f"--vary {vary.key}: {text}", key=vary.key) from None
        current = study.value(vary.key)
        is_int = isinstance(current, int) and not isinstance(current, bool)
        out.append(_whole(vary) if is_int else vary)
    return out


def scalar_metrics(result: Result) -> dict[str, float | int]:
    """The :data:`SCALAR_METRICS` of one result (a rigid-only field counts 0, no arm frequency NaN)."""
    links = result.links or {}
    freqs = result.arm_frequencies_hz if result.arm_frequencies_hz is not None else [float("nan")]
    return {
        "max_abs_deflection_m": float(result.max_abs_deflection_m or 0.0),
        "max_abs_deviation_m": float(result.max_abs_deviation_m or 0.0),
        "rms_deviation_m": float(result.rms_deviation_m or 0.0),
        "equilibrium_residual": result.equilibrium_residual,
        "first_arm_frequency_hz": float(freqs[0]),
        "max_stress_pa": max((link["max_stress_pa"] for link in links.values()), default=0.0),
        "peak_torque_nm": float(np.max(np.abs(result.tau_nm))),
        "flexible_mass_kg": float(sum(link["mass_kg"] for link in links.values())),
        "warning_count": len(result.warnings),
    }


def _failed(point: dict[str, Any], status: str) -> dict[str, Any]:
    row: dict[str, Any] = dict(point)
    row.update({name: None for name in SCALAR_METRICS})
    row["status"] = status
    return row


def run_point(study: Study, point: dict[str, Any], cache: AnalysisCache | None = None) -> dict[str, Any]:
    """Analyse one grid point; never raises for a failing point (it becomes the point's ``status``).

    Args:
        study: The sweep's study (its snapshot; the point's values are applied as overrides).
        point: Dotted keys to values.
        cache: Reuse across the points of a chunk.

    Returns:
        The point's values, its metrics and ``status``: ``"ok"``, ``"error: MESSAGE"`` (a user error) or
        ``"internal error: TYPE: MESSAGE"`` (a bug, or a resource the machine lacks).
    """
    row: dict[str, Any] = dict(point)
    try:
        row.update(scalar_metrics(analyze(with_overrides(study, point), cache=cache)))
        row["status"] = "ok"
    except FlexpinError as exc:
        return _failed(point, f"error: {one_line(str(exc), 300)}")
    except Exception as exc:  # one point's bug must not end the others
        return _failed(point, f"internal error: {type(exc).__name__}: {one_line(str(exc), 300)}")
    return row


def run_points(study: Study, points: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Several neighbouring grid points in one task, sharing one :class:`AnalysisCache`."""
    cache = AnalysisCache()
    return [run_point(study, p, cache) for p in points]


_ADDRESS = re.compile(r"(?:(tcp|tls|ucx|inproc|ws|wss)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})")


def _check_address(scheduler: str) -> None:
    """Refuse a Dask scheduler address that is not ``local`` or ``[PROTOCOL://]HOST:PORT``."""
    match = _ADDRESS.fullmatch(scheduler.strip())
    if match is None or not 0 < int(match.group(3)) < 65536:
        raise UsageError(
            f"--scheduler {scheduler[:80]!r}: give 'local' or a Dask scheduler address "
            "[PROTOCOL://]HOST:PORT with a port in 1..65535, e.g. tcp://127.0.0.1:8786",
            key="scheduler",
        )


def make_executor(workers: int | None = None, scheduler: str | None = None) -> tuple[Executor | None, Any]:
    """The executor a sweep runs on: in-process, a local process pool, or Dask distributed.

    Args:
        workers: Processes of the local pool (``None``: all cores; 1: in this process, no pool).
        scheduler: A Dask scheduler address (``tcp://host:8786``), or ``"local"`` to start a
            ``LocalCluster`` of ``workers`` processes; needs the ``flexpin[dask]`` extra.

    Returns:
        ``(executor, closer)``: the executor (``None`` = in this process) and what to close afterwards.

    Raises:
        UsageError: A worker count below 1, a malformed scheduler address, Dask requested but not
            installed, or no scheduler at the address.
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int | np.integer)):
        raise UsageError(f"--workers must be a whole number >= 1, got {workers!r}", key="workers")
    n = (os.cpu_count() or 1) if workers is None else int(workers)
    if n < 1:
        raise UsageError(f"--workers must be >= 1, got {workers}", key="workers")
    if scheduler is None:
        if n == 1:
            return None, None
        # the pool's processes are flexpin's own: they keep the memory their analyses free
        pool = process_pool(n, retain_freed_memory)
        return pool, pool
    if not isinstance(scheduler, str):
        raise UsageError(f"--scheduler must be an address, got {scheduler!r}", key="scheduler")
    if scheduler != "local":
        _check_address(scheduler)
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
            client = Client(scheduler.strip(), timeout="10s")
            closer = client
    except (OSError, ValueError, TypeError) as exc:
        raise UsageError(
            f"--scheduler {scheduler[:80]!r}: cannot reach the Dask scheduler ({one_line(str(exc), 200)})",
            key="scheduler",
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


@contextmanager
def executor_in_use(
    executor: Executor | None, make: bool, workers: int | None = None, scheduler: str | None = None
) -> Iterator[tuple[Executor | None, bool]]:
    """The executor to run on, and whether it was made here: the one given, or one of make_executor.

    ``make``: make one when none is given (``workers``, ``scheduler`` as :func:`make_executor`). A pool
    made here is stopped at once on an error or a signal (its workers first, so
    that Ctrl-C ends the run) and shut down at the end; a given executor is the caller's to close.
    """
    closer = None
    if executor is None and make:
        executor, closer = make_executor(workers, scheduler)
    try:
        yield executor, closer is not None
    except BaseException:
        if executor is not None and closer is not None:
            stop_pool(executor)
        raise
    finally:
        if closer is not None:
            closer.shutdown()


def _chunks(points: list[dict[str, Any]], workers: int) -> list[list[dict[str, Any]]]:
    """Contiguous chunks, a few per worker: neighbouring points share rigid stages."""
    size = max(1, math.ceil(len(points) / (4 * max(workers, 1))))
    return [points[k : k + size] for k in range(0, len(points), size)]


def _check_memory(base: Study, varies: Sequence[Vary], size: int, workers: int) -> None:
    """Refuse a sweep whose rows, or whose analyses running side by side, would not fit in memory.

    The analyses are estimated at the grid's corner of largest values (the solver stacks of
    :mod:`flexpin.analysis.limits`, at the output samples or ``analysis.steps_per_period``), times the
    workers running at once; a corner that is not a valid study is left to its points.
    """
    limit = memory_limit_bytes()
    if limit is None:
        return
    rows = size * ROW_BYTES
    if rows > limit:
        raise UsageError(
            f"--vary: the {size} points' results would need about {rows / 2**30:.3g} GiB but the limit is "
            f"{limit / 2**30:.3g} GiB; reduce a COUNT of {', '.join(v.key for v in varies)}",
            key=varies[0].key,
        )
    if workers <= 1:
        return  # one analysis at a time: each checks itself
    corner = {v.key: max(v.values) for v in varies}
    try:
        study = with_overrides(base, corner)
        arm = arm_of(study)
    except FlexpinError:
        return
    samples = study.analysis.steps_per_period or study.trajectory.samples
    need = estimate_bytes(samples, free_dofs(arm, study.analysis.spatial))
    if need * workers > limit:
        fit = max(1, limit // max(need, 1))
        raise UsageError(
            f"--workers {workers}: {workers} analyses at once would need about {need * workers / 2**30:.3g} "
            f"GiB ({need / 2**30:.3g} GiB each at the largest values of "
            f"{', '.join(v.key for v in varies)}) but the limit is {limit / 2**30:.3g} GiB; "
            f"use --workers {fit} or fewer",
            key="workers",
        )


def _inputs(study: Study) -> dict[str, str]:
    """SHA-256 (hex) of every file the study was read from, by path."""
    return {name: hashlib.sha256(data).hexdigest() for name, data in sorted(study.files.items())}


def run_sweep(
    study: Study | str | os.PathLike[str] | None,
    varies: Sequence[Vary],
    overrides: dict[str, Any] | None = None,
    workers: int = 1,
    executor: Executor | None = None,
    progress: Callable[[Iterable[Any], int], Iterable[Any]] | None = None,
    scheduler: str | None = None,
) -> dict[str, Any]:
    """Run the grid and return the sweep file's content (schema ``flexpin.sweep/1``).

    Args:
        study: A loaded study, or its file (read once here), or ``None`` for the embedded seed circle.
        varies: The varied keys.
        overrides: Fixed overrides applied to every point (as ``--set``).
        workers: Processes of the local pool (1 = in this process; with ``scheduler``, of the cluster).
        executor: A ``concurrent.futures.Executor`` to use instead (e.g. a Dask client's).
        progress: Wraps the stream of finished points, e.g. ``lambda it, n: tqdm(it, total=n)``.
        scheduler: A Dask scheduler address or ``"local"`` (:func:`make_executor`).

    Returns:
        ``{"schema", "study", "study_digest", "inputs", "overrides", "varied", "runs"}``: the study
        file, the content digest of the study the points start from (tables, overrides and every file's
        bytes), the SHA-256 of each input file, the fixed overrides, the varied keys, the runs in grid
        order.

    Raises:
        UsageError: A bad key, range, grid size, worker count or scheduler, before any point runs.
        KeyboardInterrupt, flexpin.base.interrupt.Terminated: On SIGINT or SIGTERM; the workers are
            stopped first.
    """
    if isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1:
        raise UsageError(f"--workers must be a whole number >= 1, got {workers!r}", key="workers")
    workers = int(workers)
    base = study if isinstance(study, Study) else load_study(study)
    if overrides:
        base = with_overrides(base, overrides)  # fails early on a bad study, before any point runs
    size = grid_size(varies)
    varies = check_varies(base, varies)
    concurrent = 1 if executor is not None else min(workers, size)
    _check_memory(base, varies, size, concurrent if scheduler is None else workers)
    points = grid(varies)
    wrap = progress or (lambda it, n: it)
    make = concurrent > 1 or scheduler is not None
    with executor_in_use(executor, make, concurrent if scheduler is None else workers, scheduler) as (
        pool,
        own,
    ):
        if pool is None:
            cache = AnalysisCache()
            runs = list(wrap((_checked(run_point(base, p, cache)) for p in points), len(points)))
        else:
            chunks = _chunks(points, workers if own else 8)
            futures = [pool.submit(run_points, base, chunk) for chunk in chunks]
            done = wrap((_collect(f, chunk) for f, chunk in zip(futures, chunks, strict=True)), len(futures))
            runs = [row for rows in done for row in rows]
    return {
        "schema": "flexpin.sweep/1",
        "study": None if study is None or base.path is None else str(base.path),
        "study_digest": base.digest,
        "inputs": _inputs(base),
        "overrides": dict(overrides or {}),
        "varied": [v.key for v in varies],
        "runs": runs,
    }


def _checked(row: dict[str, Any]) -> dict[str, Any]:
    """A finished point; a signal recorded meanwhile (perhaps swallowed by a library) is raised now."""
    interrupt.check()
    return row


def _collect(future: Any, chunk: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A chunk's rows; a chunk whose worker died records that in each of its points."""
    try:
        rows: list[dict[str, Any]] = future.result()
    except Exception as exc:
        interrupt.check()  # a worker killed by the user's signal: the parent's own signal decides
        message = (
            f"internal error: {type(exc).__name__}: {one_line(str(exc), 300) or 'the worker process ended'}"
        )
        return [_failed(p, message) for p in chunk]
    interrupt.check()
    return rows


def _shortest(x: float) -> str:
    """``x`` rounded to 15 significant digits, in its shortest round-trip form (``0.0004``)."""
    return repr(float(f"{x:.15g}"))


def sweep_csv(sweep: dict[str, Any]) -> str:
    """The runs of a sweep as CSV text: varied keys, metrics, status."""
    cols = list(sweep["varied"]) + list(SCALAR_METRICS) + ["status"]
    lines = [",".join(cols)]
    for row in sweep["runs"]:
        cells = []
        for c in cols:
            v = row.get(c)
            text = "" if v is None else (_shortest(v) if isinstance(v, float) else str(v))
            quote = any(ch in text for ch in ',"\n\r')
            cells.append('"' + text.replace('"', '""') + '"' if quote else text)
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"
