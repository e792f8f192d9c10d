"""The study: a TOML file (or tables) validated into frozen specs, one per stage that reads it.

:func:`load_study` reads and validates a file, :func:`with_overrides` derives a study with more
``--set`` overrides from its snapshot; sections and materials, the seed's File 1 and the
example-robot-data registry are read here too.
"""

from flexpin.study.parse import (
    SEED_STEEL,
    TABLES,
    apply_override,
    default_study_path,
    load_study,
    parse_assignment,
    parse_study,
    with_overrides,
)
from flexpin.study.spec import (
    AnalysisOptions,
    IKOptions,
    LinkOverride,
    PayloadSpec,
    RobotSpec,
    Study,
    TrajectorySpec,
)

__all__ = [
    "SEED_STEEL",
    "TABLES",
    "AnalysisOptions",
    "IKOptions",
    "LinkOverride",
    "PayloadSpec",
    "RobotSpec",
    "Study",
    "TrajectorySpec",
    "apply_override",
    "default_study_path",
    "load_study",
    "parse_assignment",
    "parse_study",
    "with_overrides",
]
