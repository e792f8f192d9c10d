"""flexpin: how much a robot arm's links bend while it moves, and what that does to its end-point path.

Pipeline (one way): URDF -> model -> task path -> IK -> RNEA -> whole-arm structure -> FE -> deviation.
The two entry points are :func:`load_study` and :func:`analyze`; heavy modules load on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from flexpin.errors import FlexpinError

if TYPE_CHECKING:  # pragma: no cover
    from flexpin.analysis import Result
    from flexpin.study import Study

__version__ = "0.1.0"
__all__ = ["FlexpinError", "analyze", "load_study", "__version__"]


def load_study(path: Any = None, overrides: dict[str, Any] | None = None) -> Study:
    """Load and validate a study file.

    Args:
        path: Path of a TOML study file; ``None`` gives the embedded seed circle study.
        overrides: Dotted keys to values, as ``--set`` on the command line
            (e.g. ``{"section.area_m2": 1050e-6}``).

    Returns:
        The validated, frozen study.
    """
    from flexpin.study import load_study as _load

    return _load(path, overrides)


def analyze(study: Study, arm: Any = None) -> Result:
    """Run the whole analysis of a study: rigid dynamics, whole-arm elastic response, deviation.

    Args:
        study: A study from :func:`load_study`.
        arm: A prebuilt ``ArmModel`` (e.g. ``flexpin.robot.build_arm(study, model=...)`` on a user's
            ``pin.Model``); default: built from the study.

    Returns:
        The result, with the fields of the result file contract (``docs/results.md``).
    """
    from flexpin.analysis import analyze as _analyze

    return _analyze(study, arm)
