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

import numpy as np

from flexpin.base.arrays import readonly
from flexpin.errors import StudyError
from flexpin.study.spec import JointTable

__all__ = ["parse_joint_file", "MAX_ROWS"]

#: The most data rows a joint file may hold.
MAX_ROWS = 1_000_000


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
    names = [c.strip() for c in header]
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
