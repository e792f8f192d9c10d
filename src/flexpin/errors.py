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
    "SingularStiffness",
    "ModelError",
    "OutputError",
    "UsageError",
    "nearest",
]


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
        listed = ", ".join(self.valid[:40]) + (
            f", ... ({len(self.valid)} in all)" if len(self.valid) > 40 else ""
        )
        super().__init__(f"{where}unknown {what} {name!r}{tip}; the model has: {listed}", key=key)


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


class OutputError(FlexpinError):
    """An output file cannot be written (missing or unwritable directory)."""


def nearest(name: str, valid: Iterable[str]) -> str | None:
    """Return the valid name closest to ``name``, or ``None`` if nothing is close.

    Args:
        name: The misspelt name.
        valid: The candidates.

    Returns:
        The closest candidate by :func:`difflib.get_close_matches`, or ``None``.
    """
    found = difflib.get_close_matches(name, list(valid), n=1, cutoff=0.5)
    return found[0] if found else None
