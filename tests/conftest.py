import os
from pathlib import Path

import pytest
from hypothesis import settings

# CI explores the same examples on every run (a red CI then always means a change of code); developers'
# runs keep exploring new ones.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture
def seed_files():
    return {"circle": EXAMPLES / "seed_circle.toml", "line": EXAMPLES / "seed_line.toml"}


def three_link_study(tmp_path: Path, mass: str = "urdf") -> Path:
    text = f"""
[robot]
urdf = "{(DATA / "three_link.urdf").as_posix()}"
end_frame = "tool"
gravity_m_s2 = [0.0, -9.81, 0.0]
initial_q_rad = [0.5, 0.8, 0.6]
[links]
mass = "{mass}"
[trajectory]
kind = "waypoints"
points_m = [[0.35, 0.25, 0.0], [0.25, 0.40, 0.0], [0.10, 0.35, 0.0], [0.20, 0.20, 0.0]]
speed_cpm = 120.0
samples = 24
[payload]
kind = "constant"
force_n = [3.0, -10.0, 0.0]
moment_nm = [0.0, 0.0, 0.7]
"""
    path = tmp_path / "three.toml"
    path.write_text(text)
    return path
