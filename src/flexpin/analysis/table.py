"""The seed program's output table (its ``M2L.OUT``): one row per output sample, every link and joint.

For a planar arm, per link (the body a joint carries): its angle theta in the plane (the direction from
its joint to the next joint, or to the end point for the last link, measured from the plane's x axis,
in [0, 2 pi)), its angular rate and acceleration about the plane normal, and the world components of
its centre of mass's acceleration; per joint: the motor torque and the joint force, the force the
parent body exerts on the child at the joint (Pinocchio ``data.f``), in world components and along
(longitudinal) and across (vertical, the normal cross the link direction) the link the joint carries.
The plane's x and y are world x and y when the normal is world z (``flexpin.elastic.loads.plane_basis``).
"""

from __future__ import annotations

import io

import numpy as np
from numpy.typing import NDArray

from flexpin.elastic.loads import plane_basis
from flexpin.errors import UsageError
from flexpin.motion.dynamics import RigidMotion
from flexpin.motion.rigidbody import point_acceleration
from flexpin.robot.model import ArmModel

__all__ = ["seed_table", "table_csv"]

FloatArray = NDArray[np.float64]


def _link_name(model: object, joint: int) -> str:
    for frame in model.frames:  # type: ignore[attr-defined]
        if int(frame.parentJoint) == joint and str(frame.type) == "BODY":
            return str(frame.name)
    return str(model.names[joint])  # type: ignore[attr-defined]


def _direction(model: object, rigid: RigidMotion, joint: int, end_joint: int) -> FloatArray:
    """(N, 3) world vector along the link of ``joint``: to its child joint, the end point, or its x axis."""
    for child in range(joint + 1, model.njoints):  # type: ignore[attr-defined]
        if int(model.parents[child]) == joint:  # type: ignore[attr-defined]
            return rigid.position_joint_m[:, child] - rigid.position_joint_m[:, joint]
    if joint == end_joint:
        return rigid.end_position_m - rigid.position_joint_m[:, joint]
    return rigid.rotation_joint_to_world[:, joint, :, 0]


def seed_table(arm: ArmModel, rigid: RigidMotion, stride: int = 1) -> dict[str, FloatArray]:
    """The table's columns, name (unit in brackets) -> (n_out,) values, at every ``stride``-th sample.

    Args:
        arm: The arm (a planar one).
        rigid: Its rigid motion (``Result.rigid``).
        stride: Samples of ``rigid`` per output sample (``Result.stride``).

    Returns:
        Ordered columns: ``time [s]``, per link ``LINK theta [rad]``, ``LINK omega [rad/s]``,
        ``LINK alpha [rad/s^2]``, ``LINK aG_x [m/s^2]``, ``LINK aG_y [m/s^2]``, then per joint
        ``JOINT torque [N m]``, ``JOINT F_x [N]``, ``JOINT F_y [N]``, ``JOINT F_long [N]``,
        ``JOINT F_vert [N]``.

    Raises:
        UsageError: The arm is not planar (its angles are not one number per link).
    """
    if arm.plane_normal is None:
        raise UsageError("--table: the seed program's table needs a planar arm (all joint axes parallel)")
    model = arm.model
    P = plane_basis(np.asarray(arm.plane_normal))
    e1, e2, n = P
    end_joint = int(model.frames[arm.end_frame_id].parentJoint)
    k = slice(None, None, stride)
    cols: dict[str, FloatArray] = {"time [s]": rigid.time_s[k]}
    joints = [j for j in range(1, model.njoints) if model.joints[j].nv == 1]
    directions = {}
    for j in joints:
        name = _link_name(model, j)
        d = _direction(model, rigid, j, end_joint)[k]
        directions[j] = d / np.linalg.norm(d, axis=1)[:, None]
        R = rigid.rotation_joint_to_world[k, j]
        lever = (R @ np.asarray(model.inertias[j].lever, dtype=float))[:, None, :]
        a_g = point_acceleration(
            rigid.acceleration_origin_world[k, j], rigid.omega_world[k, j], rigid.alpha_world[k, j], lever
        )[:, 0]
        cols[f"{name} theta [rad]"] = np.mod(np.arctan2(d @ e2, d @ e1), 2 * np.pi)
        cols[f"{name} omega [rad/s]"] = rigid.omega_world[k, j] @ n
        cols[f"{name} alpha [rad/s^2]"] = rigid.alpha_world[k, j] @ n
        cols[f"{name} aG_x [m/s^2]"] = a_g @ e1
        cols[f"{name} aG_y [m/s^2]"] = a_g @ e2
    for j in joints:
        name = str(model.names[j])
        R = rigid.rotation_joint_to_world[k, j]
        force = np.einsum("nij,nj->ni", R, rigid.wrench_in_joint[k, j, :3])
        along = directions[j]
        across = np.cross(n, along)
        cols[f"{name} torque [N m]"] = rigid.tau[k, model.joints[j].idx_v]
        cols[f"{name} F_x [N]"] = force @ e1
        cols[f"{name} F_y [N]"] = force @ e2
        cols[f"{name} F_long [N]"] = np.einsum("ni,ni->n", force, along)
        cols[f"{name} F_vert [N]"] = np.einsum("ni,ni->n", force, across)
    return cols


def table_csv(columns: dict[str, FloatArray]) -> str:
    """The columns as CSV text: a header row with the units, then one row per sample (17 digits)."""
    out = io.StringIO()
    out.write(",".join(columns) + "\n")
    data = np.column_stack(list(columns.values()))
    for row in data:
        out.write(",".join(repr(float(x)) for x in row) + "\n")
    return out.getvalue()
