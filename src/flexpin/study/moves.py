"""Validation of the motions in time: ``trajectory.kind`` ``joint``, ``joint_file`` and ``move``.

- ``joint``: rest to rest from ``q_start_rad`` to ``q_end_rad`` (or through ``waypoints_rad``, at rest at
  each) over ``move_s`` (one number, or one per segment) by ``law``, then held for ``hold_s``;
- ``joint_file``: the joint angles of a CSV file (:mod:`flexpin.study.joint_file`); ``periodic = true``
  makes it one period of a cycle (uniformly sampled, the last row wrapping to the first);
- ``move``: a straight end-frame move from ``start_m`` to ``end_m`` by ``law`` over ``move_s``, then held.

Output samples every ``output_step_s`` from 0 to the end of the hold (a periodic file: its rows, or
``samples`` per period).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from flexpin.base.arrays import readonly
from flexpin.errors import StudyError
from flexpin.study import checks as ck
from flexpin.study import ranges as rg
from flexpin.study.joint_file import parse_joint_file, wrap_problem
from flexpin.study.spec import MoveSpec, TrajectorySpec

__all__ = [
    "MOVE_KINDS",
    "MOVE_KEYS",
    "resolve_move",
    "move_samples",
    "orientation_keys",
    "resolution_problem",
    "LAWS",
]

MOVE_KINDS = ("joint", "joint_file", "move")
LAWS = ("quintic", "trapezoid")
_TIMING = ("move_s", "hold_s", "law", "blend_fraction", "output_step_s")
MOVE_KEYS = {
    "joint": ("kind", "q_start_rad", "q_end_rad", "waypoints_rad", *_TIMING),
    "joint_file": ("kind", "file", "periodic", "hold_s", "output_step_s", "samples"),
    "move": ("kind", "start_m", "end_m", "orientation", "orientation_rpy_rad", "normal", *_TIMING),
}
DEFAULT_MOVE_S = 1.0
DEFAULT_HOLD_S = 0.5
DEFAULT_STEP_S = 1e-3
DEFAULT_BLEND = 0.25


def move_samples(duration_s: float, step_s: float) -> int:
    """Output samples from 0 to ``duration_s`` every ``step_s``: the last at or just past the end."""
    count = duration_s / step_s
    whole = round(count)
    return int(whole if abs(count - whole) <= 1e-9 * max(1.0, count) else math.ceil(count)) + 1


def _timing(t: dict[str, Any], segments: int, kind: str) -> dict[str, Any]:
    law = ck.choice(t.get("law", "quintic"), "trajectory.law", LAWS)
    blend = ck.bounded(t.get("blend_fraction", DEFAULT_BLEND), "trajectory.blend_fraction", rg.BLEND_FRACTION)
    if "blend_fraction" in t and law != "trapezoid":
        raise StudyError(
            "trajectory.blend_fraction needs trajectory.law = 'trapezoid'", key="trajectory.blend_fraction"
        )
    given = t.get("move_s", DEFAULT_MOVE_S)
    if isinstance(given, list | tuple | np.ndarray):
        moves = [
            ck.bounded(x, "trajectory.move_s", rg.MOVE_S) for x in ck.sequence(given, "trajectory.move_s")
        ]
        if len(moves) != segments:
            raise StudyError(
                f"trajectory.move_s lists {len(moves)} durations for the {segments} segment(s) of the "
                f"{kind} move (give one number, or one per segment)",
                key="trajectory.move_s",
            )
    else:
        moves = [ck.bounded(given, "trajectory.move_s", rg.MOVE_S)] * segments
    return {
        "law": law,
        "blend_fraction": blend,
        "move_s": moves if segments > 1 else moves[0],
        "_moves": tuple(moves),
    }


def _hold_and_step(t: dict[str, Any]) -> tuple[float, float]:
    hold = ck.bounded(t.get("hold_s", DEFAULT_HOLD_S), "trajectory.hold_s", rg.HOLD_S)
    step = ck.bounded(t.get("output_step_s", DEFAULT_STEP_S), "trajectory.output_step_s", rg.OUTPUT_STEP_S)
    return hold, step


#: A move's segment spans at least this many output steps: its loads are sampled at them (and linear
#: between them), and fewer leave its accelerations unseen (a segment within one step loads nothing).
MIN_SEGMENT_STEPS = 8

#: A trapezoid's blend (its constant acceleration) spans at least this many output steps.
MIN_BLEND_STEPS = 2


def _check_resolution(law: str, blend_fraction: float, moves: tuple[float, ...], step: float) -> None:
    """Refuse an output step too coarse to sample the move's segments or a trapezoid's blends."""
    shortest = min(moves)
    coarse = resolution_problem(shortest, step, "the move", "trajectory.move_s")
    if coarse:
        raise StudyError(f"trajectory.output_step_s = {step:g} s: {coarse}", key="trajectory.output_step_s")
    blend = blend_fraction * shortest
    if law == "trapezoid" and blend < MIN_BLEND_STEPS * step * (1.0 - 1e-9):
        raise StudyError(
            f"trajectory.blend_fraction = {blend_fraction:g}: the trapezoid accelerates for "
            f"{blend:g} s, {blend / step:.3g} output steps of {step:g} s; at least {MIN_BLEND_STEPS} sample "
            "it (a larger blend_fraction or a smaller trajectory.output_step_s)",
            key="trajectory.blend_fraction",
        )


def resolution_problem(
    duration_s: float, step_s: float, what: str = "the table's motion", key: str = ""
) -> str:
    """Why an output step is too coarse for a motion (a move's segment, a joint table) of ``duration_s``.

    The motion spans at least :data:`MIN_SEGMENT_STEPS` output steps; ``""`` when it does. ``key``: the
    study key of the duration, for the message.
    """
    if duration_s >= MIN_SEGMENT_STEPS * step_s * (1.0 - 1e-9):
        return ""
    # a move's message names its output step before this; a table's does not
    named, of_step = (f" ({key})", "") if key else ("", f" of {step_s:g} s")
    return (
        f"{what} of {duration_s:g} s{named} spans {duration_s / step_s:.3g} output steps{of_step}; its "
        f"loads are sampled at them and need at least {MIN_SEGMENT_STEPS} (an output step of at most "
        f"{duration_s / MIN_SEGMENT_STEPS:g} s)"
    )


def _poses(t: dict[str, Any]) -> np.ndarray:
    if "waypoints_rad" in t:
        if "q_start_rad" in t or "q_end_rad" in t:
            raise StudyError(
                "trajectory.waypoints_rad replaces q_start_rad and q_end_rad: give one or the other",
                key="trajectory.waypoints_rad",
            )
        items = ck.sequence(t["waypoints_rad"], "trajectory.waypoints_rad", "a list of poses")
        if len(items) < 2:
            raise StudyError(
                "trajectory.waypoints_rad must hold at least 2 poses", key="trajectory.waypoints_rad"
            )
        poses = [ck.vector(p, "trajectory.waypoints_rad", None, rng=rg.JOINT_Q) for p in items]
        key = "trajectory.waypoints_rad"
    else:
        for k in ("q_start_rad", "q_end_rad"):
            if k not in t:
                raise StudyError(
                    f"trajectory.{k} is required for kind 'joint' (or give trajectory.waypoints_rad)",
                    key=f"trajectory.{k}",
                )
        poses = [
            ck.vector(t[k], f"trajectory.{k}", None, rng=rg.JOINT_Q) for k in ("q_start_rad", "q_end_rad")
        ]
        key = "trajectory.q_end_rad"
    names = (
        [f"{key} pose {i}" for i in range(len(poses))]
        if key == "trajectory.waypoints_rad"
        else ["trajectory.q_start_rad", "trajectory.q_end_rad"]
    )
    for name, pose in zip(names, poses, strict=True):
        if not pose:
            raise StudyError(f"{name} holds no joint values (one per joint)", key=name.split(" ")[0])
    odd = next((i for i, p in enumerate(poses) if len(p) != len(poses[0])), None)
    if odd is not None:
        raise StudyError(
            f"{names[0]} has {len(poses[0])} joint values and {names[odd]} {len(poses[odd])}: every pose "
            "has one per joint",
            key=key,
        )
    return np.asarray(poses, dtype=float)


def _spec(kind: str, samples: int, step: float, move: MoveSpec, **extra: Any) -> TrajectorySpec:
    return TrajectorySpec(
        kind=kind,
        period_s=samples * step,
        samples=samples,
        orientation=extra.pop("orientation", "free"),
        move=move,
        **extra,
    )


def _check_samples(samples: int, duration: float, step: float) -> int:
    if samples < 4:
        raise StudyError(
            f"trajectory.output_step_s = {step:g} s gives {samples} samples over the {duration:g} s of the "
            "motion; at least 4 are needed (a smaller step)",
            key="trajectory.output_step_s",
        )
    if samples > rg.SAMPLES.high:
        raise StudyError(
            f"the motion of {duration:g} s at trajectory.output_step_s = {step:g} s needs {samples} samples; "
            f"at most {rg.SAMPLES.high} are accepted",
            key="trajectory.output_step_s",
        )
    return samples


def _joint(t: dict[str, Any]) -> tuple[TrajectorySpec, dict[str, Any]]:
    poses = _poses(t)
    timing = _timing(t, len(poses) - 1, "joint")
    hold, step = _hold_and_step(t)
    moves = timing.pop("_moves")
    raw: dict[str, Any] = {"kind": "joint"}
    if "waypoints_rad" in t:
        raw["waypoints_rad"] = poses.tolist()
    else:
        raw.update(q_start_rad=poses[0].tolist(), q_end_rad=poses[1].tolist())
    raw.update(timing, hold_s=hold, output_step_s=step)
    if timing["law"] != "trapezoid":
        raw.pop("blend_fraction")
    _check_resolution(timing["law"], timing["blend_fraction"], moves, step)
    move = MoveSpec(timing["law"], timing["blend_fraction"], moves, hold, step, poses_rad=readonly(poses))
    samples = _check_samples(move_samples(move.duration_s, step), move.duration_s, step)
    return _spec("joint", samples, step, move), raw


def _task_move(t: dict[str, Any]) -> tuple[TrajectorySpec, dict[str, Any]]:
    for k in ("start_m", "end_m"):
        if k not in t:
            raise StudyError(f"trajectory.{k} is required for kind 'move'", key=f"trajectory.{k}")
    a = ck.vector(t["start_m"], "trajectory.start_m", rng=rg.POSITION_M)
    b = ck.vector(t["end_m"], "trajectory.end_m", rng=rg.POSITION_M)
    if a == b:
        raise StudyError("trajectory.end_m must differ from trajectory.start_m", key="trajectory.end_m")
    normal = ck.vector(t.get("normal", [0.0, 0.0, 1.0]), "trajectory.normal", nonzero=True, rng=rg.DIRECTION)
    n = np.asarray(normal) / np.linalg.norm(normal)
    d = np.subtract(b, a)
    if np.linalg.norm(np.cross(d, n)) < 1e-9 * np.linalg.norm(d):
        raise StudyError("trajectory.normal must not be parallel to the move", key="trajectory.normal")
    orientation, rpy = orientation_keys(t)
    timing = _timing(t, 1, "task-space")
    hold, step = _hold_and_step(t)
    moves = timing.pop("_moves")
    raw: dict[str, Any] = {
        "kind": "move",
        "start_m": a,
        "end_m": b,
        "normal": normal,
        "orientation": orientation,
    }
    if rpy is not None:
        raw["orientation_rpy_rad"] = rpy
    raw.update(timing, hold_s=hold, output_step_s=step)
    if timing["law"] != "trapezoid":
        raw.pop("blend_fraction")
    _check_resolution(timing["law"], timing["blend_fraction"], moves, step)
    move = MoveSpec(
        timing["law"], timing["blend_fraction"], moves, hold, step, points_m=readonly(np.array([a, b]))
    )
    samples = _check_samples(move_samples(move.duration_s, step), move.duration_s, step)
    extra: dict[str, Any] = {
        "orientation": orientation,
        "normal": readonly(n),
        "start_m": readonly(a),
        "end_m": readonly(b),
    }
    if rpy is not None:
        extra["orientation_rpy_rad"] = readonly(rpy)
    return _spec("move", samples, step, move, **extra), raw


#: Relative spread of a periodic table's time steps accepted as uniform (times written to 4 decimals at
#: 12 rows a second spread by 1.2e-3; the table is interpolated at uniform instants of its period).
UNIFORM = 2e-3


def _joint_file(t: dict[str, Any], base: Path, read: Any) -> tuple[TrajectorySpec, dict[str, Any]]:
    if "file" not in t:
        raise StudyError("trajectory.file is required for kind 'joint_file'", key="trajectory.file")
    name = ck.path_string(t["file"], "trajectory.file")
    table = parse_joint_file(read(base / name, "trajectory.file"), name)
    periodic = ck.boolean(t.get("periodic", False), "trajectory.periodic")
    raw: dict[str, Any] = {"kind": "joint_file", "file": name, "periodic": periodic}
    time = table.time_s
    if periodic:
        for k in ("hold_s", "output_step_s"):
            if k in t:
                raise StudyError(f"trajectory.{k}: a periodic joint file has no {k}", key=f"trajectory.{k}")
        steps = np.diff(time)
        if np.ptp(steps) > UNIFORM * float(np.mean(steps)):
            row = int(np.argmax(np.abs(steps - np.mean(steps)))) + 1
            raise StudyError(
                f"trajectory.file {name}, line {table.lines[row]}: a periodic joint file must be sampled "
                f"uniformly (its period is rows x step); this time step is {steps[row - 1]:g} s, the mean "
                f"{np.mean(steps):g} s",
                key="trajectory.file",
            )
        if abs(time[0]) > UNIFORM * float(np.mean(steps)):
            raise StudyError(
                f"trajectory.file {name}: a periodic joint file starts at t_s = 0, got {time[0]:g}",
                key="trajectory.file",
            )
        wrap = wrap_problem(table.q, table.names)
        if wrap:
            raise StudyError(
                f"trajectory.file {name}: a periodic joint file, but {wrap}", key="trajectory.file"
            )
        period = float(np.mean(steps)) * len(time)
        samples = ck.integer(t.get("samples", len(time)), "trajectory.samples", rg.SAMPLES)
        raw.update(samples=samples, speed_cpm=60.0 / period)
        move = MoveSpec("file", DEFAULT_BLEND, (), 0.0, period / samples, table=table, periodic=True)
        spec = TrajectorySpec(
            kind="joint_file", period_s=period, samples=samples, orientation="free", move=move
        )
        return spec, raw
    if "samples" in t:
        raise StudyError(
            "trajectory.samples: a joint file that is not periodic is sampled every trajectory.output_step_s",
            key="trajectory.samples",
        )
    if abs(time[0]) > 0.0:
        raise StudyError(
            f"trajectory.file {name}: a move from a joint file starts at t_s = 0, got {time[0]:g}",
            key="trajectory.file",
        )
    hold, step = _hold_and_step(t)
    coarse = resolution_problem(float(time[-1]), step)
    if coarse:
        raise StudyError(f"trajectory.output_step_s: {coarse}", key="trajectory.output_step_s")
    raw.update(hold_s=hold, output_step_s=step)
    move = MoveSpec("file", DEFAULT_BLEND, (), hold, step, table=table)
    samples = _check_samples(move_samples(move.duration_s, step), move.duration_s, step)
    return _spec("joint_file", samples, step, move), raw


def orientation_keys(t: dict[str, Any]) -> tuple[str, list[float] | None]:
    """``trajectory.orientation`` ("free" or "fixed") and ``orientation_rpy_rad`` (``None`` if absent)."""
    orientation = ck.choice(t.get("orientation", "free"), "trajectory.orientation", ("free", "fixed"))
    if "orientation_rpy_rad" not in t:
        return orientation, None
    if orientation != "fixed":
        raise StudyError(
            "trajectory.orientation_rpy_rad needs trajectory.orientation = 'fixed'",
            key="trajectory.orientation_rpy_rad",
        )
    rpy = ck.vector(t["orientation_rpy_rad"], "trajectory.orientation_rpy_rad", rng=rg.ANGLE_RAD)
    return orientation, rpy


def resolve_move(
    kind: str, t: dict[str, Any], base: Path, read: Any
) -> tuple[TrajectorySpec, dict[str, Any]]:
    """Validate a motion in time; a ``joint_file`` is read by ``read`` relative to the folder ``base``."""
    ck.check_keys(t, MOVE_KEYS[kind], "trajectory")
    if kind == "joint":
        return _joint(t)
    if kind == "move":
        return _task_move(t)
    return _joint_file(t, base, read)
