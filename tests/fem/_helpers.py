"""Shared builders for the FE tests: square steel sections and straight cantilevers."""

from __future__ import annotations

import numpy as np

from flexpin.fem import BeamProperties, FrameStructure

E_PA = 200e9
NU = 0.3
RHO = 7800.0


def square(side_m: float = 0.02, **extra) -> BeamProperties:
    area = side_m**2
    inertia = side_m**4 / 12.0
    return BeamProperties(
        youngs_modulus_pa=E_PA,
        shear_modulus_pa=E_PA / (2 * (1 + NU)),
        density_kg_m3=RHO,
        area_m2=area,
        iy_m4=inertia,
        iz_m4=inertia,
        j_m4=0.1406 * side_m**4,
        extreme_y_m=side_m / 2,
        extreme_z_m=side_m / 2,
        torsion_radius_m=0.675 * side_m,
        **extra,
    )


def rectangle(width_m: float, height_m: float, **extra) -> BeamProperties:
    """width along local y, height along local z."""
    return BeamProperties(
        youngs_modulus_pa=E_PA,
        shear_modulus_pa=E_PA / (2 * (1 + NU)),
        density_kg_m3=RHO,
        area_m2=width_m * height_m,
        iy_m4=width_m * height_m**3 / 12,
        iz_m4=height_m * width_m**3 / 12,
        j_m4=0.2 * width_m * height_m**3,
        extreme_y_m=width_m / 2,
        extreme_z_m=height_m / 2,
        torsion_radius_m=height_m / 2,
        **extra,
    )


def chain(n_el: int) -> np.ndarray:
    return np.c_[np.arange(n_el), np.arange(1, n_el + 1)]


def cantilever(length_m: float, n_el: int, planar: bool, props=None, **kw) -> FrameStructure:
    nodes = np.zeros((n_el + 1, 3))
    nodes[:, 0] = np.linspace(0.0, length_m, n_el + 1)
    return FrameStructure(nodes, chain(n_el), props or square(), planar=planar, clamped=(0,), **kw)
