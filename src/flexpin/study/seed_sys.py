"""Read the seed paper's system file (its File 2, ``M2L.SYS``) of a serial planar arm.

The file names the input and output files, the elements (element 1 the frame; each link with its
length, centre-of-mass distance from its origin, mass and moment of inertia about the centre of mass),
constant distances and angles (none for a serial arm), the kinematic inputs (the end point's x and y),
the vector polygon (the loop equation solved by Newton-Raphson), the iteration limits and, per unknown
angle, its initial guess and tolerance, the centres of mass as vector sums, the joints (revolute:
element a, element b, ``RJ``, the joint's distance along a and along b), the external torques and
forces (element, name, direction angle, distance along the element) and the force/torque inputs that
the input file's force lines fill, in order.

flexpin reads the serial arm of such a file: the links in the chain from the frame, each joined at the
end of the previous one, the loop ``+ P LLk THk`` for each link, then ``- C X Y`` with the kinematic
inputs; a loop of any other shape (a closed-loop mechanism) is refused. The external forces must act
at the end of the last link along x (angle 0) and y (angle pi/2, within 0.01 rad), in the order of the
force inputs: they are the payload whose components the input file gives. :func:`sys_urdf` writes the
arm as a URDF (joints about z, link x along the link, the end frame ``tip`` where the forces act).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from flexpin.errors import StudyError, short_text

__all__ = ["SeedLink", "SeedSystem", "parse_seed_sys", "sys_urdf"]

_ANGLE_TOL = 0.01


@dataclass(frozen=True)
class SeedLink:
    """One link element.

    Attributes:
        element: Its element number (2, 3, ...).
        length_m: Length, joint to joint (the last: to the end point) [m].
        com_m: Distance of the centre of mass from the link's origin joint [m].
        mass_kg: Mass [kg].
        inertia_kg_m2: Moment of inertia about the centre of mass [kg m^2].
    """

    element: int
    length_m: float
    com_m: float
    mass_kg: float
    inertia_kg_m2: float

    @property
    def name(self) -> str:
        """The URDF link name, ``link<element>``."""
        return f"link{self.element}"


@dataclass(frozen=True)
class SeedSystem:
    """A serial planar arm read from a system file.

    Attributes:
        input_name, output_name: The file names of its first line.
        links: The links from the frame to the end point.
        min_iterations, max_iterations: Newton-Raphson iteration limits.
        initial_angles_rad: Initial guess of each link's absolute angle (theta2, theta3, ...) [rad].
        tolerances_rad: The acceptable error of each [rad].
        force_inputs: Names of the force inputs, in the order the input file gives them.
    """

    input_name: str
    output_name: str
    links: tuple[SeedLink, ...]
    min_iterations: int
    max_iterations: int
    initial_angles_rad: tuple[float, ...]
    tolerances_rad: tuple[float, ...]
    force_inputs: tuple[str, ...]

    @property
    def initial_q_rad(self) -> tuple[float, ...]:
        """Joint angles of the initial guess: each link's angle relative to the previous link's."""
        th = self.initial_angles_rad
        return tuple(th[i] - (th[i - 1] if i else 0.0) for i in range(len(th)))


class _Lines:
    """The file's meaningful lines (comments ``'...`` and blank lines dropped) with their numbers."""

    def __init__(self, text: str, where: str) -> None:
        self.where = where
        self.rows = [
            (n, line.strip())
            for n, line in enumerate(text.splitlines(), start=1)
            if line.strip() and not line.strip().startswith("'")
        ]
        self.i = 0

    def fail(self, line: int, what: str) -> StudyError:
        return StudyError(f"{self.where}:{line}: {what}", key="robot.urdf")

    def next(self, what: str) -> tuple[int, list[str]]:
        if self.i >= len(self.rows):
            last = self.rows[-1][0] if self.rows else 0
            raise self.fail(last, f"the file ends where {what} was expected")
        n, line = self.rows[self.i]
        self.i += 1
        return n, [f.strip() for f in line.split(",")]

    def count(self, label: str) -> tuple[int, int]:
        """A header line ``N LABEL``: its line number and N."""
        n, fields = self.next(f"'N {label}'")
        match = re.fullmatch(rf"(\d+)\s+{label}S?", ",".join(fields), flags=re.IGNORECASE)
        if match is None:
            raise self.fail(n, f"expected 'N {label}', got {short_text(', '.join(fields), 80)}")
        return n, int(match.group(1))


def _number(lines: _Lines, n: int, field: str, text: str, positive: bool = False) -> float:
    try:
        value = float(text)
    except ValueError:
        raise lines.fail(n, f"{field}: {short_text(text, 40)} is not a number") from None
    if not math.isfinite(value) or (positive and value <= 0.0) or value < 0.0:
        kind = "positive" if positive else "non-negative"
        raise lines.fail(n, f"{field} must be {kind} and finite, got {short_text(text, 40)}")
    return value


def _fields(lines: _Lines, n: int, fields: list[str], count: int, what: str) -> list[str]:
    if len(fields) != count:
        raise lines.fail(n, f"{what}: expected {count} comma-separated fields, got {len(fields)}")
    return fields


def _element(lines: _Lines, n: int, text: str) -> int:
    match = re.fullmatch(r"EL\.?\s*(\d+)", text, flags=re.IGNORECASE)
    if match is None:
        raise lines.fail(n, f"expected 'EL. k', got {short_text(text, 40)}")
    return int(match.group(1))


def parse_seed_sys(text: str, where: str) -> SeedSystem:
    """Parse a system file of a serial planar arm.

    Args:
        text: The file's text.
        where: The file's name, for the messages.

    Returns:
        The :class:`SeedSystem`.

    Raises:
        StudyError: A malformed line (the message names the line and the field), or a system that is
            not a serial planar arm with a payload at its end point.
    """
    lines = _Lines(text, where)
    n, names = lines.next("the input and output file names")
    _fields(lines, n, names, 2, "the first line (input file, output file)")
    links = _elements(lines)
    for label in ("SL VALUE", "FI VALUE"):
        n, count = lines.count(label)
        if count:
            raise lines.fail(n, f"{count} {label}S: constant distances and angles are not supported")
    n, count = lines.count("KINEMATIC INPUT")
    n, inputs = lines.next("the kinematic input names")
    _fields(lines, n, inputs, count, "KINEMATIC INPUTS")
    if count != 2:
        raise lines.fail(n, f"{count} kinematic inputs: a planar end point has 2 (its x and y)")
    unknowns = _polygon(lines, links, inputs)
    n, it = lines.next("the iteration limits 'NITER1, NITER2'")
    _fields(lines, n, it, 2, "the iteration limits")
    lo, hi = (int(_number(lines, n, f"NITER{k + 1}", v, positive=True)) for k, v in enumerate(it))
    if hi < lo:
        raise lines.fail(n, f"NITER2 ({hi}) must be >= NITER1 ({lo})")
    guesses, tolerances = [], []
    for name in unknowns:
        n, g = lines.next(f"the initial guess and tolerance of {name}")
        _fields(lines, n, g, 2, f"{name}: initial guess, tolerance")
        try:
            guesses.append(float(g[0]))
        except ValueError:
            raise lines.fail(n, f"{name} initial guess: {short_text(g[0], 40)} is not a number") from None
        tolerances.append(_number(lines, n, f"{name} tolerance", g[1], positive=True))
    _centres(lines, links)
    _joints(lines, links)
    forces = _loads(lines, links)
    return SeedSystem(
        input_name=names[0],
        output_name=names[1],
        links=links,
        min_iterations=lo,
        max_iterations=hi,
        initial_angles_rad=tuple(guesses),
        tolerances_rad=tuple(tolerances),
        force_inputs=forces,
    )


def _elements(lines: _Lines) -> tuple[SeedLink, ...]:
    n, count = lines.count("ELEMENT")
    links = []
    for k in range(1, count + 1):
        n, f = lines.next(f"element {k}")
        if _element(lines, n, f[0]) != k:
            raise lines.fail(n, f"expected element {k}, got {short_text(f[0], 40)}")
        kind = f[1].upper() if len(f) > 1 else ""
        if k == 1:
            if kind != "FRAME" or len(f) != 2:
                raise lines.fail(n, "element 1 must be 'EL. 1, FRAME'")
            continue
        if kind != "LINK":
            raise lines.fail(n, f"element {k}: only LINK elements are supported, got {short_text(kind, 40)}")
        _fields(lines, n, f, 6, f"element {k} (EL. k, LINK, length, CoM distance, mass, inertia)")
        values = [
            _number(lines, n, f"element {k} {field}", v, positive=field != "CoM distance")
            for field, v in zip(("length", "CoM distance", "mass", "inertia"), f[2:], strict=True)
        ]
        links.append(SeedLink(k, *values))
    if not links:
        raise lines.fail(n, "the system has no LINK element")
    return tuple(links)


def _polygon(lines: _Lines, links: tuple[SeedLink, ...], inputs: list[str]) -> list[str]:
    """Check the loop is the serial arm's end-point loop; return the unknown angles, link by link."""
    n, count = lines.count("VECTOR POLYGON")
    if count != 1:
        raise lines.fail(n, f"{count} vector polygons: a serial arm has one loop (frame - links - end point)")
    n, vectors = lines.count("VECTOR")
    want = [["+", "P", f"LL{link.element}", f"TH{link.element}"] for link in links]
    want.append(["-", "C", *inputs])
    if vectors != len(want):
        raise lines.fail(
            n,
            f"{vectors} vectors: the end-point loop of this serial arm has {len(want)} (one per link, then "
            "the end point); closed loops of other mechanisms are not supported",
        )
    for expected in want:
        n, f = lines.next("a polygon vector")
        if [x.upper() for x in f] != [x.upper() for x in expected]:
            raise lines.fail(
                n,
                f"vector {short_text(', '.join(f), 60)}: expected {', '.join(expected)}: the polygon must be "
                "the end-point loop of the serial arm (a closed loop of another mechanism is not supported)",
            )
    return [f"TH{link.element}" for link in links]


def _centres(lines: _Lines, links: tuple[SeedLink, ...]) -> None:
    for k, link in enumerate(links):
        n, f = lines.next(f"the centre of mass of element {link.element}")
        if _element(lines, n, f[0]) != link.element or len(f) != 2:
            raise lines.fail(n, f"expected 'EL. {link.element}, {k + 1} VECTORS'")
        match = re.fullmatch(r"(\d+)\s+VECTORS?", f[1], flags=re.IGNORECASE)
        if match is None or int(match.group(1)) != k + 1:
            raise lines.fail(n, f"element {link.element}: its centre of mass is a sum of {k + 1} vectors")
        want = [["+", "P", f"LL{p.element}", f"TH{p.element}"] for p in links[:k]]
        want.append(["+", "P", f"LG{link.element}", f"TH{link.element}"])
        for expected in want:
            n, v = lines.next("a centre-of-mass vector")
            if [x.upper() for x in v] != expected:
                raise lines.fail(n, f"element {link.element} centre of mass: expected {', '.join(expected)}")


def _joints(lines: _Lines, links: tuple[SeedLink, ...]) -> None:
    n, count = lines.count("JOINT")
    if count != len(links):
        raise lines.fail(n, f"{count} joints: a serial arm of {len(links)} links has {len(links)}")
    parent = 1
    for link in links:
        n, f = lines.next(f"the joint of element {link.element}")
        _fields(lines, n, f, 5, "joint (element a, element b, type, distance on a, distance on b)")
        at_parent = "0" if parent == 1 else f"LL{parent}"
        if [f[0], f[1]] != [str(parent), str(link.element)]:
            raise lines.fail(
                n, f"joint {short_text(', '.join(f), 60)}: expected elements {parent}, {link.element}"
            )
        if f[2].upper() != "RJ":
            raise lines.fail(n, f"joint type {short_text(f[2], 20)}: only revolute joints (RJ) are supported")
        if f[3].upper() != at_parent or f[4] not in ("0", "0.0"):
            raise lines.fail(
                n,
                f"joint {parent}-{link.element}: expected at {at_parent} on element {parent} and 0 on "
                f"element {link.element} (each link's origin at the end of the previous one)",
            )
        parent = link.element


def _loads(lines: _Lines, links: tuple[SeedLink, ...]) -> tuple[str, ...]:
    """External torques and forces; return the force inputs' names (x then y of the payload)."""
    n, count = lines.count("EXTERNAL TORQUE")
    for _ in range(count):
        n, f = lines.next("an external torque")
        _fields(lines, n, f, 3, "external torque (element, name, value)")
        if _element(lines, n, f[0]) not in {link.element for link in links}:
            raise lines.fail(n, f"external torque {short_text(f[1], 20)}: element {f[0]} is not a link")
    n, count = lines.count("EXTERNAL FORCE")
    last = links[-1]
    forces = []
    for _ in range(count):
        n, f = lines.next("an external force")
        _fields(lines, n, f, 4, "external force (element, name, direction angle, distance)")
        if _element(lines, n, f[0]) != last.element or f[3].upper() != f"LL{last.element}":
            raise lines.fail(
                n,
                f"external force {short_text(f[1], 20)}: flexpin takes forces at the end point only "
                f"(element {last.element} at LL{last.element})",
            )
        try:
            angle = float(f[2])
        except ValueError:
            raise lines.fail(
                n, f"external force {f[1]} angle: {short_text(f[2], 40)} is not a number"
            ) from None
        forces.append((f[1], angle, n))
    n, count = lines.count("FORCE/ ?TORQUE INPUT")
    n, names = lines.next("the force/torque input names")
    _fields(lines, n, names, count, "FORCE/TORQUE INPUTS")
    if len(names) > 2:
        raise lines.fail(n, "more than 2 force inputs: a planar payload has x and y")
    by_name = {name: (angle, line) for name, angle, line in forces}
    for axis, name in enumerate(names):
        if name not in by_name:
            raise lines.fail(n, f"force input {short_text(name, 20)} is none of the external forces")
        angle, line = by_name[name]
        if abs(angle - axis * math.pi / 2) > _ANGLE_TOL:
            raise lines.fail(
                line,
                f"external force {name}: force input {axis + 1} is the payload's {'xy'[axis]} component "
                f"(angle {axis * math.pi / 2:.4g}), got angle {angle}",
            )
    if lines.i != len(lines.rows):
        raise lines.fail(lines.rows[lines.i][0], "unexpected line after the force/torque inputs")
    return tuple(names)


def sys_urdf(system: SeedSystem) -> str:
    """The arm as URDF text: revolute joints ``j<k>`` about z, link x along the link, end frame ``tip``."""
    out = ['<?xml version="1.0"?>', '<robot name="seed_sys">', '  <link name="base"/>']
    parent, offset = "base", 0.0
    for link in system.links:
        i = link.inertia_kg_m2
        out += [
            f'  <joint name="j{link.element}" type="revolute">',
            f'    <parent link="{parent}"/><child link="{link.name}"/>',
            f'    <origin xyz="{offset!r} 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>',
            '    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="100"/>',
            "  </joint>",
            f'  <link name="{link.name}">',
            f'    <inertial><origin xyz="{link.com_m!r} 0 0"/><mass value="{link.mass_kg!r}"/>',
            f'      <inertia ixx="1.0e-5" ixy="0" ixz="0" iyy="{i!r}" iyz="0" izz="{i!r}"/></inertial>',
            f'    <visual><origin xyz="{link.length_m / 2!r} 0 0"/>'
            f'<geometry><box size="{link.length_m!r} 0.02 0.02"/></geometry></visual>',
            "  </link>",
        ]
        parent, offset = link.name, link.length_m
    out += [
        '  <joint name="tip_joint" type="fixed">',
        f'    <parent link="{parent}"/><child link="tip"/><origin xyz="{offset!r} 0 0" rpy="0 0 0"/>',
        "  </joint>",
        '  <link name="tip"/>',
        "</robot>",
    ]
    return "\n".join(out) + "\n"
