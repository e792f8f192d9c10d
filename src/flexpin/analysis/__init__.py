"""The analysis: the pipeline from a study to its :class:`Result`, the reuse between analyses, memory checks.

:func:`analyze` runs every stage (arm, path, IK, RNEA, whole-arm structure, elastic response,
deviation); :func:`analyze_rigid` the rigid ones; an :class:`AnalysisCache` carries reuse across
related analyses (a sweep's points), keyed by content.
"""

from flexpin.analysis.cache import AnalysisCache
from flexpin.analysis.pipeline import analyze, analyze_rigid, arm_of, natural_frequencies, steps_per_period
from flexpin.analysis.result import SCHEMA, Result, resolved_study
from flexpin.analysis.wrenches import joint_wrench_force, joint_wrench_forces

__all__ = [
    "SCHEMA",
    "AnalysisCache",
    "Result",
    "analyze",
    "analyze_rigid",
    "arm_of",
    "joint_wrench_force",
    "joint_wrench_forces",
    "natural_frequencies",
    "resolved_study",
    "steps_per_period",
]
