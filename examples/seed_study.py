"""Re-create the seed paper's Figures 2, 3 and 4 (writes PNG and CSV files into docs/figures/).

Run: ``python examples/seed_study.py`` (or ``flexpin seed-study --out docs/figures``).
"""

from pathlib import Path

from flexpin.seed_study import SEED_SWEEPS, seed_study


def main(out_dir=None, sweeps=SEED_SWEEPS):
    """Run the seed studies; return the largest deviation [m] of each sweep point by sweep name."""
    out = seed_study(out_dir, sweeps)
    return {
        key: [row["max_abs_deviation_m"] for row in sweep["runs"]]
        for key, sweep in out.items()
        if key != "figure2"
    }


if __name__ == "__main__":
    figures = Path(__file__).resolve().parents[1] / "docs" / "figures"
    for name, values in main(figures).items():
        print(f"{name:>14}: " + ", ".join(f"{v * 1e3:.3f}" for v in values) + " mm")
