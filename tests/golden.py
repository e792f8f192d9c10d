"""Reference results of the examples and the seed studies, to hold every later change against.

``python -m tests.golden`` (from the repository root) writes ``tests/data/golden/*.json`` from the
current code; ``tests/analysis/test_golden.py`` compares the code with them. Regenerate them only for a
change that is meant to move the numbers, and say which and why in the commit.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
GOLDEN = Path(__file__).resolve().parent / "data" / "golden"

#: name -> (study file, overrides): every example study and variations of the seed arm.
CASES: dict[str, tuple[Path | None, dict[str, Any]]] = {
    "default": (None, {}),
    "seed_circle": (EXAMPLES / "seed_circle.toml", {}),
    "seed_line": (EXAMPLES / "seed_line.toml", {}),
    "seed_inp": (EXAMPLES / "seed_inp.toml", {}),
    "ur5_line": (EXAMPLES / "ur5_line.toml", {}),
    "panda_circle": (EXAMPLES / "panda_circle.toml", {}),
    "seed_circle_quasistatic": (EXAMPLES / "seed_circle.toml", {"analysis.method": "quasistatic"}),
    "seed_circle_transient": (EXAMPLES / "seed_circle.toml", {"analysis.method": "transient"}),
    "seed_line_urdf_mass": (EXAMPLES / "seed_line.toml", {"links.mass": "urdf"}),
    "seed_circle_spatial": (EXAMPLES / "seed_circle.toml", {"analysis.spatial": True}),
    "seed_circle_timoshenko": (
        EXAMPLES / "seed_circle.toml",
        {"analysis.timoshenko": True, "section.area_m2": 1050e-6},
    ),
    "seed_circle_joint_spring": (EXAMPLES / "seed_circle.toml", {"joints.stiffness_nm_rad": {"j3": 5e4}}),
    "seed_circle_geometric": (EXAMPLES / "seed_circle.toml", {"analysis.geometric_stiffness": True}),
    "seed_circle_tube_ratio": (
        EXAMPLES / "seed_circle.toml",
        {
            "section": {"shape": "tube", "outer_diameter_m": 0.03, "wall_m": 0.002},
            "geometry.length_ratio": 1.6,
        },
    ),
}

#: The result fields held against the reference (the joint wrenches follow from tau and the motion).
FIELDS = (
    "q_rad",
    "v_rad_s",
    "a_rad_s2",
    "tau_nm",
    "rigid_path_m",
    "deflection_m",
    "deviation_m",
    "max_abs_deviation_m",
    "rms_deviation_m",
    "arm_frequencies_hz",
    "links",
    "warnings",
    "equilibrium_residual",
)


def plain(x: Any) -> Any:
    """JSON-able copy of a result field."""
    if isinstance(x, dict):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


def case_result(name: str) -> dict[str, Any]:
    """The reference fields of one case, computed by the current code."""
    import flexpin

    path, overrides = CASES[name]
    result = flexpin.analyze(flexpin.load_study(path, overrides)).to_json_dict()
    return {key: plain(result[key]) for key in FIELDS}


def seed_study_result() -> dict[str, Any]:
    """The largest and RMS deviation and the first arm frequency of every seed-study point."""
    from flexpin.seed_study import seed_study

    out = seed_study(None)
    keys = ("max_abs_deviation_m", "rms_deviation_m", "first_arm_frequency_hz", "max_stress_pa")
    return {
        name: [{k: row[k] for k in (*sweep["varied"], *keys)} for row in sweep["runs"]]
        for name, sweep in out.items()
        if name != "figure2"
    }


def main() -> int:
    GOLDEN.mkdir(parents=True, exist_ok=True)
    for name in CASES:
        (GOLDEN / f"{name}.json").write_text(json.dumps(case_result(name), indent=0) + "\n")
        print(f"wrote {name}")
    (GOLDEN / "seed_study.json").write_text(json.dumps(seed_study_result(), indent=0) + "\n")
    print("wrote seed_study")
    return 0


if __name__ == "__main__":
    sys.exit(main())
