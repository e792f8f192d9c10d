"""Materials and beam cross-sections: the constants of a beam element.

A section gives the area ``A``, the second moments ``Iy`` (about the beam frame's y axis, bending in the
x-z plane) and ``Iz`` (about z, bending in the x-y plane), the torsion constant ``J``, the shear factors
(``A_shear = k A``, Timoshenko) and the fibre distances used for stress,
``sigma = N / A + My c_z / Iy + Mz c_y / Iz`` and ``tau = T r_t / J``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from flexpin.errors import StudyError, nearest, short_text
from flexpin.study.checks import bounded
from flexpin.study.ranges import (
    AREA_M2,
    DENSITY_KG_M3,
    MODULUS_PA,
    POISSON,
    SECOND_MOMENT_M4,
    SECTION_SIZE_M,
    YIELD_STRENGTH_PA,
    Range,
)

__all__ = ["Material", "Section", "SECTION_KEYS", "make_material", "make_section"]

#: Keys accepted for each section shape (the first group is alternatives where marked in the docs).
SECTION_KEYS: dict[str, tuple[str, ...]] = {
    "square": ("area_m2", "side_m"),
    "rectangle": ("width_m", "height_m"),
    "circle": ("area_m2", "diameter_m"),
    "tube": ("outer_diameter_m", "wall_m"),
    "box": ("width_m", "height_m", "wall_m"),
    "custom": ("area_m2", "iy_m4", "iz_m4", "j_m4", "extreme_y_m", "extreme_z_m"),
}


@dataclass(frozen=True)
class Material:
    """A linear elastic isotropic material.

    Attributes:
        youngs_modulus_pa: E [Pa].
        density_kg_m3: rho [kg/m^3].
        poisson_ratio: nu [-].
        shear_modulus_pa: G [Pa], by default E / (2 (1 + nu)).
        yield_strength_pa: Yield strength [Pa] for the links' safety factors, or ``None``.
    """

    youngs_modulus_pa: float
    density_kg_m3: float
    poisson_ratio: float
    shear_modulus_pa: float
    yield_strength_pa: float | None = None


@dataclass(frozen=True)
class Section:
    """Constants of a beam cross-section (beam frame: x along the beam, y and z across).

    Attributes:
        shape: One of ``SECTION_KEYS``.
        area_m2: A [m^2].
        iy_m4: Second moment about y [m^4] (bending in the x-z plane).
        iz_m4: Second moment about z [m^4] (bending in the x-y plane).
        j_m4: Torsion constant [m^4].
        shear_factor_y: Shear area over A for shear along y [-].
        shear_factor_z: Shear area over A for shear along z [-].
        extreme_y_m: Largest fibre distance along y [m].
        extreme_z_m: Largest fibre distance along z [m].
        torsion_radius_m: r_t with tau_max = T r_t / J [m].
    """

    shape: str
    area_m2: float
    iy_m4: float
    iz_m4: float
    j_m4: float
    shear_factor_y: float
    shear_factor_z: float
    extreme_y_m: float
    extreme_z_m: float
    torsion_radius_m: float


#: The range of each material and section key (docs/study.md).
_RANGES: dict[str, Range] = {
    "youngs_modulus_pa": MODULUS_PA,
    "shear_modulus_pa": MODULUS_PA,
    "density_kg_m3": DENSITY_KG_M3,
    "area_m2": AREA_M2,
    "iy_m4": SECOND_MOMENT_M4,
    "iz_m4": SECOND_MOMENT_M4,
    "j_m4": SECOND_MOMENT_M4,
}


def _positive(table: Mapping[str, Any], key: str, where: str) -> float:
    """The value of ``key``, within its range (``SECTION_SIZE_M`` for a length)."""
    if key not in table:
        raise StudyError(f"{where}: missing key {key!r}", key=f"{where}.{key}")
    return bounded(table[key], f"{where}.{key}", _RANGES.get(key, SECTION_SIZE_M))


def make_material(table: Mapping[str, Any], where: str = "material") -> Material:
    """Build a :class:`Material` from a complete study table (defaults already filled).

    Args:
        table: Keys ``youngs_modulus_pa``, ``density_kg_m3``, ``poisson_ratio`` and optionally
            ``shear_modulus_pa``.
        where: Dotted place of the table, for messages.

    Returns:
        The material; ``G = E / (2 (1 + nu))`` when not given.

    Raises:
        StudyError: A value is missing, non-positive, NaN, or nu is outside (-1, 0.5).
    """
    E = _positive(table, "youngs_modulus_pa", where)
    rho = _positive(table, "density_kg_m3", where)
    nu = bounded(table.get("poisson_ratio", 0.3), f"{where}.poisson_ratio", POISSON)
    G = _positive(table, "shear_modulus_pa", where) if "shear_modulus_pa" in table else E / (2 * (1 + nu))
    yield_pa = (
        bounded(table["yield_strength_pa"], f"{where}.yield_strength_pa", YIELD_STRENGTH_PA)
        if "yield_strength_pa" in table
        else None
    )
    return Material(E, rho, nu, G, yield_pa)


def _rect_torsion(b: float, h: float) -> tuple[float, float]:
    """Torsion constant and r_t of a solid b x h rectangle (Roark, a >= b half-sides)."""
    a, c = max(b, h) / 2, min(b, h) / 2
    J = a * c**3 * (16 / 3 - 3.36 * c / a * (1 - c**4 / (12 * a**4)))
    tau_over_T = (3 * a + 1.8 * c) / (8 * a**2 * c**2)
    return J, J * tau_over_T


def make_section(table: Mapping[str, Any], where: str = "section") -> Section:
    """Build a :class:`Section` from a study table.

    Args:
        table: ``shape`` and the shape's keys (``SECTION_KEYS``); ``square`` and ``circle`` take
            ``area_m2`` or their size, not both.
        where: Dotted place of the table, for messages.

    Returns:
        The section constants.

    Raises:
        StudyError: Unknown shape or key, missing or non-physical value.
    """
    shape = table.get("shape", "square")
    if not isinstance(shape, str) or shape not in SECTION_KEYS:
        raise StudyError(
            f"{where}.shape must be one of {', '.join(SECTION_KEYS)}, got {short_text(shape)}",
            key=f"{where}.shape",
        )
    for key in table:
        if key != "shape" and key not in SECTION_KEYS[shape]:
            hint = nearest(key, SECTION_KEYS[shape]) if isinstance(key, str) else None
            tip = f"did you mean {hint!r}? " if hint else ""
            valid = ", ".join(SECTION_KEYS[shape])
            name = short_text(f"{where}.{key}")[1:-1]
            raise StudyError(f"{name} is not a key of shape {shape!r} ({tip}keys: {valid})", key=name)
    return _SHAPES[shape](table, where)


def _size(table: Mapping[str, Any], where: str, size_key: str, from_area: Any) -> tuple[float | None, float]:
    """(area given or ``None``, size [m]) of a square or a circle, from ``area_m2`` or ``size_key``."""
    if ("area_m2" in table) == (size_key in table):
        raise StudyError(f"{where}: give exactly one of area_m2 and {size_key}", key=f"{where}.area_m2")
    if "area_m2" in table:
        A = _positive(table, "area_m2", where)
        return A, from_area(A)
    return None, _positive(table, size_key, where)


def _square(table: Mapping[str, Any], where: str) -> Section:
    A, s = _size(table, where, "side_m", math.sqrt)
    J, rt = _rect_torsion(s, s)
    i = s**4 / 12
    return Section("square", s * s if A is None else A, i, i, J, 5 / 6, 5 / 6, s / 2, s / 2, rt)


def _circle(table: Mapping[str, Any], where: str) -> Section:
    A, d = _size(table, where, "diameter_m", lambda area: math.sqrt(4 * area / math.pi))
    i = math.pi * d**4 / 64
    area = math.pi * d**2 / 4 if A is None else A
    return Section("circle", area, i, i, 2 * i, 0.9, 0.9, d / 2, d / 2, d / 2)


def _rectangle(table: Mapping[str, Any], where: str) -> Section:
    b, h = _positive(table, "width_m", where), _positive(table, "height_m", where)
    J, rt = _rect_torsion(b, h)
    return Section("rectangle", b * h, b * h**3 / 12, h * b**3 / 12, J, 5 / 6, 5 / 6, b / 2, h / 2, rt)


def _tube(table: Mapping[str, Any], where: str) -> Section:
    D, t = _positive(table, "outer_diameter_m", where), _positive(table, "wall_m", where)
    if 2 * t > D:
        raise StudyError(f"{where}.wall_m = {t} exceeds the radius {D / 2}", key=f"{where}.wall_m")
    d = D - 2 * t
    i = math.pi * (D**4 - d**4) / 64
    return Section("tube", math.pi * (D**2 - d**2) / 4, i, i, 2 * i, 0.5, 0.5, D / 2, D / 2, D / 2)


def _box(table: Mapping[str, Any], where: str) -> Section:
    b, h, t = (_positive(table, k, where) for k in ("width_m", "height_m", "wall_m"))
    if 2 * t >= min(b, h):
        raise StudyError(f"{where}.wall_m = {t} leaves no hollow in {b} x {h}", key=f"{where}.wall_m")
    bi, hi = b - 2 * t, h - 2 * t
    A = b * h - bi * hi
    bm, hm = b - t, h - t
    J = 2 * t * bm**2 * hm**2 / (bm + hm)  # Bredt: 4 A_m^2 t / perimeter
    iy, iz = (b * h**3 - bi * hi**3) / 12, (h * b**3 - hi * bi**3) / 12
    ky, kz = min(1.0, 2 * t * b / A), min(1.0, 2 * t * h / A)
    return Section("box", A, iy, iz, J, ky, kz, b / 2, h / 2, J / (2 * bm * hm * t))


def _custom(table: Mapping[str, Any], where: str) -> Section:
    A = _positive(table, "area_m2", where)
    iy, iz, j = (_positive(table, k, where) for k in ("iy_m4", "iz_m4", "j_m4"))
    cy = _positive(table, "extreme_y_m", where) if "extreme_y_m" in table else math.sqrt(A) / 2
    cz = _positive(table, "extreme_z_m", where) if "extreme_z_m" in table else math.sqrt(A) / 2
    return Section("custom", A, iy, iz, j, 5 / 6, 5 / 6, cy, cz, max(cy, cz))


_SHAPES: dict[str, Callable[[Mapping[str, Any], str], Section]] = {
    "square": _square,
    "rectangle": _rectangle,
    "circle": _circle,
    "tube": _tube,
    "box": _box,
    "custom": _custom,
}
