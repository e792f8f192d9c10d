"""The spin-up benchmark: a beam clamped to a hub whose speed rises smoothly to W over T, then stays.

Writes the hub-angle files ``hub_w4.csv`` and ``hub_w6.csv`` (the closed form with its rate and
acceleration columns), runs the four studies (two beams, W = 4 and 6 rad/s) with and without
``analysis.geometric_stiffness``, and writes ``spinup_<study>_<with|without>.csv`` (time, hub angle,
tip lag) and the figure ``spinup.png``. The tip lag is the tip's elastic displacement in the hub frame,
perpendicular to the beam (negative: behind the beam's rigid position). Run from this folder::

    python run.py                # 10 ms output steps, eight runs: about a minute
    python run.py --reference    # 1 ms output and Newmark steps: several minutes, 1.5 GB
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

import flexpin

HERE = Path(__file__).resolve().parent
T_S = 15.0  # spin-up time
END_S = 20.0  # the files run to here (spinning at W after T)
FILE_STEP_S = 0.01  # rows of the hub-angle files (quintic Hermite between them: exact enough)
STEP_S = 0.01  # output step of the runs (the Newmark step: 96 per period of the third mode)
REFERENCE_STEP_S = 0.001  # ``--reference``: output and Newmark step 1 ms, no interpolation between


def hub_angle(t: np.ndarray, w: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """theta, theta', theta'' of the spin-up [rad, rad/s, rad/s^2] at times t [s] to speed w [rad/s]."""
    c = T_S / (2.0 * np.pi)
    during = t < T_S
    theta = np.where(during, w / T_S * (t**2 / 2 + c**2 * (np.cos(t / c) - 1.0)), w * (t - T_S / 2))
    rate = np.where(during, w / T_S * (t - c * np.sin(t / c)), w)
    acc = np.where(during, w / T_S * (1.0 - np.cos(t / c)), 0.0)
    return theta, rate, acc


def write_hub_file(w: float, path: Path) -> None:
    """The joint file of the spin-up to w [rad/s] over 0..END_S."""
    t = np.round(np.arange(int(round(END_S / FILE_STEP_S)) + 1) * FILE_STEP_S, 10)
    with path.open("w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["t_s", "hub", "hub_v", "hub_a"])
        rows = zip(t, *hub_angle(t, w), strict=True)
        out.writerows([f"{x:.2f}", f"{a:.12g}", f"{b:.12g}", f"{c:.12g}"] for x, a, b, c in rows)


def tip_lag(result: flexpin.Result) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time [s], hub angle [rad], tip lag [m]): the deflection on the hub frame's y axis."""
    theta = np.asarray(result.q_rad)[:, 0]
    d = np.asarray(result.deflection_m)
    return np.asarray(result.time_s), theta, -np.sin(theta) * d[:, 0] + np.cos(theta) * d[:, 1]


def run(study: str, stiffening: bool, reference: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The tip lag of one study of this folder, with or without the geometric stiffness."""
    overrides: dict[str, object] = {"analysis.geometric_stiffness": stiffening}
    if reference:
        step = REFERENCE_STEP_S
        overrides.update({"trajectory.output_step_s": step, "analysis.time_step_s": step})
    return tip_lag(flexpin.analyze(flexpin.load_study(HERE / f"{study}.toml", overrides)))


def write_lag(path: Path, t: np.ndarray, theta: np.ndarray, lag: np.ndarray) -> None:
    """A CSV of time [s], hub angle [rad] and tip lag [m]."""
    with path.open("w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["t_s", "hub_rad", "tip_lag_m"])
        out.writerows([f"{a:.4f}", f"{b:.9g}", f"{c:.9g}"] for a, b, c in zip(t, theta, lag, strict=True))


def main(argv: list[str]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for w in (4, 6):
        write_hub_file(w, HERE / f"hub_w{w}.csv")
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for row, beam in enumerate(("beam8", "beam10")):
        for col, w in enumerate((4, 6)):
            ax = axes[row, col]
            for stiffening in (True, False):
                name = f"{beam}_w{w}"
                t, theta, lag = run(name, stiffening, "--reference" in argv)
                tag = "with" if stiffening else "without"
                write_lag(HERE / f"spinup_{name}_{tag}.csv", t, theta, lag)
                finite = np.isfinite(lag)
                k = int(np.nanargmin(np.where(finite, lag, np.nan)))
                after = np.abs(lag[t > T_S]).max()
                print(
                    f"{name} {tag:7s} stiffening: min lag {lag[k]:.4g} m at {t[k]:.3f} s; "
                    f"largest |lag| after T {after:.4g} m",
                    flush=True,
                )
                shown = np.clip(lag, -2.0, 2.0)
                ax.plot(t, shown, label=f"{tag} stiffening", lw=1.2 if stiffening else 0.8)
            ax.axvline(T_S, color="0.6", lw=0.8, ls="--")
            ax.set_ylim(-2.0, 2.0)
            ax.set_title(f"{'8 m beam' if beam == 'beam8' else '10 m beam (Simo, Vu-Quoc)'}, W = {w} rad/s")
            ax.set_ylabel("tip lag in the hub frame [m]")
            ax.grid(alpha=0.3)
            ax.legend(loc="lower left", fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    fig.suptitle("Spin-up: tip deflection perpendicular to the beam, hub frame (clipped to +-2 m)")
    fig.tight_layout()
    fig.savefig(HERE / "spinup.png", dpi=110)


if __name__ == "__main__":
    main(sys.argv[1:])
