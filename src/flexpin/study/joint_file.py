"""The joint-trajectory file of ``trajectory.kind = "joint_file"``: a CSV table of joint angles over time.

Format: a header row ``t_s,<joint>,...`` naming one column per moving joint as the URDF names it,
optionally followed by ``<joint>_v`` [rad/s] and ``<joint>_a`` [rad/s^2] columns (for every joint or for
none); then one row per instant, times strictly increasing. Blank lines and lines starting with ``#``
are skipped. Every problem is a :class:`~flexpin.errors.StudyError` naming the file, line and column.
"""

from __future__ import annotations

import csv
import io
import math
import re

import numpy as np

from flexpin.base.arrays import readonly
from flexpin.errors import StudyError
from flexpin.study import ranges as rg
from flexpin.study.spec import JointTable

__all__ = ["parse_joint_file", "wrap_problem", "too_close", "outside", "MAX_ROWS", "WRAP_STEPS"]

#: The most data rows a joint file may hold.
MAX_ROWS = 1_000_000

#: A number as a CSV cell writes it: ASCII digits, an optional point and exponent (Python's float()
#: also takes ``1_0`` and other scripts' digits).
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")

#: The values a column may hold: times, angles (as the study's poses), rates and accelerations.
TIME_S = rg.Range(0.0, rg.HOLD_S.high, "s")
RATE = rg.Range(0.0, 1e6, "rad/s (m/s)", symmetric=True)
ACCELERATION = rg.Range(0.0, 1e12, "rad/s^2 (m/s^2)", symmetric=True)
#: The smallest time step between two rows [s] (the spline's rates go with its inverse).
MIN_STEP_S = rg.TIME_STEP_S.low


def _fail(source: str, line: int | None, text: str) -> StudyError:
    where = f"{source}, line {line}" if line is not None else source
    return StudyError(f"trajectory.file {where}: {text}", key="trajectory.file")


def _header(source: str, line: int, cells: list[str]) -> tuple[list[str], dict[str, int], dict[str, int]]:
    """The joint names in order and the columns of their rates and accelerations."""
    names = [c.strip() for c in cells]
    if not names or names[0] != "t_s":
        raise _fail(source, line, f"the header must start with 't_s', got {names[0]!r}" if names else "empty")
    seen: set[str] = set()
    for name in names[1:]:
        if not name:
            raise _fail(source, line, "an empty column name in the header")
        if name in seen:
            raise _fail(source, line, f"column {name!r} appears twice")
        seen.add(name)
    joints = [n for n in names[1:] if not (n.endswith(("_v", "_a")) and n[:-2] in seen)]
    if not joints:
        raise _fail(source, line, "the header names no joint column after 't_s'")
    rates = {n[:-2]: i for i, n in enumerate(names) if n.endswith("_v") and n[:-2] in joints}
    accs = {n[:-2]: i for i, n in enumerate(names) if n.endswith("_a") and n[:-2] in joints}
    for what, cols in (("_v", rates), ("_a", accs)):
        if cols and set(cols) != set(joints):
            missing = sorted(set(joints) - set(cols))
            raise _fail(
                source, line, f"give '<joint>{what}' columns for every joint or none: missing {missing}"
            )
    if accs and not rates:
        raise _fail(source, line, "'<joint>_a' columns need '<joint>_v' columns too")
    return joints, rates, accs


def too_close(time_s: np.ndarray) -> int | None:
    """The first row less than :data:`MIN_STEP_S` after the previous one (within the decimals' rounding)."""
    close = np.flatnonzero(np.diff(time_s) < MIN_STEP_S * (1.0 - 1e-6))
    return int(close[0]) + 1 if close.size else None


def outside(values: np.ndarray, rng: rg.Range) -> int | None:
    """The flat index of the first of ``values`` outside ``rng`` (``None``: all inside)."""
    x = np.asarray(values).ravel()
    bad = np.flatnonzero(np.abs(x) > rng.high if rng.symmetric else (x < rng.low) | (x > rng.high))
    return int(bad[0]) if bad.size else None


def _column_range(name: str, joints: list[str]) -> rg.Range:
    """The values a column may hold: its time, a joint's angle, rate or acceleration."""
    if name == "t_s":
        return TIME_S
    if name.endswith(("_v", "_a")) and name[:-2] in joints:
        return RATE if name.endswith("_v") else ACCELERATION
    return rg.JOINT_Q


def parse_joint_file(data: bytes, source: str) -> JointTable:
    """Parse a joint-trajectory CSV file.

    Args:
        data: The file's bytes.
        source: Its name, for messages.

    Returns:
        The :class:`~flexpin.study.spec.JointTable` (angles as given; joint names checked against the
        arm later, when the arm is known).

    Raises:
        StudyError: Not UTF-8 text, no header, a short or long row, a value that is not a finite number,
            times not strictly increasing, fewer than 2 rows or more than :data:`MAX_ROWS`.
    """
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise _fail(source, None, f"not UTF-8 text (byte {exc.start})") from None
    reader = csv.reader(io.StringIO(text))
    header = None
    rows: list[list[float]] = []
    lines: list[int] = []
    for line, cells in enumerate(reader, start=1):
        if not cells or not "".join(cells).strip() or cells[0].lstrip().startswith("#"):
            continue
        if header is None:
            header = cells
            joints, rates, accs = _header(source, line, cells)
            width = len(cells)
            continue
        if len(cells) != width:
            raise _fail(source, line, f"{len(cells)} values, the header has {width} columns")
        row = []
        for name, cell in zip(header, cells, strict=True):
            try:
                x = float(cell)
            except ValueError:
                raise _fail(
                    source, line, f"column {name.strip()!r}: {cell.strip()[:40]!r} is not a number"
                ) from None
            if not math.isfinite(x):
                raise _fail(source, line, f"column {name.strip()!r}: {cell.strip()!r} is not a finite number")
            if not _NUMBER.fullmatch(cell.strip()):
                raise _fail(
                    source,
                    line,
                    f"column {name.strip()!r}: {cell.strip()[:40]!r} is not a plain decimal number",
                )
            row.append(x)
        rows.append(row)
        lines.append(line)
        if len(rows) > MAX_ROWS:
            raise _fail(source, line, f"more than {MAX_ROWS} rows")
    if header is None:
        raise _fail(source, None, "no header row 't_s,<joint>,...'")
    if len(rows) < 2:
        raise _fail(source, None, f"{len(rows)} data row(s); at least 2 are needed")
    table = np.asarray(rows)
    t = table[:, 0]
    bad = np.flatnonzero(np.diff(t) <= 0.0)
    if bad.size:
        k = int(bad[0]) + 1
        what = "repeats" if t[k] == t[k - 1] else "is before"
        raise _fail(
            source,
            lines[k],
            f"column 't_s': {t[k]:g} {what} the previous time {t[k - 1]:g} (times must strictly increase)",
        )
    k = too_close(t)
    if k is not None:
        raise _fail(
            source,
            lines[k],
            f"column 't_s': {t[k]:.17g} is {t[k] - t[k - 1]:.3g} s after the previous time; rows at least "
            f"{MIN_STEP_S:g} s apart are accepted",
        )
    names = [c.strip() for c in header]
    for c, name in enumerate(names):
        rng = _column_range(name, joints)
        k = outside(table[:, c], rng)
        if k is not None:
            raise _fail(source, lines[k], f"column {name!r}: {table[k, c]:g} is outside {rng.text()}")
    q = table[:, [names.index(j) for j in joints]]
    v = table[:, [rates[j] for j in joints]] if rates else None
    a = table[:, [accs[j] for j in joints]] if accs else None
    return JointTable(
        source=source,
        names=tuple(joints),
        time_s=readonly(t),
        q=readonly(q),
        v=None if v is None else readonly(v),
        a=None if a is None else readonly(a),
        lines=tuple(lines),
    )


#: A periodic table's last row wraps to its first: that step may be at most this many times the
#: column's largest step between rows.
WRAP_STEPS = 3.0


def wrap_problem(q: np.ndarray, names: tuple[str, ...]) -> str:
    """Why the rows q (n, joints) are not one period of a cycle (``""``: their last row wraps to the first).

    Either a column jumps from the last row to the first by more than :data:`WRAP_STEPS` times its
    largest step between rows (a move, not a cycle), or the last row repeats the first while the motion
    goes on on both sides of it (a period's rows do not repeat the first at the end: the repeat would be
    a halt; a dwell across the wrap is at rest on one side).
    """
    q = np.asarray(q, dtype=float)
    steps = np.abs(np.diff(q, axis=0)).max(axis=0)
    wrap = np.abs(q[0] - q[-1])
    tiny = 1e-6 * float(steps.max())  # a step this small is none (sin(2 pi) is not 0 in floating point)
    moving_first, moving_last = np.abs(q[1] - q[0]).max() > tiny, np.abs(q[-1] - q[-2]).max() > tiny
    if wrap.max() <= tiny and moving_first and moving_last:
        return (
            "its last row repeats its first (one period's rows end one step before the first: drop the "
            "last row)"
        )
    over = wrap - WRAP_STEPS * steps - 1e-12 * max(1.0, float(np.abs(q).max()))
    if np.any(over > 0):
        c = int(np.argmax(over))
        return (
            f"column {names[c]!r} steps by {wrap[c]:.4g} from the last row back to the first, against at "
            f"most {steps[c]:.4g} between rows: the rows are not one period of a cycle (periodic = false "
            "for a move)"
        )
    return ""
