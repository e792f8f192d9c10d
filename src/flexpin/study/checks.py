"""Value checks of the study parser: each raises :class:`StudyError` naming the dotted key."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

from flexpin.base import checks
from flexpin.errors import StudyError, nearest

__all__ = ["number", "integer", "boolean", "choice", "vector", "string", "table", "check_keys"]


def number(
    value: Any, key: str, *, low: float | None = 0.0, strict: bool = True, high: float | None = None
) -> float:
    """Return ``value`` as a finite float with ``low < value`` (``<=`` if not strict) and ``value < high``."""
    return checks.number(value, key, low=low, strict=strict, high=high, error=StudyError)


def integer(value: Any, key: str, low: int, high: int | None = None) -> int:
    """Return ``value`` as an int in ``[low, high]`` (Python or numpy integer; a bool is refused)."""
    if not checks.is_number(value) or int(value) != value or isinstance(value, float):
        raise StudyError(f"{key} must be an integer, got {checks.short_repr(value)}", key=key)
    n = int(value)
    if n < low:
        raise StudyError(f"{key} must be >= {low}, got {n}", key=key)
    if high is not None and n > high:
        raise StudyError(f"{key} must be <= {high}, got {checks.short_repr(n)}", key=key)
    return n


def boolean(value: Any, key: str) -> bool:
    """Return ``value`` if it is a bool."""
    if not isinstance(value, bool):
        raise StudyError(f"{key} must be true or false, got {checks.short_repr(value)}", key=key)
    return value


def string(value: Any, key: str) -> str:
    """Return ``value`` if it is a non-empty string."""
    if not isinstance(value, str) or not value:
        raise StudyError(f"{key} must be a non-empty string, got {checks.short_repr(value)}", key=key)
    return value


def choice(value: Any, key: str, choices: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``choices``."""
    options = tuple(choices)
    if not isinstance(value, str) or value not in options:
        hint = nearest(str(value)[:100], options)
        tip = f" (did you mean {hint!r}?)" if hint else ""
        raise StudyError(
            f"{key} must be one of {', '.join(options)}, got {checks.short_repr(value)}{tip}", key=key
        )
    return value


def vector(value: Any, key: str, size: int | None = 3, *, nonzero: bool = False) -> list[float]:
    """Return ``value`` as a list of finite floats (of length ``size`` when given)."""
    if not isinstance(value, list | tuple) or (size is not None and len(value) != size):
        want = f"{size} numbers" if size is not None else "a list of numbers"
        raise StudyError(f"{key} must be {want}, got {checks.short_repr(value)}", key=key)
    out = [number(x, key, low=None) for x in value]
    if nonzero and math.sqrt(sum(x * x for x in out)) == 0.0:
        raise StudyError(f"{key} must not be the zero vector", key=key)
    return out


def table(value: Any, key: str) -> dict[str, Any]:
    """Return ``value`` if it is a table."""
    if not isinstance(value, Mapping):
        raise StudyError(f"{key} must be a table, got {checks.short_repr(value)}", key=key)
    return dict(value)


def check_keys(tab: Mapping[str, Any], valid: Iterable[str], where: str) -> None:
    """Raise on the first key of ``tab`` not in ``valid``, suggesting the nearest valid key."""
    options = tuple(valid)
    for k in tab:
        if k not in options:
            name = f"{where}.{k}" if where else k
            hint = nearest(str(k)[:100], options)
            tip = f"; did you mean {(where + '.' if where else '') + hint!r}?" if hint else ""
            raise StudyError(
                f"unknown study key {checks.short_repr(name)}{tip} (valid: {', '.join(options)})", key=name
            )
