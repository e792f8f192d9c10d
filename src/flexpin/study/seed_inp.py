"""Read and write the seed paper's input file format (its File 1, ``M2L.INP``).

Layout: a first line ``STEPS, INPUTS``; then for each step a line ``K, T=t`` followed by one line per
input: ``3, position, velocity, acceleration`` for a kinematic input (an end-point coordinate: x, then
y, then z) or ``1, value`` for a force/torque input (a payload component: Fx, then Fy, then Fz). The
samples cover one period of a periodic motion at equal steps; the task path carries them to any other
number of samples by trigonometric interpolation (:func:`flexpin.base.fourier.resample`), exact for
band-limited signals such as the seed's circle.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.errors import StudyError, short_text
from flexpin.study.files import read_file

__all__ = ["SeedInput", "read_seed_inp", "parse_seed_inp", "write_seed_inp"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SeedInput:
    """The sampled end-point motion and payload of an INP file.

    Attributes:
        time_s: (N,) sample instants [s], equally spaced from 0.
        period_s: The period, N times the step [s].
        position_m, velocity_m_s, acceleration_m_s2: (N, 3) end-point motion (missing coordinates 0).
        payload_force_n: (N, 3) payload force on the end point (missing components 0) [N].
    """

    time_s: FloatArray
    period_s: float
    position_m: FloatArray
    velocity_m_s: FloatArray
    acceleration_m_s2: FloatArray
    payload_force_n: FloatArray


def _fail(path: Path, line: int, what: str) -> StudyError:
    return StudyError(f"{path}:{line}: {what}", key="trajectory.file")


def read_seed_inp(path: str | os.PathLike[str]) -> SeedInput:
    """Parse an INP file.

    Args:
        path: The file.

    Returns:
        Its samples.

    Raises:
        StudyError: Missing file, or a malformed line (the message names file and line).
    """
    src = Path(path)
    return parse_seed_inp(read_file(src, "seed input file", "trajectory.file"), src)


#: The most steps and inputs per step of a File 1.
MAX_STEPS, MAX_INPUTS = 10**6, 6
#: The fewest steps (the study's ``trajectory.samples`` minimum).
MIN_STEPS = 4
#: Bounds of the file's values: |position| [m], |velocity| [m/s], |acceleration| [m/s^2], |force| [N].
POSITION_LIMIT_M, VELOCITY_LIMIT_M_S, ACCELERATION_LIMIT_M_S2, FORCE_LIMIT_N = 1e3, 1e6, 1e12, 1e8
#: The period N dt must lie in [60 / 1e6, 60 / 1e-6] s (the range of ``trajectory.speed_cpm``).
PERIOD_RANGE_S = (6e-5, 6e7)


def parse_seed_inp(data: bytes, src: Path) -> SeedInput:
    """Parse the bytes of an INP file.

    Args:
        data: The file's bytes (UTF-8 or ASCII text; a byte-order mark is accepted).
        src: Where they come from, for the messages.

    Returns:
        Its samples.

    Raises:
        StudyError: A malformed line or a value out of range (the message names file and line).
    """
    try:
        lines = data.decode("utf-8-sig").splitlines()
    except UnicodeDecodeError as exc:
        raise _fail(src, data[: exc.start].count(b"\n") + 1, f"not UTF-8 text ({exc.reason})") from None
    rows = [(k + 1, ln.strip()) for k, ln in enumerate(lines) if ln.strip() and ln.strip() != "..."]
    if not rows:
        raise _fail(src, 1, "empty file")

    def numbers(lineno: int, text: str) -> list[float]:
        try:
            values = [float(x) for x in text.replace(",", " ").split()]
        except ValueError:
            raise _fail(src, lineno, f"expected numbers, found {short_text(text)}") from None
        if not all(math.isfinite(v) for v in values):
            raise _fail(src, lineno, f"a value is not finite: {short_text(text)}")
        return values

    steps, inputs = _head(src, *rows[0])
    need = 1 + steps * (inputs + 1)
    if len(rows) < need:
        raise _fail(src, rows[-1][0], f"file ends early: {steps} steps of {inputs} inputs need {need} lines")
    times: list[float] = []
    kinematic: list[Any] = []
    forces: list[Any] = []
    step_lines: list[int] = []
    pos = 1
    for step in range(steps):
        lineno, text = rows[pos]
        label, _, time_text = text.partition(",")
        if not time_text.strip().upper().startswith("T="):
            raise _fail(src, lineno, f"expected '{step + 1}, T=<time>', found {short_text(text)}")
        t_values = numbers(lineno, time_text.strip()[2:])
        if len(t_values) != 1:
            raise _fail(src, lineno, f"expected one time after 'T=', found {short_text(time_text.strip())}")
        times.append(t_values[0])
        step_lines.append(lineno)
        kin, frc = [], []
        for k in range(inputs):
            lineno, text = rows[pos + 1 + k]
            vals = numbers(lineno, text)
            if vals and vals[0] == 3 and len(vals) == 4:
                _check_limits(src, lineno, vals[1:])
                kin.append(vals[1:])
            elif vals and vals[0] == 1 and len(vals) == 2:
                if abs(vals[1]) > FORCE_LIMIT_N:
                    raise _fail(src, lineno, f"force {vals[1]:g} N beyond {FORCE_LIMIT_N:g} N")
                frc.append(vals[1])
            else:
                raise _fail(src, lineno, "an input line is '3, pos, vel, acc' or '1, value'")
        if len(kin) > 3 or len(frc) > 3:
            raise _fail(src, lineno, "at most 3 kinematic and 3 force inputs")
        if not kin:
            raise _fail(src, step_lines[-1], "a step needs at least one kinematic input '3, pos, vel, acc'")
        if step and (len(kin), len(frc)) != (len(kinematic[0]), len(forces[0])):
            raise _fail(
                src,
                step_lines[-1],
                f"step {step + 1} has {len(kin)} kinematic and {len(frc)} force inputs, step 1 has "
                f"{len(kinematic[0])} and {len(forces[0])}: every step must give the same inputs",
            )
        kinematic.append(kin)
        forces.append(frc)
        pos += inputs + 1
    t = _check_times(src, np.asarray(times), step_lines)
    n, dt = len(t), float(t[1] - t[0])
    kin_arr = np.zeros((n, 3, 3))
    k_count = len(kinematic[0])
    kin_arr[:, :k_count, :] = np.asarray(kinematic)
    f_arr = np.zeros((n, 3))
    f_arr[:, : len(forces[0])] = np.asarray(forces)
    return SeedInput(
        time_s=t,
        period_s=float(n * dt),
        position_m=kin_arr[:, :, 0],
        velocity_m_s=kin_arr[:, :, 1],
        acceleration_m_s2=kin_arr[:, :, 2],
        payload_force_n=f_arr,
    )


def _head(src: Path, lineno: int, text: str) -> tuple[int, int]:
    """STEPS and INPUTS of the first line: integers in 4..MAX_STEPS and 1..MAX_INPUTS."""
    parts = text.replace(",", " ").split()
    if len(parts) != 2:
        raise _fail(src, lineno, f"first line must be 'STEPS, INPUTS', found {short_text(text)}")
    out = []
    for name, part, low, high in (
        ("STEPS", parts[0], MIN_STEPS, MAX_STEPS),
        ("INPUTS", parts[1], 1, MAX_INPUTS),
    ):
        try:
            value = int(part)
        except ValueError:
            raise _fail(src, lineno, f"{name} must be an integer, found {short_text(part)}") from None
        if not low <= value <= high:
            need = " (the analysis needs at least 4 samples per period)" if name == "STEPS" else ""
            raise _fail(src, lineno, f"{name} must lie in {low}..{high}, found {short_text(part)}{need}")
        out.append(value)
    return out[0], out[1]


def _check_limits(src: Path, lineno: int, values: list[float]) -> None:
    """A kinematic input's position, velocity and acceleration within the bounds."""
    for value, limit, what in zip(
        values,
        (POSITION_LIMIT_M, VELOCITY_LIMIT_M_S, ACCELERATION_LIMIT_M_S2),
        ("position [m]", "velocity [m/s]", "acceleration [m/s^2]"),
        strict=True,
    ):
        if abs(value) > limit:
            raise _fail(src, lineno, f"{what} {value:g} beyond {limit:g}")


def _check_times(src: Path, t: NDArray[np.float64], lines: list[int]) -> NDArray[np.float64]:
    """The step times: from 0, equally spaced, the period within ``PERIOD_RANGE_S``."""
    if abs(t[0]) > 1e-12:
        raise _fail(src, lines[0], f"the step times must start at 0, found T={t[0]:g}")
    dt = np.diff(t)
    if not dt[0] > 0.0:
        raise _fail(src, lines[1], "the step times must increase")
    bad = np.flatnonzero(~np.isclose(dt, dt[0], rtol=1e-6, atol=0.0))
    if bad.size:
        k = int(bad[0]) + 1
        raise _fail(src, lines[k], f"the step times must be equally spaced: T={t[k]:g} after T={t[k - 1]:g}")
    period = len(t) * float(dt[0])
    low, high = PERIOD_RANGE_S
    if not low <= period <= high:
        raise _fail(src, lines[1], f"the period {period:g} s lies outside [{low:g}, {high:g}] s")
    return t


def write_seed_inp(
    path: str | os.PathLike[str],
    time_s: FloatArray,
    position_m: FloatArray,
    velocity_m_s: FloatArray,
    acceleration_m_s2: FloatArray,
    payload_force_n: FloatArray,
    dims: int = 2,
) -> None:
    """Write samples in the INP format (``dims`` coordinates and payload components).

    Args:
        path: Destination file.
        time_s: (N,) instants [s].
        position_m: (N, 3) end-point position [m].
        velocity_m_s: (N, 3) end-point velocity [m/s].
        acceleration_m_s2: (N, 3) end-point acceleration [m/s^2].
        payload_force_n: (N, 3) payload force [N].
        dims: How many coordinates (2 for a planar arm in x-y).
    """

    def g(x: float) -> str:
        return f"{float(x) + 0.0:.12g}"  # + 0.0 turns -0.0 into 0

    out = [f"{len(time_s)}, {2 * dims}"]
    for k, t in enumerate(time_s):
        out.append(f"{k + 1}, T={t:.9g}")
        for d in range(dims):
            out.append(f"3, {g(position_m[k, d])}, {g(velocity_m_s[k, d])}, {g(acceleration_m_s2[k, d])}")
        for d in range(dims):
            out.append(f"1, {g(payload_force_n[k, d])}")
    Path(path).write_text("\n".join(out) + "\n")
