"""A beam section as the shapes other FE programs name: a rectangle or a circle of the same A, Iy, Iz."""

from __future__ import annotations

import math

from flexpin import fem
from flexpin.errors import ModelError

__all__ = ["solid_section", "poisson_ratio", "density"]

_TOL = 1e-6


def solid_section(prop: fem.BeamProperties, where: str) -> tuple[str, tuple[float, ...]]:
    """The solid shape with the section's area and second moments.

    Args:
        prop: The element's properties.
        where: What the section belongs to (a link name), for the message.

    Returns:
        ``("RECT", (h_y, b_z))``: the side along local y (bending about z) and along local z [m]; or
        ``("CIRC", (r,))``: the radius [m].

    Raises:
        ModelError: No rectangle or circle has the section's A, Iy and Iz (a tube, an I beam, ...).
    """
    a, iy, iz = prop.area_m2, prop.iy_m4, prop.iz_m4
    h, b = math.sqrt(12.0 * iz / a), math.sqrt(12.0 * iy / a)
    if abs(h * b - a) <= _TOL * a:
        return "RECT", (h, b)
    r = math.sqrt(a / math.pi)
    i_circle = math.pi * r**4 / 4.0
    if abs(iy - i_circle) <= _TOL * i_circle and abs(iz - i_circle) <= _TOL * i_circle:
        return "CIRC", (r,)
    raise ModelError(
        f"export: link {where}: the section (A {a:.6g} m^2, Iy {iy:.6g} m^4, Iz {iz:.6g} m^4) is neither a "
        "solid rectangle nor a solid circle; the CalculiX deck needs one of them"
    )


def poisson_ratio(prop: fem.BeamProperties) -> float:
    """Nu = E / (2 G) - 1 of the element's material."""
    return prop.youngs_modulus_pa / (2.0 * prop.shear_modulus_pa) - 1.0


def density(prop: fem.BeamProperties) -> float:
    """The density that gives the element's mass per length on its area: mu / A [kg/m^3]."""
    return prop.mu_kg_m / prop.area_m2
