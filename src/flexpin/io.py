"""Result files: deterministic, atomic JSON writing (no NaN), and output-path checks."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from flexpin.errors import OutputError

__all__ = ["write_json", "check_output_path", "to_plain"]


def to_plain(x: Any, where: str = "") -> Any:
    """Turn numpy arrays and scalars into lists and floats; refuse NaN and infinity.

    Raises:
        OutputError: A value is not finite (naming where it sits).
    """
    if isinstance(x, dict):
        return {str(k): to_plain(v, f"{where}.{k}" if where else str(k)) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [to_plain(v, where) for v in x]
    if isinstance(x, np.ndarray):
        return to_plain(x.tolist(), where)
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, int | np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        if not math.isfinite(float(x)):
            raise OutputError(f"refusing to write a non-finite number at {where or 'top level'}")
        return float(x)
    if x is None or isinstance(x, str):
        return x
    if isinstance(x, Path):
        return str(x)
    raise OutputError(f"cannot write a {type(x).__name__} at {where or 'top level'} as JSON")


def check_output_path(path: str | Path) -> Path:
    """Check that ``path`` can be written: its directory exists and is writable, it is not a directory.

    Raises:
        OutputError: Missing or unwritable directory, or the path is a directory.
    """
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise OutputError(f"output {str(p)!r} is a directory")
    if not parent.is_dir():
        raise OutputError(f"output directory {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise OutputError(f"output directory {str(parent)!r} is not writable")
    return p


def write_json(path: str | Path, data: dict[str, Any]) -> Path:
    """Write ``data`` as JSON atomically (temporary file in the same directory, then ``os.replace``).

    Keys keep their insertion order (stable for a given producer); floats are written with full
    precision; NaN and infinity are refused, and then nothing is written.

    Args:
        path: The output file.
        data: JSON-able data (numpy arrays allowed).

    Returns:
        The path written.
    """
    p = check_output_path(path)
    text = json.dumps(to_plain(data), indent=1, allow_nan=False) + "\n"
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent if str(p.parent) else ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, p)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return p
