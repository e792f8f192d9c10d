r"""Resonance map: the arm's frequency bands along the path against the harmonics of its loads, by speed.

For each speed n [cycles/min] of ``trajectory.speed_cpm`` the study is analysed once
(:func:`flexpin.analyze`, the speeds sharing one :class:`~flexpin.analysis.AnalysisCache`) and three
things are read from it:

* **Frequency bands.** The whole-arm structure K(t), M(t) at every output sample gives the lowest
  ``analysis.modes`` natural frequencies f_m(t) (K phi = omega^2 M phi, sorted, modes the loads leave at
  rest, a planar arm's out-of-plane modes, left out); mode m's band is [min_t f_m, max_t f_m] over the
  cycle. The path and so K and M do not depend on the speed, except through the geometric stiffness of
  the axial forces (``analysis.geometric_stiffness``, which grow as n^2): the bands are computed once per
  distinct structure (by the content digest of its K and M stacks in single precision, so the round-off
  of the IK at another speed does not count as another structure) and reused at the other speeds.
* **Load harmonics.** The FFT of the structure's load stack F(t) over the period,
  F_k = sum_t F(t) e^{-2 pi i k t / N}; harmonic k (frequency k n / 60 [Hz]) has the share
  E_k / sum_{j >= 1} E_j of the energy of the varying part (E_k = |F_k|^2 summed over the dofs, both
  signs of k). Inertial loads scale as n^2, so the shares of a pure speed change stay the same; a
  payload or gravity that does not scale with the speed moves them a little, so they are read per speed.
* **The largest error**: the result's ``max_abs_deflection_m``.

A crossing is a harmonic k with more than :data:`SHARE_LIMIT` of the load whose line k n / 60 passes
through the band of mode m: ``speed_cpm`` is where it meets the band's middle, ``speed_range_cpm``
where it enters and leaves the band ([60 low / k, 60 high / k]; a band of zero width gives
60 f / k). Between the speeds of the grid the bands and shares are interpolated linearly, beyond its
ends held constant, so the crossings of speed-independent bands are exact.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from flexpin import fem
from flexpin.analysis.cache import AnalysisCache
from flexpin.analysis.pipeline import analyze
from flexpin.base import interrupt
from flexpin.elastic.geometric import with_geometric
from flexpin.errors import FlexpinError, StudyError, UsageError, one_line
from flexpin.fem.reduction import excited_modes
from flexpin.plots import plain_text
from flexpin.study.parse import load_study, with_overrides
from flexpin.study.spec import Study
from flexpin.sweep import executor_in_use

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = [
    "SCHEMA",
    "SHARE_LIMIT",
    "Crossing",
    "ResonanceMap",
    "parse_speeds",
    "resonance",
    "campbell_figure",
]

FloatArray = NDArray[np.float64]

SCHEMA = "flexpin.resonance/1"
#: The share of the load's varying energy above which a harmonic's crossings are reported.
SHARE_LIMIT = 0.01
#: The study key the map varies.
SPEED_KEY = "trajectory.speed_cpm"


@dataclass(frozen=True)
class Crossing:
    """A load harmonic passing through a mode's frequency band.

    Attributes:
        speed_cpm: Where the harmonic line k n / 60 meets the middle of the band [cycles/min].
        harmonic: k, counted from 1 (frequency k n / 60 [Hz]).
        mode: m, counted from 1.
        load_share: The harmonic's share of the varying load energy there (0 .. 1).
        speed_range_cpm: (enter, leave): the speeds where the line meets the band's low and high edge.
        frequency_hz: k speed_cpm / 60 [Hz].
    """

    speed_cpm: float
    harmonic: int
    mode: int
    load_share: float
    speed_range_cpm: tuple[float, float]
    frequency_hz: float

    def as_dict(self) -> dict[str, Any]:
        """The crossing as the resonance file writes it."""
        return {
            "speed_cpm": self.speed_cpm,
            "harmonic": self.harmonic,
            "mode": self.mode,
            "load_share": self.load_share,
            "speed_range_cpm": list(self.speed_range_cpm),
            "frequency_hz": self.frequency_hz,
        }


@dataclass(frozen=True)
class ResonanceMap:
    """The resonance map of a study over a grid of speeds.

    Attributes:
        speeds_cpm: (n,) the speeds, increasing [cycles/min].
        frequency_bands_hz: (n, modes, 2) per speed and mode, [lowest, highest] frequency over the
            cycle [Hz] (NaN where the speed failed).
        load_shares: (n, H) per speed, the share of harmonics 1 .. H of the varying load energy.
        max_abs_deflection_m: (n,) the largest end-point error |FB - RB| per speed [m] (NaN: failed).
        crossings: The crossings of harmonics with more than :data:`SHARE_LIMIT` share, by speed.
        frozen_frequencies_hz: (modes,) the frequencies at the first output sample (first speed) [Hz].
        statuses: Per speed ``"ok"`` or the error that stopped it.
        band_structures: How many distinct structures the bands were computed for (1 for a pure speed
            change without geometric stiffness).
    """

    speeds_cpm: FloatArray
    frequency_bands_hz: FloatArray
    load_shares: FloatArray
    max_abs_deflection_m: FloatArray
    crossings: tuple[Crossing, ...]
    frozen_frequencies_hz: FloatArray
    statuses: tuple[str, ...]
    band_structures: int

    def to_json_dict(self) -> dict[str, Any]:
        """The resonance file's content (schema ``flexpin.resonance/1``; failed speeds as ``null``)."""
        ok = [s == "ok" for s in self.statuses]
        return {
            "schema": SCHEMA,
            "speeds_cpm": [float(n) for n in self.speeds_cpm],
            "frequency_bands_hz": [
                b.tolist() if good else None for b, good in zip(self.frequency_bands_hz, ok, strict=True)
            ],
            "crossings": [c.as_dict() for c in self.crossings],
            "max_abs_deflection_m": [
                float(e) if good else None for e, good in zip(self.max_abs_deflection_m, ok, strict=True)
            ],
            "load_shares": [
                s.tolist() if good else None for s, good in zip(self.load_shares, ok, strict=True)
            ],
            "frozen_frequencies_hz": self.frozen_frequencies_hz.tolist(),
            "band_structures": self.band_structures,
            "statuses": list(self.statuses),
        }

    def summary_lines(self) -> list[str]:
        """The human summary: the bands, the crossings, the largest error and where it is."""
        n, ok = self.speeds_cpm, [s == "ok" for s in self.statuses]
        lines = [
            f"flexpin resonance: {n.size} speeds {n[0]:g} to {n[-1]:g} cpm, {ok.count(False)} failed; bands "
            f"computed for {self.band_structures} distinct structure(s)"
        ]
        good = np.flatnonzero(ok)
        for m in range(self.frequency_bands_hz.shape[1]):
            low = np.nanmin(self.frequency_bands_hz[:, m, 0])
            high = np.nanmax(self.frequency_bands_hz[:, m, 1])
            lines.append(
                f"  mode {m + 1}: {low:.4g} to {high:.4g} Hz along the path "
                f"(first sample {self.frozen_frequencies_hz[m]:.4g} Hz)"
            )
        for c in self.crossings:
            lines.append(
                f"  crossing: harmonic {c.harmonic} ({c.load_share:.1%} of the load) x mode {c.mode} at "
                f"{c.speed_cpm:.5g} cpm (in the band from {c.speed_range_cpm[0]:.5g} to "
                f"{c.speed_range_cpm[1]:.5g} cpm)"
            )
        if not self.crossings:
            lines.append(f"  no harmonic with more than {SHARE_LIMIT:.0%} of the load crosses a band")
        worst = int(good[np.argmax(self.max_abs_deflection_m[good])])
        lines.append(
            f"  largest end-point error: {self.max_abs_deflection_m[worst] * 1e3:.4g} mm at {n[worst]:g} cpm"
        )
        for speed, status in zip(n, self.statuses, strict=True):
            if status != "ok":
                lines.append(f"  {speed:g} cpm: {status}")
        return lines

    def __repr__(self) -> str:
        n = self.speeds_cpm
        return (
            f"ResonanceMap({n.size} speeds {n[0]:g}..{n[-1]:g} cpm, "
            f"{self.frequency_bands_hz.shape[1]} modes, "
            f"{len(self.crossings)} crossings)"
        )


def parse_speeds(text: str, flag: str = "--speeds") -> FloatArray:
    """``LO:HI:N``: N equally spaced speeds from LO to HI [cycles/min].

    Raises:
        UsageError: Not three fields, a field not a finite number, LO <= 0, LO >= HI, or N not a whole
            number >= 2 (naming ``flag``).
    """
    parts = str(text).split(":")
    if len(parts) != 3:
        raise UsageError(f"{flag}: expected LO:HI:N (cycles/min), got {str(text)[:80]!r}", key=flag)
    try:
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise UsageError(
            f"{flag}: LO and HI must be numbers (cycles/min), got {str(text)[:80]!r}", key=flag
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise UsageError(f"{flag}: LO and HI must be finite, got {str(text)[:80]!r}", key=flag)
    if lo <= 0.0:
        raise UsageError(f"{flag}: LO must be a positive speed (cycles/min), got {lo:g}", key=flag)
    if lo >= hi:
        raise UsageError(f"{flag}: LO must be below HI, got {lo:g}:{hi:g}", key=flag)
    count = parts[2].strip()
    if not count.isdigit() or len(count) > 6 or int(count) < 2:
        raise UsageError(
            f"{flag}: N must be a whole number >= 2 (at most 999999), got {count[:40]!r}", key=flag
        )
    return np.linspace(lo, hi, int(count))


def _speeds(speeds_cpm: Iterable[float] | str) -> FloatArray:
    """The speeds as an increasing array of at least two positive finite numbers."""
    if isinstance(speeds_cpm, str):
        return parse_speeds(speeds_cpm, "speeds_cpm")
    try:
        speeds = np.asarray(list(speeds_cpm), dtype=float)
    except (TypeError, ValueError):
        raise UsageError(
            f"speeds_cpm must be numbers (cycles/min), got {speeds_cpm!r:.80}", key="speeds_cpm"
        ) from None
    if speeds.ndim != 1 or speeds.size < 2:
        raise UsageError(f"speeds_cpm: give at least two speeds, got {speeds.size}", key="speeds_cpm")
    if not np.all(np.isfinite(speeds)) or np.any(speeds <= 0.0):
        raise UsageError(
            "speeds_cpm: every speed must be a positive finite number (cycles/min)", key="speeds_cpm"
        )
    if np.any(np.diff(speeds) <= 0.0):
        raise UsageError("speeds_cpm: the speeds must increase strictly", key="speeds_cpm")
    return speeds


def _digest(*arrays: FloatArray) -> str:
    """The content digest of stacks at single precision: structures apart by round-off share it."""
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=np.float32).tobytes())
    return h.hexdigest()


def _bands(K: FloatArray, M: FloatArray, F: FloatArray, count: int) -> tuple[FloatArray, FloatArray]:
    """(frequencies (N, m), bands (m, 2)): the lowest excited modes at every sample, their range [Hz]."""
    nf = K.shape[1]
    ask = min(nf, 2 * count + 2)
    rows = []
    for k in range(len(K)):
        f, phi = fem.modes(K[k], M[k], ask)
        rows.append(f[excited_modes(phi, F)])
    m = min(count, *(len(r) for r in rows))
    freqs = np.array([r[:m] for r in rows])
    return freqs, np.stack([freqs.min(axis=0), freqs.max(axis=0)], axis=1)


def _shares(F: FloatArray) -> FloatArray:
    """Harmonics 1 .. N // 2 of the load stack F (N, nf): each one's share of the varying energy."""
    spectrum = np.fft.rfft(F, axis=0)[1:]
    energy = np.sum(np.abs(spectrum) ** 2, axis=1)
    energy[: (len(F) - 1) // 2] *= 2.0  # +k and -k; the Nyquist harmonic (even N) has one
    total = float(energy.sum())
    return energy / total if total > 0.0 else np.zeros_like(energy)


def _speed_point(
    study: Study, speed: float, cache: AnalysisCache, memo: dict[str, tuple[FloatArray, FloatArray]]
) -> dict[str, Any]:
    """One speed: the bands (from ``memo`` when the structure was seen), the shares, the error."""
    try:
        result = analyze(with_overrides(study, {SPEED_KEY: float(speed)}), cache=cache)
        structure = result.flexible_parts("flexpin resonance").structure
        if study.analysis.geometric_stiffness:
            structure = with_geometric(structure)[0]
        out = slice(None, None, result.stride)
        K, M = structure.K[out], structure.M[out]
        key = _digest(K, M)
        if key not in memo:
            memo[key] = _bands(K, M, structure.F[out], study.analysis.modes)
        freqs, bands = memo[key]
        return {
            "status": "ok",
            "bands": bands,
            "frozen": freqs[0],
            "shares": _shares(structure.F),
            "error": float(result.max_abs_deflection_m or 0.0),
            "structure": key,
        }
    except FlexpinError as exc:
        return {"status": f"error: {one_line(str(exc), 300)}"}
    except Exception as exc:  # one speed's bug must not end the others
        return {"status": f"internal error: {type(exc).__name__}: {one_line(str(exc), 300)}"}


def _speed_points(study: Study, speeds: Sequence[float]) -> list[dict[str, Any]]:
    """Neighbouring speeds in one task, sharing a cache and the bands of their structures."""
    memo: dict[str, tuple[FloatArray, FloatArray]] = {}
    cache = AnalysisCache()
    return [_speed_point(study, n, cache, memo) for n in speeds]


def _run(
    study: Study,
    speeds: FloatArray,
    workers: int,
    executor: Executor | None,
    progress: Callable[[Iterable[Any], int], Iterable[Any]] | None,
) -> list[dict[str, Any]]:
    """Every speed's row, in order: in this process, or in chunks of neighbours on an executor.

    Each chunk computes the bands of its own structures (a pool's processes share no memo); a signal
    stops the pool's workers first, as in :func:`flexpin.sweep.run_sweep`.
    """
    wrap = progress or (lambda it, n: it)
    with executor_in_use(executor, workers > 1, min(workers, speeds.size)) as (pool, _):
        if pool is None:
            memo: dict[str, tuple[FloatArray, FloatArray]] = {}
            cache = AnalysisCache()

            def one(n: float) -> dict[str, Any]:
                row = _speed_point(study, n, cache, memo)
                interrupt.check()
                return row

            return list(wrap((one(n) for n in speeds), speeds.size))
        size = max(1, math.ceil(speeds.size / (2 * max(workers, 1))))
        chunks = [list(map(float, speeds[k : k + size])) for k in range(0, speeds.size, size)]
        futures = [pool.submit(_speed_points, study, chunk) for chunk in chunks]

        def rows(future: Any) -> list[dict[str, Any]]:
            got: list[dict[str, Any]] = future.result()
            interrupt.check()
            return got

        done = wrap((rows(f) for f in futures), len(futures))
        return [row for chunk_rows in done for row in chunk_rows]


def _interp(x: float, xs: FloatArray, ys: FloatArray) -> FloatArray:
    """Piecewise-linear interpolation of rows ``ys`` (n, ...) at ``x``, held constant beyond the ends."""
    if x <= xs[0]:
        return np.asarray(ys[0])
    if x >= xs[-1]:
        return np.asarray(ys[-1])
    i = int(np.searchsorted(xs, x)) - 1
    t = (x - xs[i]) / (xs[i + 1] - xs[i])
    return np.asarray((1.0 - t) * ys[i] + t * ys[i + 1])


def _roots(k: int, xs: FloatArray, band: FloatArray) -> list[float]:
    """Speeds where k n / 60 equals ``band`` (n,) [Hz], interpolated linearly, constant beyond the ends."""
    g = k * xs / 60.0 - band
    roots = []
    if g[0] >= 0.0:  # the line is above the band already at the first speed: it met it below
        roots.append(60.0 * band[0] / k)
    for i in range(len(xs) - 1):
        # the line rises through the band, or the band outruns the line (a stiffening arm)
        if g[i] < 0.0 <= g[i + 1] or g[i] >= 0.0 > g[i + 1]:
            roots.append(float(xs[i] + g[i] / (g[i] - g[i + 1]) * (xs[i + 1] - xs[i])))
    if g[-1] < 0.0:  # still below at the last speed: it meets it above
        roots.append(60.0 * band[-1] / k)
    return roots


def _crossings(speeds: FloatArray, bands: FloatArray, shares: FloatArray) -> list[Crossing]:
    """Crossings of harmonics with > SHARE_LIMIT share through the bands, their ranges meeting the grid."""
    out = []
    for m in range(bands.shape[1]):
        middle = bands[:, m].mean(axis=1)
        for k in range(1, shares.shape[1] + 1):
            if shares[:, k - 1].max() <= SHARE_LIMIT:
                continue
            for s in _roots(k, speeds, middle):
                low, high = _interp(s, speeds, bands[:, m])
                enter, leave = 60.0 * float(low) / k, 60.0 * float(high) / k
                share = float(_interp(s, speeds, shares[:, k - 1]))
                if share <= SHARE_LIMIT or leave < speeds[0] or enter > speeds[-1]:
                    continue
                out.append(Crossing(float(s), k, m + 1, share, (enter, leave), k * float(s) / 60.0))
    return sorted(out, key=lambda c: (c.speed_cpm, c.mode, c.harmonic))


def resonance(
    study: Study | str | os.PathLike[str] | None,
    speeds_cpm: Iterable[float] | str,
    overrides: dict[str, Any] | None = None,
    workers: int = 1,
    executor: Executor | None = None,
    progress: Callable[[Iterable[Any], int], Iterable[Any]] | None = None,
) -> ResonanceMap:
    """The resonance map of a study over speeds of ``trajectory.speed_cpm`` (see the module docstring).

    Args:
        study: A loaded study, its file, or ``None`` for the embedded seed circle.
        speeds_cpm: At least two increasing positive speeds [cycles/min], or ``"LO:HI:N"``.
        overrides: Overrides applied to every speed (as ``--set``).
        workers: Processes of a local pool (1: in this process, the speeds sharing one cache).
        executor: A ``concurrent.futures.Executor`` to use instead.
        progress: Wraps the stream of finished speeds (or chunks of them, with a pool).

    Returns:
        The map: bands, load shares, error per speed, and the crossings.

    Raises:
        UsageError: Bad speeds or worker count, a study without ``trajectory.speed_cpm`` (a trajectory
            file sets its own period), or every speed failing (the first one's message).
        KeyboardInterrupt, flexpin.base.interrupt.Terminated: On SIGINT or SIGTERM.
    """
    speeds = _speeds(speeds_cpm)
    if isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1:
        raise UsageError(f"--workers must be a whole number >= 1, got {workers!r}", key="workers")
    base = study if isinstance(study, Study) else load_study(study)
    if overrides:
        base = with_overrides(base, overrides)
    try:
        with_overrides(base, {SPEED_KEY: float(speeds[0])})
    except StudyError as exc:
        raise UsageError(f"--speeds: the study's speed cannot be varied: {exc}", key="--speeds") from None
    rows = _run(base, speeds, int(workers), executor, progress)
    ok = [r["status"] == "ok" for r in rows]
    if not any(ok):
        raise UsageError(
            f"every one of the {speeds.size} speeds failed; the first ({speeds[0]:g} cpm): "
            f"{rows[0]['status']}",
            key="--speeds",
        )
    good = [r for r in rows if r["status"] == "ok"]
    modes = min(len(r["bands"]) for r in good)
    harmonics = min(len(r["shares"]) for r in good)
    bands = np.full((speeds.size, modes, 2), np.nan)
    shares = np.full((speeds.size, harmonics), np.nan)
    error = np.full(speeds.size, np.nan)
    for i, r in enumerate(rows):
        if ok[i]:
            bands[i], shares[i], error[i] = r["bands"][:modes], r["shares"][:harmonics], r["error"]
    pick = np.array(ok)
    crossings = _crossings(speeds[pick], bands[pick], shares[pick])
    return ResonanceMap(
        speeds_cpm=speeds,
        frequency_bands_hz=bands,
        load_shares=shares,
        max_abs_deflection_m=error,
        crossings=tuple(crossings),
        frozen_frequencies_hz=np.asarray(good[0]["frozen"][:modes], dtype=float),
        statuses=tuple(r["status"] for r in rows),
        band_structures=len({r["structure"] for r in good}),
    )


def campbell_figure(rmap: ResonanceMap, title: str = "") -> Figure:
    """The Campbell diagram: bands (shaded) and harmonic lines k n / 60 against speed, crossings, error.

    Harmonics with more than :data:`SHARE_LIMIT` share are drawn; the largest error is on the right axis
    [mm].
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 5.0), layout="constrained")
    ax = fig.subplots()
    n = rmap.speeds_cpm
    ok = np.array([s == "ok" for s in rmap.statuses])
    strong = [
        k + 1 for k in range(rmap.load_shares.shape[1]) if np.nanmax(rmap.load_shares[:, k]) > SHARE_LIMIT
    ]
    top = max([strong[-1] * n[-1] / 60.0] if strong else [0.0])
    top = 1.1 * max(top, float(np.nanmax(rmap.frequency_bands_hz[:, 0, 1])))
    for m in range(rmap.frequency_bands_hz.shape[1]):
        low, high = rmap.frequency_bands_hz[:, m, 0], rmap.frequency_bands_hz[:, m, 1]
        if np.nanmin(low) > top:
            continue
        ax.fill_between(n[ok], low[ok], high[ok], alpha=0.3, label=f"mode {m + 1}")
    for k in strong:
        share = float(np.nanmax(rmap.load_shares[:, k - 1]))
        ax.plot(n, k * n / 60.0, "--", lw=1.0, label=f"harmonic {k} ({share:.1%})")
    for c in rmap.crossings:
        ax.plot([c.speed_cpm], [c.frequency_hz], "kx", ms=8)
        ax.annotate(
            f"{c.harmonic}x/m{c.mode}",
            (c.speed_cpm, c.frequency_hz),
            fontsize=7,
            xytext=(4, 4),
            textcoords="offset points",
        )
    ax.set_xlim(n[0], n[-1])
    ax.set_ylim(0.0, top)
    ax.set_xlabel("speed [cycles/min]")
    ax.set_ylabel("frequency [Hz]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    right = ax.twinx()
    right.plot(n[ok], rmap.max_abs_deflection_m[ok] * 1e3, "k.-", lw=1.2)
    right.set_ylabel("max end-point error |FB - RB| [mm]")
    right.set_ylim(bottom=0.0)
    ax.set_title(plain_text(title or "resonance map"), fontsize=9)
    return fig
