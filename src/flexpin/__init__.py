"""flexpin: how much a robot arm's links bend while it moves, and what that does to its end-point path.

Pipeline (one way): URDF -> model -> task path -> IK -> RNEA -> whole-arm structure -> FE -> deviation.
The entry points are :func:`load_study` and :func:`analyze`; :func:`build_arm` builds the arm on a
user's ``pin.Model``; an :class:`AnalysisCache` lets related analyses reuse their stages.
"""

from flexpin.analysis import AnalysisCache, Result, analyze
from flexpin.errors import FlexpinError
from flexpin.robot import build_arm
from flexpin.study import Study, load_study

__version__ = "0.1.0"
__all__ = [
    "AnalysisCache",
    "FlexpinError",
    "Result",
    "Study",
    "analyze",
    "build_arm",
    "load_study",
    "__version__",
]
