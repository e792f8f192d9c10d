"""Re-create the seed paper's Figures 2, 3 and 4: PNG figures and CSV numbers, and the numbers printed.

Run: ``python examples/seed_study.py`` (prints the largest deviation of every sweep point, writes
nothing), ``python examples/seed_study.py --out docs/figures`` (also writes the figures and CSV files;
the same as ``flexpin seed-study --out docs/figures``). ``--points N`` runs N points per sweep instead
of the seed's 10, 6 and 11.
"""

import argparse

import numpy as np

from flexpin.seed_study import SEED_SWEEPS, seed_study


def main(out_dir=None, sweeps=SEED_SWEEPS):
    """Run the seed studies; return the largest deviation [m] of each sweep point by sweep name."""
    out = seed_study(out_dir, sweeps)
    return {
        key: [row["max_abs_deviation_m"] for row in sweep["runs"]]
        for key, sweep in out.items()
        if key != "figure2"
    }


def _fewer_points(count):
    """The seed's sweeps with ``count`` values each, over the same ranges."""
    return tuple(
        (name, key, tuple(float(v) for v in np.linspace(values[0], values[-1], count)), label, factor)
        for name, key, values, label, factor in SEED_SWEEPS
    )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", metavar="DIR", help="write the figures and CSV files into DIR")
    parser.add_argument("--points", type=int, metavar="N", help="points per sweep (default: the seed's)")
    args = parser.parse_args()
    sweeps = SEED_SWEEPS if args.points is None else _fewer_points(args.points)
    for name, values in main(args.out, sweeps).items():
        print(f"{name:>14}: " + ", ".join(f"{v * 1e3:.3f}" for v in values) + " mm")
