"""flexpin benchmarks: prints a table and rewrites docs/performance.md.

Run: ``python benchmarks/run.py [--quick]`` (``--quick``: fewer repetitions and a 100-point sweep).
Times are medians of repeated runs (the machine is noisy); BLAS is single-threaded as in the CLI.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy  # noqa: E402

import flexpin  # noqa: E402
from flexpin.sweep import Vary, run_sweep  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _cold(study):
    """A plain analysis: nothing reused, the URDF parsed and every stage run, as on a first call."""
    return flexpin.analyze(study)


def _arm_given(study, arm):
    """The arm already built (URDF parsed, Pinocchio model made): every other stage runs."""
    return flexpin.analyze(study, arm=arm)


def _new_section(studies, cache):
    """The next of ``studies`` (each a new area) with a sweep's cache: what a point of an area sweep costs
    (the arm re-sectioned, the IK and the link kinematics reused, RNEA and everything after it run)."""
    return flexpin.analyze(next(studies), cache=cache)


def _median(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def machine() -> list[str]:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import pinocchio as pin

    return [
        f"- machine: {platform.machine()}, {cpu}, {os.cpu_count()} cores, "
        f"{platform.system()} {platform.release()}",
        f"- Python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
        f"pinocchio {pin.__version__}, flexpin {flexpin.__version__}; BLAS threads "
        f"{os.environ.get('OPENBLAS_NUM_THREADS')}",
    ]


_METHODS = ("periodic", "quasistatic", "transient")
_COLUMNS = ("cold", "arm given", "new section", "repeat")


def _section_a(rep: int) -> dict[str, tuple[list[float], dict[str, float]]]:
    """One round of (a): per method the medians [s] of the four cases and the cold run's stage times."""
    out = {}
    for method in _METHODS:
        study = flexpin.load_study(None, {"analysis.method": method})
        flexpin.analyze(study)  # warm: imports
        t, r = _median(lambda s=study: _cold(s), rep)
        arm = flexpin.build_arm(study)
        t_arm, _ = _median(lambda s=study, a=arm: _arm_given(s, a), 3 * rep)
        cache = flexpin.AnalysisCache()
        flexpin.analyze(study, cache=cache)
        fresh = iter(
            [
                flexpin.load_study(None, {"analysis.method": method, "section.area_m2": 5e-4 + k * 1e-6})
                for k in range(3 * rep)
            ]
        )
        t_sec, _ = _median(lambda c=fresh, k=cache: _new_section(c, k), 3 * rep)
        t_rep, _ = _median(lambda s=study, k=cache: flexpin.analyze(s, cache=k), 3 * rep)
        out[method] = ([t, t_arm, t_sec, t_rep], r.timing_s)
        print(
            f"(a) {method}: cold {t * 1e3:.1f} ms, arm given {t_arm * 1e3:.1f} ms, "
            f"new section {t_sec * 1e3:.1f} ms, repeat {t_rep * 1e3:.1f} ms",
            flush=True,
        )
    return out


def _section_a_lines(rounds: list[dict[str, tuple[list[float], dict[str, float]]]], rep: int) -> list[str]:
    """Tables (a) and (e): per case the lowest round median, then every round's."""
    lines = [
        "## (a) The seed circle in-process, per method",
        "",
        "After loading (study parsed, modules imported). *Cold*: `analyze(study)`, nothing reused (URDF",
        "parsed, arm built, every stage run); *arm given*: `analyze(study, arm=arm)` on an arm built",
        "once, every other stage run (the analysis of a loaded arm); *new section*: `analyze(study,",
        "cache=cache)` with a sweep's `AnalysisCache` after an analysis of another area (a sweep point:",
        "the arm re-sectioned, the IK, the link kinematics and the structure's topology reused, RNEA",
        "and everything after it run again); *repeat*: the same study again with the cache.",
        "",
        f"{len(rounds)} rounds, spread over the run (before (b), before (c), after (c)), each the median",
        f"of {rep} runs (cold) or {3 * rep} runs (the others); the first figure is the lowest round median,",
        "the rounds follow in brackets. The machine's speed changes by up to 1.6x for minutes at a time",
        "(no steal time shows in the guest): a round at a busy moment measures that moment, not the code.",
        "",
        "| method | " + " | ".join(f"{c} [ms]" for c in _COLUMNS) + " |",
        "| --- |" + " --- |" * len(_COLUMNS),
    ]
    for method in _METHODS:
        cells = []
        for c in range(len(_COLUMNS)):
            values = [r[method][0][c] * 1e3 for r in rounds]
            cells.append(f"{min(values):.1f} ({' / '.join(f'{v:.1f}' for v in values)})")
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    # the stage times of each method's quietest round (lowest cold median)
    stages = {m: min(rounds, key=lambda r, m=m: r[m][0][0])[m][1] for m in _METHODS}
    lines += [
        "",
        "## (e) Time per stage, seed circle, cold [ms] (the round of the lowest cold figure)",
        "",
        "| stage | " + " | ".join(stages) + " |",
        "| --- |" + " --- |" * len(stages),
    ]
    for stage in stages["periodic"]:
        lines.append(
            f"| {stage} | " + " | ".join(f"{s.get(stage, 0.0) * 1e3:.1f}" for s in stages.values()) + " |"
        )
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer repetitions, a 100-point sweep")
    parser.add_argument("--no-write", action="store_true", help="do not rewrite docs/performance.md")
    args = parser.parse_args(argv)
    rep = 3 if args.quick else 7
    sweep_points = 100 if args.quick else 1000
    intro = [
        "# Performance",
        "",
        "Regenerated by `python benchmarks/run.py`; medians of repeated runs. On this shared virtual machine",
        "the same code measures up to about 1.6x slower at busy moments: compare figures of one run.",
        "",
        *machine(),
        "",
    ]

    # (a) + (e) in three rounds spread over the run: before (b), before (c), after (c)
    rounds = [_section_a(rep)]

    # (b) scaling in samples and elements
    scaling = [
        "",
        "## (b) Scaling (periodic, cold)",
        "",
        "| samples | elements/link | solver steps | median [ms] |",
        "| --- | --- | --- | --- |",
    ]
    base_t = None
    for n, el in [(32, 8), (256, 8), (4096, 8), (32768, 8), (32, 4), (32, 16), (32, 32)]:  # cold
        study = flexpin.load_study(None, {"trajectory.samples": n, "links.elements": el})
        reps = rep if n <= 4096 else max(1, rep // 2)
        t, r = _median(lambda s=study: _cold(s), reps)
        steps = r.steps
        if n == 32 and el == 8:
            base_t = t
        ratio = f" ({t / base_t:.0f} x)" if base_t else ""
        scaling.append(f"| {n} | {el} | {steps} | {t * 1e3:.1f}{ratio} |")
        print(f"(b) N={n} el={el}: {t * 1e3:.1f} ms{ratio}", flush=True)

    rounds.append(_section_a(rep))

    # (c) an area sweep, serial and on all cores
    sweep = [
        "",
        f"## (c) {sweep_points}-point area sweep (300 to 1200 mm^2)",
        "",
        "| study | workers | wall [s] | per point [ms] |",
        "| --- | --- | --- | --- |",
    ]
    values = tuple(float(a) for a in np.linspace(300e-6, 1200e-6, sweep_points))
    for label, over in [
        ("seed circle (periodic, mass section)", {}),
        ("seed circle (periodic, mass urdf)", {"links.mass": "urdf"}),
        ("seed circle (quasistatic, mass section)", {"analysis.method": "quasistatic"}),
    ]:
        for workers in (1, os.cpu_count() or 1):
            # all cores: the median of three sweeps (one sweep is a single sample of a noisy machine)
            wall, _ = _median(
                lambda o=over, w=workers: run_sweep(None, [Vary("section.area_m2", values)], o, workers=w),
                1 if workers == 1 else 3,
            )
            sweep.append(f"| {label} | {workers} | {wall:.2f} | {wall / sweep_points * 1e3:.1f} |")
            print(f"(c) {label}, {workers} workers: {wall:.2f} s", flush=True)

    rounds.append(_section_a(rep))

    # (f) moves from rest
    moves = [
        "",
        "## (f) Moves from rest, in-process (arm given)",
        "",
        "| study | output samples | Newmark steps | median [ms] | target [ms] |",
        "| --- | --- | --- | --- | --- |",
    ]
    for label, path, target in [
        ("seed arm: 0.25 s quintic move + 0.25 s hold, 1 ms", ROOT / "examples" / "seed_move.toml", 50),
        ("UR5: 1 s quintic move + 0.5 s hold, 2 kg body, 1 ms", ROOT / "examples" / "ur5_move.toml", 500),
    ]:
        study = flexpin.load_study(path)
        arm = flexpin.build_arm(study)
        flexpin.analyze(study, arm=arm)  # warm
        t, r = _median(lambda s=study, a=arm: _arm_given(s, a), rep)
        moves.append(f"| {label} | {r.time_s.size} | {r.steps} | {t * 1e3:.0f} | {target} |")
        print(f"(f) {label}: {t * 1e3:.0f} ms", flush=True)

    # (d) the whole process
    cmd = [sys.executable, "-m", "flexpin", "run"]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    t, _ = _median(lambda: subprocess.run(cmd, env=env, capture_output=True, check=True), rep)
    process = ["", "## (d) `flexpin run` as a whole process", "", f"median {t:.2f} s (seed circle, periodic)"]
    print(f"(d) flexpin run: {t:.2f} s", flush=True)

    text = "\n".join(intro + _section_a_lines(rounds, rep) + scaling + sweep + moves + process) + "\n"
    print(text)
    if not args.no_write:
        (ROOT / "docs" / "performance.md").write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
