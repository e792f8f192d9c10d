"""The accepted range of every number of a study, checked where the study is read.

The ranges are physically generous (a foam to an osmium link, a 1 nm circle to a 1 km one) and keep
every product the analysis forms (``E I``, ``rho A L^3``, ``r omega^2``) far inside float64, so a value
that passes here never overflows, underflows to zero or divides by zero later. ``docs/study.md`` states
them; :data:`RANGES` is that table (a test keeps the two in step).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "Range",
    "IntRange",
    "RANGES",
    "INT_RANGES",
    "MODULUS_PA",
    "DENSITY_KG_M3",
    "POISSON",
    "AREA_M2",
    "SECTION_SIZE_M",
    "SECOND_MOMENT_M4",
    "LINK_LENGTH_M",
    "LENGTH_RATIO",
    "JOINT_STIFFNESS",
    "GRAVITY_M_S2",
    "JOINT_Q",
    "SPEED_CPM",
    "POSITION_M",
    "RADIUS_M",
    "DIRECTION",
    "ANGLE_RAD",
    "FORCE_N",
    "MOMENT_NM",
    "MAGNITUDE_N",
    "MASS_KG",
    "INERTIA_KG_M2",
    "TOLERANCE_RAD",
    "DAMPING_RATIO",
    "YIELD_STRENGTH_PA",
    "SAFETY_FACTOR",
    "SAMPLES",
    "ELEMENTS",
    "STEPS",
    "CYCLES",
    "MODES",
    "MIN_ITERATIONS",
    "MAX_ITERATIONS",
    "MAX_STRING",
    "MAX_WAYPOINTS",
    "MAX_LIST",
]


@dataclass(frozen=True)
class Range:
    """A closed (or half-open) interval of a real study value.

    Attributes:
        low: The smallest value accepted (``low_open``: the bound itself is refused).
        high: The largest value accepted (``high_open``: the bound itself is refused).
        unit: The unit, for the messages and the docs.
        symmetric: The range is ``[-high, high]`` for each component (``low`` unused).
    """

    low: float
    high: float
    unit: str = ""
    low_open: bool = False
    high_open: bool = False
    symmetric: bool = False

    def text(self) -> str:
        """The interval as written in the messages and docs, e.g. ``[1e-12, 1] m^2``."""
        if self.symmetric:
            body = f"[-{self.high:g}, {self.high:g}]"
        else:
            body = (
                f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}"
            )
        return f"{body} {self.unit}".strip()

    def contains(self, x: float) -> bool:
        """Whether the finite ``x`` lies in the range."""
        if self.symmetric:
            return abs(x) <= self.high
        above = x > self.low if self.low_open else x >= self.low
        below = x < self.high if self.high_open else x <= self.high
        return above and below


@dataclass(frozen=True)
class IntRange:
    """The accepted integers ``low..high`` of a count."""

    low: int
    high: int

    def text(self) -> str:
        """``low..high``."""
        return f"{self.low}..{self.high}"


MODULUS_PA = Range(1e3, 1e13, "Pa")
DENSITY_KG_M3 = Range(1.0, 1e6, "kg/m^3")
POISSON = Range(-1.0, 0.5, "", low_open=True, high_open=True)
AREA_M2 = Range(1e-12, 1.0, "m^2")
SECTION_SIZE_M = Range(1e-6, 10.0, "m")
SECOND_MOMENT_M4 = Range(1e-30, 1e3, "m^4")
LINK_LENGTH_M = Range(1e-4, 1e3, "m")
LENGTH_RATIO = Range(1e-3, 1e3, "")
JOINT_STIFFNESS = Range(1e-3, 1e15, "N m/rad")
GRAVITY_M_S2 = Range(0.0, 1e3, "m/s^2", symmetric=True)
JOINT_Q = Range(0.0, 1e3, "rad (m for a prismatic joint)", symmetric=True)
SPEED_CPM = Range(1e-6, 1e6, "cycles/min")
POSITION_M = Range(0.0, 1e3, "m", symmetric=True)
RADIUS_M = Range(1e-12, 1e3, "m")
#: Components of a direction (normalised after the check; its length must be >= 1e-6 too).
DIRECTION = Range(0.0, 1e6, "", symmetric=True)
ANGLE_RAD = Range(0.0, 1e3, "rad", symmetric=True)
FORCE_N = Range(0.0, 1e8, "N", symmetric=True)
MOMENT_NM = Range(0.0, 1e8, "N m", symmetric=True)
MAGNITUDE_N = Range(0.0, 1e8, "N")
MASS_KG = Range(0.0, 1e6, "kg")
INERTIA_KG_M2 = Range(0.0, 1e6, "kg m^2", symmetric=True)
#: Any positive tolerance (a tiny one is never met: Newton then runs to ``ik.max_iterations``).
TOLERANCE_RAD = Range(0.0, 10.0, "rad", low_open=True)
DAMPING_RATIO = Range(0.0, 1.0, "", high_open=True)
YIELD_STRENGTH_PA = Range(1e3, 1e12, "Pa")
SAFETY_FACTOR = Range(0.0, 1e3, "", low_open=True)
BLEND_FRACTION = Range(0.0, 0.5, "", low_open=True)
MOVE_S = Range(1e-4, 1e5, "s")
HOLD_S = Range(0.0, 1e5, "s")
OUTPUT_STEP_S = Range(1e-6, 10.0, "s")
TIME_STEP_S = Range(1e-7, 10.0, "s")
SETTLE_TOLERANCE_M = Range(0.0, 10.0, "m", low_open=True)

SAMPLES = IntRange(4, 10**8)
ELEMENTS = IntRange(1, 10**5)
STEPS = IntRange(4, 10**9)
CYCLES = IntRange(1, 10**5)
MODES = IntRange(3, 1000)
MIN_ITERATIONS = IntRange(0, 10**4)
MAX_ITERATIONS = IntRange(1, 10**4)

#: The longest string a study value may be (names, paths; PATH_MAX is 4096 on Linux).
MAX_STRING = 4096
#: The most waypoints of a ``waypoints`` path.
MAX_WAYPOINTS = 10_000
#: The most entries of a list of names (``links.flexible``, ``robot.package_dirs``) or of a vector.
MAX_LIST = 10_000

#: Every real study key and its range (``*``: any name), as docs/study.md lists them.
RANGES: dict[str, Range] = {
    "material.youngs_modulus_pa": MODULUS_PA,
    "material.shear_modulus_pa": MODULUS_PA,
    "material.density_kg_m3": DENSITY_KG_M3,
    "material.poisson_ratio": POISSON,
    "material.yield_strength_pa": YIELD_STRENGTH_PA,
    "section.area_m2": AREA_M2,
    "section.side_m": SECTION_SIZE_M,
    "section.diameter_m": SECTION_SIZE_M,
    "section.width_m": SECTION_SIZE_M,
    "section.height_m": SECTION_SIZE_M,
    "section.outer_diameter_m": SECTION_SIZE_M,
    "section.wall_m": SECTION_SIZE_M,
    "section.extreme_y_m": SECTION_SIZE_M,
    "section.extreme_z_m": SECTION_SIZE_M,
    "section.iy_m4": SECOND_MOMENT_M4,
    "section.iz_m4": SECOND_MOMENT_M4,
    "section.j_m4": SECOND_MOMENT_M4,
    "geometry.link_lengths_m.*": LINK_LENGTH_M,
    "geometry.length_ratio": LENGTH_RATIO,
    "joints.stiffness_nm_rad.*": JOINT_STIFFNESS,
    "robot.gravity_m_s2": GRAVITY_M_S2,
    "robot.initial_q_rad": JOINT_Q,
    "trajectory.speed_cpm": SPEED_CPM,
    "trajectory.center_m": POSITION_M,
    "trajectory.start_m": POSITION_M,
    "trajectory.end_m": POSITION_M,
    "trajectory.points_m": POSITION_M,
    "trajectory.radius_m": RADIUS_M,
    "trajectory.normal": DIRECTION,
    "trajectory.start_direction": DIRECTION,
    "trajectory.orientation_rpy_rad": ANGLE_RAD,
    "trajectory.q_start_rad": JOINT_Q,
    "trajectory.q_end_rad": JOINT_Q,
    "trajectory.waypoints_rad": JOINT_Q,
    "trajectory.move_s": MOVE_S,
    "trajectory.hold_s": HOLD_S,
    "trajectory.blend_fraction": BLEND_FRACTION,
    "trajectory.output_step_s": OUTPUT_STEP_S,
    "payload.magnitude_n": MAGNITUDE_N,
    "payload.force_n": FORCE_N,
    "payload.moment_nm": MOMENT_NM,
    "payload.mass_kg": MASS_KG,
    "payload.com_m": POSITION_M,
    "payload.inertia_kg_m2": INERTIA_KG_M2,
    "ik.tolerance_rad": TOLERANCE_RAD,
    "analysis.damping_ratio": DAMPING_RATIO,
    "analysis.min_safety_factor": SAFETY_FACTOR,
    "analysis.settle_tolerance_m": SETTLE_TOLERANCE_M,
    "analysis.time_step_s": TIME_STEP_S,
}

#: Every integer study key and its range.
INT_RANGES: dict[str, IntRange] = {
    "links.elements": ELEMENTS,
    "trajectory.samples": SAMPLES,
    "ik.min_iterations": MIN_ITERATIONS,
    "ik.max_iterations": MAX_ITERATIONS,
    "analysis.steps_per_period": STEPS,
    "analysis.cycles": CYCLES,
    "analysis.modes": MODES,
}
