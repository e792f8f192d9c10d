"""Read and write the seed paper's input file format (its File 1, ``M2L.INP``).

Layout: a first line ``STEPS, INPUTS``; then for each step a line ``K, T=t`` followed by one line per
input: ``3, position, velocity, acceleration`` for a kinematic input (an end-point coordinate: x, then
y, then z) or ``1, value`` for a force/torque input (a payload component: Fx, then Fy, then Fz). The
samples cover one period of a periodic motion at equal steps; the task path carries them to any other
number of samples by trigonometric interpolation (:func:`flexpin.base.fourier.resample`), exact for
band-limited signals such as the seed's circle.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from flexpin.errors import StudyError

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
    try:
        data = src.read_bytes()
    except OSError as exc:
        raise StudyError(f"cannot read seed input file {src}: {exc.strerror}", key="trajectory.file") from exc
    return parse_seed_inp(data, src)


def parse_seed_inp(data: bytes, src: Path) -> SeedInput:
    """Parse the bytes of an INP file.

    Args:
        data: The file's bytes (UTF-8 or ASCII text).
        src: Where they come from, for the messages.

    Returns:
        Its samples.

    Raises:
        StudyError: A malformed line (the message names file and line).
    """
    try:
        lines = data.decode("utf-8").splitlines()
    except UnicodeDecodeError as exc:
        raise _fail(src, data[: exc.start].count(b"\n") + 1, f"not UTF-8 text ({exc.reason})") from None
    rows = [(k + 1, ln.strip()) for k, ln in enumerate(lines) if ln.strip() and ln.strip() != "..."]
    if not rows:
        raise _fail(src, 1, "empty file")

    def numbers(lineno: int, text: str) -> list[float]:
        try:
            return [float(x) for x in text.replace(",", " ").split()]
        except ValueError:
            raise _fail(src, lineno, f"expected numbers, found {text!r}") from None

    head = numbers(*rows[0])
    if len(head) != 2 or head[0] < 1 or head[1] < 1:
        raise _fail(src, rows[0][0], "first line must be 'STEPS, INPUTS'")
    steps, inputs = int(head[0]), int(head[1])
    need = 1 + steps * (inputs + 1)
    if len(rows) < need:
        raise _fail(src, rows[-1][0], f"file ends early: {steps} steps of {inputs} inputs need {need} lines")
    times, kinematic, forces = [], [], []
    pos = 1
    for step in range(steps):
        lineno, text = rows[pos]
        label, _, time_text = text.partition(",")
        if not time_text.strip().upper().startswith("T="):
            raise _fail(src, lineno, f"expected '{step + 1}, T=<time>', found {text!r}")
        times.append(numbers(lineno, time_text.strip()[2:])[0])
        kin, frc = [], []
        for k in range(inputs):
            lineno, text = rows[pos + 1 + k]
            vals = numbers(lineno, text)
            if vals and vals[0] == 3 and len(vals) == 4:
                kin.append(vals[1:])
            elif vals and vals[0] == 1 and len(vals) == 2:
                frc.append(vals[1])
            else:
                raise _fail(src, lineno, "an input line is '3, pos, vel, acc' or '1, value'")
        if len(kin) > 3 or len(frc) > 3:
            raise _fail(src, lineno, "at most 3 kinematic and 3 force inputs")
        kinematic.append(kin)
        forces.append(frc)
        pos += inputs + 1
    t = np.asarray(times)
    n = len(t)
    dt = np.diff(t)
    if n < 2 or np.any(dt <= 0) or not np.allclose(dt, dt[0], rtol=1e-6) or abs(t[0]) > 1e-12:
        raise _fail(src, rows[1][0], "the step times must start at 0 and be equally spaced")
    kin_arr = np.zeros((n, 3, 3))
    k_count = len(kinematic[0])
    kin_arr[:, :k_count, :] = np.asarray(kinematic)
    f_arr = np.zeros((n, 3))
    f_arr[:, : len(forces[0])] = np.asarray(forces)
    return SeedInput(
        time_s=t,
        period_s=float(n * dt[0]),
        position_m=kin_arr[:, :, 0],
        velocity_m_s=kin_arr[:, :, 1],
        acceleration_m_s2=kin_arr[:, :, 2],
        payload_force_n=f_arr,
    )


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
