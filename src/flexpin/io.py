"""Result files: one atomic writer for every output (JSON, CSV, PNG, HTML), deterministic JSON, path checks.

Every file flexpin writes goes through :func:`atomic_write`: the bytes go to a temporary file in the
target's directory, which is flushed, synced and renamed over the target (``os.replace``, atomic on
POSIX). A failure or an interruption (``KeyboardInterrupt``, ``SystemExit`` from a signal) removes the
temporary file and leaves an existing target byte-identical.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

import numpy as np

from flexpin.errors import OutputError

__all__ = ["atomic_write", "write_json", "write_text", "json_text", "check_output_path", "to_plain"]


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


def check_output_path(path: str | os.PathLike[str]) -> Path:
    """Check that ``path`` can be written: its directory exists and is writable, it is not a directory.

    Writability is probed by creating (and removing) a temporary file in the directory, so the check
    also holds for read-only file systems and for the superuser.

    Raises:
        OutputError: Missing or unwritable directory, or the path is a directory.
    """
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise OutputError(f"output {str(p)!r} is a directory; give a file name")
    if not parent.is_dir():
        raise OutputError(f"output directory {str(parent)!r} of {str(p)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise OutputError(f"output directory {str(parent)!r} of {str(p)!r} is not writable")
    try:
        with tempfile.TemporaryFile(dir=parent, prefix=f".{p.name}.", suffix=".probe"):
            pass
    except OSError as exc:
        raise OutputError(
            f"output directory {str(parent)!r} of {str(p)!r} is not writable: {exc.strerror or exc}"
        ) from None
    return p


def atomic_write(path: str | os.PathLike[str], content: str | bytes | Callable[[IO[bytes]], None]) -> Path:
    """Write ``content`` to ``path`` atomically: temporary file in the same directory, then rename.

    The file gets the usual permissions (``0o666`` minus the umask), not ``mkstemp``'s private ``0o600``.
    On any exception, including ``KeyboardInterrupt`` and ``SystemExit``, the temporary file is removed
    and an existing ``path`` is left untouched.

    Args:
        path: The destination.
        content: Text (written as UTF-8), bytes, or a function that writes into a binary stream
            (e.g. ``lambda f: fig.savefig(f, format="png")``).

    Returns:
        The path written.

    Raises:
        OutputError: The directory is missing or unwritable, or the write fails (disk full, ...).
    """
    target = check_output_path(path)
    folder = target.parent if str(target.parent) else Path(".")
    tmp: str | None = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
        with os.fdopen(fd, "wb") as stream:
            if callable(content):
                content(stream)
            else:
                stream.write(content.encode("utf-8") if isinstance(content, str) else content)
            stream.flush()
            os.fsync(stream.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
        tmp = None
    except OSError as exc:
        raise OutputError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from None
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
    return target


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write text (UTF-8) atomically; see :func:`atomic_write`."""
    return atomic_write(path, text)


def json_text(data: dict[str, Any]) -> str:
    """The JSON text flexpin writes: keys in insertion order, full float precision, no NaN, one newline.

    The same data always gives the same text (``json`` writes floats with ``repr``, the shortest
    round-tripping form), so a deterministic producer gives byte-identical files.
    """
    return json.dumps(to_plain(data), indent=1, allow_nan=False) + "\n"


def write_json(path: str | os.PathLike[str], data: dict[str, Any]) -> Path:
    """Write ``data`` as JSON atomically (:func:`json_text`, :func:`atomic_write`).

    NaN and infinity are refused before anything is written.

    Args:
        path: The output file.
        data: JSON-able data (numpy arrays allowed).

    Returns:
        The path written.
    """
    check_output_path(path)
    return atomic_write(path, json_text(data))
