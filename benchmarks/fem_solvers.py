"""Time each FE solver on a 17-node planar arm-like structure (48 free dofs) for several sample counts.

Run: PYTHONPATH=src python benchmarks/fem_solvers.py [N ...]   (default 32 256 4096)
Prints milliseconds per call and per sample: the cost must grow linearly in N.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from flexpin.fem import (
    BeamProperties,
    FrameStructure,
    assemble,
    assemble_series,
    default_axes,
    nodal_loads,
    periodic,
    periodic_series,
    quasistatic_series,
    rigid_body_mass,
    stiffness_proportional,
    transient_series,
)

PERIOD_S = 0.1  # 600 cpm


def arm() -> FrameStructure:
    side = np.sqrt(500e-6)
    props = BeamProperties(200e9, 200e9 / 2.7, 7800.0, side**2, side**4 / 12, side**4 / 12, 0.1406 * side**4)
    nodes = np.zeros((17, 3))
    nodes[:9, 0] = np.linspace(0, 0.3, 9)
    nodes[9:, 0] = 0.3 + np.linspace(0, 0.4, 9)[1:]
    tip = rigid_body_mass(0.5, [0, 0, 0])
    return FrameStructure(
        nodes,
        np.c_[np.arange(16), np.arange(1, 17)],
        props,
        planar=True,
        clamped=(0,),
        body_nodes=(16,),
        body_masses=tip[None],
    )


def sampled(s: FrameStructure, n: int) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) / n
    base = default_axes(s.nodes_m, s.elements, True)
    a2, a3 = 1.0 + 0.3 * np.sin(2 * np.pi * t), -1.2 + 0.5 * np.cos(2 * np.pi * t)
    axes = np.empty((n, 16, 3, 3))
    for part, ang in ((slice(0, 8), a2), (slice(8, 16), a2 + a3)):
        c, si = np.cos(ang), np.sin(ang)
        rot = np.zeros((n, 3, 3))
        rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1], rot[:, 2, 2] = c, -si, si, c, 1.0
        axes[:, part] = np.einsum("nij,ejk->neik", rot, base[part])
    f = np.zeros((n, 17, 3))
    f[:, -1, 0] = 50 * np.sin(2 * np.pi * t)
    f[:, -1, 1] = -50 * np.cos(2 * np.pi * t)
    return axes, nodal_loads(s, f)


def clock(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best * 1e3


def main(sizes: list[int]) -> dict[int, dict[str, float]]:
    s = arm()
    K0, M0 = assemble(s)
    C0 = stiffness_proportional(K0, M0, 0.02)
    out: dict[int, dict[str, float]] = {}
    print(f"{s!r}")
    print(f"{'N':>6} {'solver':<22} {'ms':>10} {'us/sample':>10}")
    for n in sizes:
        axes, F = sampled(s, n)
        K, M = assemble_series(s, axes)
        C = stiffness_proportional(K, M, 0.02)
        rep = 5 if n <= 512 else 2
        runs = {
            "assemble_series": lambda axes=axes: assemble_series(s, axes),
            "quasistatic_series": lambda K=K, F=F: quasistatic_series(K, F),
            "periodic (constant)": lambda F=F: periodic(K0, M0, C0, F, PERIOD_S),
            "periodic_series": lambda K=K, M=M, C=C, F=F: periodic_series(M, C, K, F, PERIOD_S),
            "transient_series x3": lambda K=K, M=M, C=C, F=F: transient_series(M, C, K, F, PERIOD_S, 3),
        }
        out[n] = {}
        for name, fn in runs.items():
            ms = clock(fn, rep)
            out[n][name] = ms
            print(f"{n:>6} {name:<22} {ms:>10.2f} {1e3 * ms / n:>10.1f}")
    return out


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [32, 256, 4096])
