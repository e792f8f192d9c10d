"""The one exception tree of flexpin.

Every error a user can cause is a :class:`FlexpinError`; the command line prints its message on one line
and exits with code 2. Anything else escaping is a bug (exit code 1). Subclasses keep the offending
values as attributes so that callers can react programmatically.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = [
    "FlexpinError",
    "StudyError",
    "RobotError",
    "FrameNotFound",
    "Unreachable",
    "Singular",
    "IKNotConverged",
    "NotConverged",
    "SingularStiffness",
    "ModelError",
    "OutputError",
    "UsageError",
    "ResourceError",
    "Infeasible",
    "nearest",
    "short_text",
    "one_line",
    "digits",
    "NEAREST_MAX_CHARS",
]

#: Names longer than this get no "did you mean" suggestion (difflib is quadratic in the length).
NEAREST_MAX_CHARS = 200


class FlexpinError(Exception):
    """Base class of the errors that a user's input can cause.

    Attributes:
        key: Where the bad value came from (a dotted study key such as ``"section.area_m2"``, a command
            line flag, an argument name), or ``None``.
    """

    def __init__(self, message: str, key: str | None = None) -> None:
        super().__init__(message)
        self.key = key


class StudyError(FlexpinError):
    """A study file or override is invalid: unknown key, wrong type, non-physical value."""


class RobotError(FlexpinError):
    """A robot description cannot be used: malformed URDF, closed loop, floating base, missing file."""


class FrameNotFound(RobotError):
    """A frame or link name is not in the model.

    Attributes:
        name: The name that was asked for.
        valid: The names that exist.
        key: The study key that named it (e.g. ``"robot.end_frame"``), or ``None``.
    """

    def __init__(self, name: str, valid: Iterable[str], what: str = "frame", key: str | None = None) -> None:
        self.name = name
        self.valid = tuple(valid)
        hint = nearest(name, self.valid)
        tip = f" (did you mean {hint!r}?)" if hint else ""
        where = f"{key}: " if key else ""
        listed = ", ".join(short_text(v, 80) for v in self.valid[:40]) + (
            f", ... ({len(self.valid)} in all)" if len(self.valid) > 40 else ""
        )
        super().__init__(f"{where}unknown {what} {short_text(name)}{tip}; the model has: {listed}", key=key)


class Unreachable(FlexpinError):
    """A path point lies outside the arm's workspace.

    Attributes:
        sample: Index of the offending sample.
        point_m: The target point [m].
    """

    def __init__(self, message: str, sample: int, point_m: Iterable[float]) -> None:
        super().__init__(message)
        self.sample = sample
        self.point_m = tuple(float(x) for x in point_m)


class Singular(FlexpinError):
    """The path passes through (or too near) a kinematic singularity: joint rates would be unbounded."""

    def __init__(self, message: str, sample: int) -> None:
        super().__init__(message)
        self.sample = sample


class IKNotConverged(FlexpinError):
    """Newton-Raphson inverse kinematics did not reach the tolerance within the allowed iterations."""

    def __init__(self, message: str, sample: int) -> None:
        super().__init__(message)
        self.sample = sample


class ModelError(FlexpinError):
    """A finite-element model is invalid: non-physical property, no elements, wrong load shape."""


class SingularStiffness(ModelError):
    """The stiffness matrix is singular: the structure is not restrained (a mechanism)."""


class UsageError(FlexpinError):
    """A command-line flag or a Python argument is invalid (wrong type, shape or range)."""


class NotConverged(FlexpinError):
    """An iteration (the deflection compensation) did not reach its tolerance: the message says why."""


class OutputError(FlexpinError):
    """An output file cannot be written (missing or unwritable directory)."""


class ResourceError(StudyError):
    """The study would need more memory than the machine has available (the estimate is refused).

    Attributes:
        key: The study key that drives the estimate (the one to change).
        need_bytes: The estimate [bytes].
        limit_bytes: The memory available to the analysis [bytes], or ``None`` (the estimate was not
            refused but the allocation failed).
    """

    def __init__(
        self, message: str, key: str | None = None, need_bytes: int = 0, limit_bytes: int | None = None
    ) -> None:
        super().__init__(message, key=key)
        self.need_bytes = need_bytes
        self.limit_bytes = limit_bytes


class Infeasible(FlexpinError):
    """No evaluated design meets a limit (:func:`flexpin.design`).

    Attributes:
        key: The limit as written (``"max_abs_deviation_m<=0.002"``).
        best: The limit metric's value at the design that came closest.
    """

    def __init__(self, message: str, key: str, best: float) -> None:
        super().__init__(message, key=key)
        self.best = best


def nearest(name: str, valid: Iterable[str]) -> str | None:
    """Return the valid name closest to ``name``, or ``None`` if nothing is close.

    Args:
        name: The misspelt name.
        valid: The candidates.

    Returns:
        The closest candidate by :func:`difflib.get_close_matches`, or ``None`` (also for a name, or
        candidates, longer than ``NEAREST_MAX_CHARS``: a suggestion for a huge string costs
        quadratic time and helps nobody).
    """
    if not isinstance(name, str) or len(name) > NEAREST_MAX_CHARS:
        return None
    options = [v for v in valid if isinstance(v, str) and len(v) <= NEAREST_MAX_CHARS]
    found = difflib.get_close_matches(name, options, n=1, cutoff=0.5)
    return found[0] if found else None


def short_text(value: object, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters (a bad value may be a string of megabytes)."""
    if isinstance(value, str) and len(value) > 10 * limit:
        value = value[: 2 * limit]
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 64:
        text = f"an integer of {digits(value)} digits"
    else:
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def one_line(text: str, limit: int = 400) -> str:
    """``text`` folded to one line of at most ``limit`` characters, its start and its end kept.

    The end usually names the place (``(from --set KEY)``); a huge message (a bad string of gigabytes
    quoted in it) is cut before it is folded, so the cost stays bounded.
    """
    text = str(text)
    if len(text) > 8 * limit:
        text = text[: 4 * limit] + " ... " + text[-4 * limit :]
    line = " ".join(text.split())
    if len(line) <= limit:
        return line
    tail = limit // 3
    return line[: limit - tail - 3] + "..." + line[-tail:]


def digits(value: int) -> int:
    """The number of decimal digits of an integer, without ``str`` (refused past 4300 digits)."""
    n = abs(int(value))
    count = max(1, int(n.bit_length() * 0.30102999566398120))  # log10(2)
    while count > 1 and n < 10 ** (count - 1):
        count -= 1
    while n >= 10**count:
        count += 1
    return count
