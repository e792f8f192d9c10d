"""Helpers of the tests: the repository's folders, small studies, a robot mounted on a moved base."""

from pathlib import Path

import numpy as np
import pinocchio as pin

from flexpin.motion.path import rpy_matrix
from flexpin.study import load_study

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
DATA = Path(__file__).resolve().parent / "data"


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


#: The base pose used by the invariance tests: a rotation about a skew axis and a shift.
BASE = pin.SE3(pin.exp3(np.array([0.3, -0.5, 0.8])), np.array([0.7, -0.2, 0.35]))


def moved_model(model, base=BASE):
    """A copy of ``model`` mounted on ``base``: the first joint and every frame on the universe move."""
    out = pin.Model(model)
    out.jointPlacements[1] = base * out.jointPlacements[1]
    for f in out.frames:
        if f.parentJoint == 0 and f.name != "universe":
            f.placement = base * f.placement
    return out


def moved_study(path, base=BASE, overrides=None):
    """The study of ``path`` with its path, orientation, gravity and payload moved with the base."""
    study = load_study(path, overrides)
    R, t = base.rotation, base.translation
    raw = study.resolved()
    tr, ov = raw["trajectory"], dict(overrides or {})
    for key in ("center_m", "start_m", "end_m"):
        if key in tr:
            ov[f"trajectory.{key}"] = (R @ np.array(tr[key]) + t).tolist()
    for key in ("normal", "start_direction"):
        if key in tr:
            ov[f"trajectory.{key}"] = (R @ np.array(tr[key])).tolist()
    if "points_m" in tr:
        ov["trajectory.points_m"] = [(R @ np.array(p) + t).tolist() for p in tr["points_m"]]
    if "orientation_rpy_rad" in tr:
        held = R @ rpy_matrix(np.array(tr["orientation_rpy_rad"]))
        ov["trajectory.orientation_rpy_rad"] = pin.rpy.matrixToRpy(held).tolist()
    ov["robot.gravity_m_s2"] = (R @ np.array(raw["robot"]["gravity_m_s2"])).tolist()
    if raw["payload"]["kind"] == "constant":
        ov["payload.force_n"] = (R @ np.array(raw["payload"]["force_n"])).tolist()
        ov["payload.moment_nm"] = (R @ np.array(raw["payload"]["moment_nm"])).tolist()
    return study, load_study(path, ov)


L1_M, L2_M, TUBE_D_M, TUBE_WALL_M, PAYLOAD_N = 0.5, 0.4, 0.03, 0.003, 5.0


def l_arm_study(tmp_path, data_dir):
    """The L-shaped two-link arm held (almost) still under gravity -z: a 1 nm circle at 1e-4 cpm."""
    text = f"""
[robot]
urdf = "{(data_dir / "l_arm.urdf").as_posix()}"
end_frame = "tip"
gravity_m_s2 = [0.0, 0.0, -9.81]
initial_q_rad = [0.0, 0.0]
{aluminium_tube(TUBE_D_M, TUBE_WALL_M)}[links]
flexible = ["link1", "link2"]
elements = 8
[trajectory]
kind = "circle"
center_m = [{L1_M - 1e-9}, {L2_M}, 0.0]
radius_m = 1e-9
speed_cpm = 1e-4
samples = 4
[payload]
kind = "constant"
force_n = [0.0, 0.0, {-PAYLOAD_N}]
[analysis]
method = "quasistatic"
"""
    path = tmp_path / "l_arm.toml"
    path.write_text(text)
    return path


def aluminium_tube(outer_diameter_m: float = 0.06, wall_m: float = 0.003) -> str:
    """A study's material and section tables: an aluminium tube (60 mm x 3 mm by default)."""
    return f"""
[material]
youngs_modulus_pa = 70e9
density_kg_m3 = 2700.0
poisson_ratio = 0.33
[section]
shape = "tube"
outer_diameter_m = {outer_diameter_m}
wall_m = {wall_m}
"""
