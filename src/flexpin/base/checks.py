"""The one check of a number given by a user: a finite real within bounds, or an error naming where it is.

Every stage takes numbers from outside (study files, ``--set``, Python arguments, robot descriptions);
each is checked here, with the error class of the stage (a study key: ``StudyError``; an FE model
property: ``ModelError``), so that a bad value never travels on as NaN, infinity or a foreign exception.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from flexpin.errors import FlexpinError, StudyError, digits, short_text

__all__ = ["number", "is_number"]


def is_number(value: Any) -> bool:
    """Whether ``value`` is a real number (Python or numpy int or float; ``bool`` is not)."""
    return isinstance(value, _REALS) and not isinstance(value, bool | np.bool_)


_REALS = (int, float, np.integer, np.floating)


def number(
    value: Any,
    where: str,
    *,
    low: float | None = 0.0,
    strict: bool = True,
    high: float | None = None,
    error: type[FlexpinError] = StudyError,
    key: str | None = None,
) -> float:
    """``value`` as a finite float with ``low < value`` (``<=`` unless ``strict``) and ``value < high``.

    Args:
        value: The number given (Python or numpy int or float; a bool is refused).
        where: What it is, e.g. the dotted study key ``"section.area_m2"``; named in the message and
            kept as the error's ``key`` unless ``key`` is given.
        low: The lower bound, or ``None``.
        strict: Whether ``low`` itself is refused.
        high: The (exclusive) upper bound, or ``None``.
        error: The exception class to raise.
        key: The error's ``key`` (default ``where``).

    Returns:
        The value as a float.

    Raises:
        FlexpinError: Of class ``error``: not a number, not finite (also an integer too large for a
            float), or out of bounds.
    """
    key = where if key is None else key
    if not is_number(value):
        raise error(f"{where} must be a number, got {short_text(value)}", key=key)
    try:
        x = float(value)
    except OverflowError:
        raise error(f"{where} must be finite, got an integer of {digits(value)} digits", key=key) from None
    if not math.isfinite(x):
        raise error(f"{where} must be finite, got {value!r}", key=key)
    if low is not None and (x <= low if strict else x < low):
        bound = "positive" if low == 0.0 and strict else f"{'>' if strict else '>='} {low:g}"
        raise error(f"{where} must be {bound}, got {value!r}", key=key)
    if high is not None and x >= high:
        raise error(f"{where} must be < {high:g}, got {value!r}", key=key)
    return x
