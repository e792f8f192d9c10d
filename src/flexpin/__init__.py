"""flexpin: how much a robot arm's links bend while it moves, and what that does to its end-point path.

Pipeline (one way): URDF -> model -> task path -> IK -> RNEA -> whole-arm structure -> FE -> deviation.
The entry points are :func:`load_study` and :func:`analyze`; :func:`build_arm` builds the arm on a
user's ``pin.Model``; an :class:`AnalysisCache` lets related analyses reuse their stages.

``import flexpin`` is light: the public names (and the subpackages, ``flexpin.fem`` ...) are imported
on first use (PEP 562), so the command line installs its signal handlers before numpy and Pinocchio load.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"
__all__ = [
    "AnalysisCache",
    "FlexpinError",
    "JointTrajectory",
    "Result",
    "Study",
    "analyze",
    "build_arm",
    "design",
    "compensate",
    "load_study",
    "resonance",
    "report",
    "__version__",
]

#: Where each public name lives.
_HOMES = {
    "AnalysisCache": "flexpin.analysis",
    "FlexpinError": "flexpin.errors",
    "JointTrajectory": "flexpin.motion",
    "Result": "flexpin.analysis",
    "Study": "flexpin.study",
    "analyze": "flexpin.analysis",
    "build_arm": "flexpin.robot",
    "design": "flexpin.sizing",
    "compensate": "flexpin.compensation",
    "load_study": "flexpin.study",
    "resonance": "flexpin.resonance_map",
    "report": "flexpin.reports",
}

#: Subpackages and modules reachable as attributes (``flexpin.fem.modes``).
_SUBMODULES = frozenset(
    {"analysis", "base", "cli", "elastic", "errors", "fem", "io", "motion", "plots", "robot", "seed_study"}
    | {"compensation", "reports", "resonance_map", "sizing", "study", "sweep", "viz"}
)


def __getattr__(name: str) -> Any:
    if name in _HOMES:
        value = getattr(importlib.import_module(_HOMES[name]), name)
        globals()[name] = value
        return value
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module 'flexpin' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__) | _SUBMODULES)
