"""Value checks of the study parser: each raises :class:`StudyError` naming the dotted key.

Numbers are checked against their range (:mod:`flexpin.study.ranges`), strings against a length cap,
and the Python-side spellings of a value are accepted alike: numpy scalars (``np.float64``,
``np.int64``, ``np.bool_``), tuples and 1-D arrays for lists, :class:`pathlib.Path` for paths. What the
checks return is plain Python (the resolved study is JSON).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from flexpin.base import checks
from flexpin.errors import StudyError, nearest, short_text
from flexpin.study.ranges import MAX_LIST, MAX_STRING, IntRange, Range

__all__ = [
    "number",
    "bounded",
    "integer",
    "boolean",
    "choice",
    "vector",
    "string",
    "path_string",
    "sequence",
    "table",
    "check_keys",
]


def number(
    value: Any, key: str, *, low: float | None = 0.0, strict: bool = True, high: float | None = None
) -> float:
    """Return ``value`` as a finite float with ``low < value`` (``<=`` if not strict) and ``value < high``."""
    return checks.number(value, key, low=low, strict=strict, high=high, error=StudyError)


def bounded(value: Any, key: str, rng: Range) -> float:
    """Return ``value`` as a finite float within ``rng`` (the message states the accepted range)."""
    x = checks.number(value, key, low=None, error=StudyError)
    if rng.contains(x):
        return x
    if not rng.symmetric and rng.low > 0.0 and x <= 0.0:
        raise StudyError(f"{key} must be positive, got {value!r} (accepted: {rng.text()})", key=key)
    raise StudyError(f"{key} must lie in {rng.text()}, got {value!r}", key=key)


def integer(value: Any, key: str, low: int | IntRange, high: int | None = None) -> int:
    """Return ``value`` as an int in ``[low, high]`` (Python or numpy integer; a bool is refused)."""
    if isinstance(low, IntRange):
        low, high = low.low, low.high  # type: ignore[attr-defined]
    if not checks.is_number(value) or isinstance(value, float | np.floating):
        raise StudyError(f"{key} must be an integer, got {short_text(value)}", key=key)
    n = int(value)
    if n < low:
        raise StudyError(f"{key} must be >= {low}, got {short_text(n)}", key=key)
    if high is not None and n > high:
        raise StudyError(f"{key} must be <= {high}, got {short_text(n)}", key=key)
    return n


def boolean(value: Any, key: str) -> bool:
    """Return ``value`` as a bool (Python or numpy bool)."""
    if not isinstance(value, bool | np.bool_):
        raise StudyError(f"{key} must be true or false, got {short_text(value)}", key=key)
    return bool(value)


def string(value: Any, key: str) -> str:
    """Return ``value`` if it is a non-empty string of at most ``MAX_STRING`` characters."""
    if not isinstance(value, str) or not value:
        raise StudyError(f"{key} must be a non-empty string, got {short_text(value)}", key=key)
    if len(value) > MAX_STRING:
        raise StudyError(f"{key} is {len(value)} characters long; at most {MAX_STRING} are accepted", key=key)
    if "\0" in value:
        raise StudyError(f"{key} must not contain a NUL character, got {short_text(value)}", key=key)
    return value


def path_string(value: Any, key: str) -> str:
    """A path given as a string or an ``os.PathLike`` (a :class:`pathlib.Path`), as a string."""
    if isinstance(value, os.PathLike):
        value = os.fspath(value)
        if isinstance(value, bytes):
            raise StudyError(f"{key} must be a text path, got bytes", key=key)
    return string(value, key)


def sequence(value: Any, key: str, what: str = "a list") -> list[Any]:
    """``value`` as a list: a list, a tuple or a 1-D numpy array, of at most ``MAX_LIST`` entries."""
    if isinstance(value, np.ndarray) and value.ndim == 1:
        value = value.tolist()
    if not isinstance(value, list | tuple):
        raise StudyError(f"{key} must be {what}, got {short_text(value)}", key=key)
    if len(value) > MAX_LIST:
        raise StudyError(f"{key} has {len(value)} entries; at most {MAX_LIST} are accepted", key=key)
    return list(value)


def choice(value: Any, key: str, choices: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``choices``."""
    options = tuple(choices)
    if not isinstance(value, str) or value not in options:
        hint = nearest(value, options) if isinstance(value, str) else None
        tip = f" (did you mean {hint!r}?)" if hint else ""
        raise StudyError(f"{key} must be one of {', '.join(options)}, got {short_text(value)}{tip}", key=key)
    return value


def vector(
    value: Any, key: str, size: int | None = 3, *, nonzero: bool = False, rng: Range | None = None
) -> list[float]:
    """Return ``value`` as a list of finite floats (of length ``size`` when given), each within ``rng``.

    A list, a tuple or a 1-D numpy array is accepted. With ``nonzero`` the vector is a direction: its
    length must be at least 1e-6 (it is normalised later).
    """
    want = f"{size} numbers" if size is not None else "a list of numbers"
    items = sequence(value, key, want)
    if size is not None and len(items) != size:
        raise StudyError(f"{key} must be {want}, got {short_text(value)}", key=key)
    out = [bounded(x, key, rng) if rng is not None else number(x, key, low=None) for x in items]
    if nonzero and math.sqrt(sum(x * x for x in out)) < 1e-6:
        raise StudyError(
            f"{key} must not be the zero vector (length >= 1e-6), got {short_text(out)}", key=key
        )
    return out


def table(value: Any, key: str) -> dict[str, Any]:
    """Return ``value`` if it is a table (a mapping with string keys)."""
    if not isinstance(value, Mapping):
        raise StudyError(f"{key} must be a table, got {short_text(value)}", key=key)
    for k in value:
        if not isinstance(k, str):
            raise StudyError(f"{key}: the key {short_text(k)} is not a string", key=key)
    return dict(value)


def check_keys(tab: Mapping[str, Any], valid: Iterable[str], where: str) -> None:
    """Raise on the first key of ``tab`` not in ``valid``, suggesting the nearest valid key."""
    options = tuple(valid)
    for k in tab:
        if k not in options:
            name = f"{where}.{k}" if where else str(k)
            hint = nearest(k, options) if isinstance(k, str) else None
            tip = f"; did you mean {(where + '.' if where else '') + hint!r}?" if hint else ""
            raise StudyError(
                f"unknown study key {short_text(name)}{tip} (valid: {', '.join(options)})",
                key=name if len(name) <= MAX_STRING else name[:MAX_STRING],
            )
