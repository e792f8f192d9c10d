"""The validated study: one frozen spec per stage that reads it, and the study that holds them.

A :class:`Study` is a snapshot: it keeps the bytes of every file it was read from (the study file, the
URDF, a trajectory file), so the stages never read the disk again, the same study gives the same
result whatever happens to the files afterwards, and :attr:`Study.digest` (its content) keys the reuse
of stage results across sweep points (``flexpin.analysis.AnalysisCache``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.base.digest import content_digest
from flexpin.study.sections import Material, Section

__all__ = [
    "Study",
    "RobotSpec",
    "LinkOverride",
    "TrajectorySpec",
    "MoveSpec",
    "JointTable",
    "PayloadSpec",
    "IKOptions",
    "AnalysisOptions",
]


@dataclass(frozen=True)
class RobotSpec:
    """What the robot stage reads of a study: the description and how it is turned into an arm.

    Attributes:
        urdf_path: The robot description (resolved path; a registry name resolved to its file), or
            ``None`` when the study leaves ``robot.urdf`` out (the arm is built on a given ``pin.Model``).
        urdf_bytes: Its bytes, read once when the study was loaded (``b""`` without a URDF).
        package_dirs: Folders where ``package://`` mesh paths resolve.
        end_frame: Frame whose origin follows the path.
        gravity_m_s2: Gravity in the world frame [m/s^2].
        initial_q_rad: IK initial guess and posture, one angle per moving joint (nv values; a continuous
            joint's angle too), or ``None`` (the neutral one).
        flexible: Names of the flexible links, or ``None`` (every link with a non-zero beam).
        frames: Per link, the ``(from_frame, to_frame)`` that replace its beam's ends (``None``: kept).
        link_names: Link names the study refers to (``[links.NAME]`` tables), checked against the model.
        link_lengths_m: Link name to new beam length [m].
        length_ratio: l_last / l_first of the two flexible links at constant total length, or ``None``.
        mass_mode: ``"section"`` (link inertia rebuilt from the beam) or ``"urdf"`` (kept).
        joint_limits_rad: Joint name to ``(lower, upper)`` replacing the model's position limits.
        check_limits: Warn when a joint's torque or velocity exceeds its URDF effort or velocity limit.
    """

    urdf_path: Path | None
    urdf_bytes: bytes = field(repr=False)
    package_dirs: tuple[Path, ...]
    end_frame: str
    gravity_m_s2: tuple[float, float, float]
    initial_q_rad: tuple[float, ...] | None
    flexible: tuple[str, ...] | None
    frames: Mapping[str, tuple[str | None, str | None]]
    link_names: tuple[str, ...]
    link_lengths_m: Mapping[str, float]
    length_ratio: float | None
    mass_mode: str
    joint_limits_rad: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    check_limits: bool = True

    @cached_property
    def digest(self) -> str:
        """The content of this spec (the URDF's bytes included), as a hex digest (computed once)."""
        fields = {
            k: dict(v) if isinstance(v, Mapping) else v for k, v in vars(self).items() if k != "urdf_bytes"
        }
        return content_digest(self.urdf_bytes, fields)


@dataclass(frozen=True)
class LinkOverride:
    """Per-link beam overrides; ``None`` fields fall back to the study's defaults."""

    section: Section | None = None
    material: Material | None = None
    elements: int | None = None


@dataclass(frozen=True)
class JointTable:
    """A joint trajectory read from a file (``trajectory.kind = "joint_file"``).

    Attributes:
        source: The file name, for messages.
        names: The joint column names, in file order.
        time_s: (n,) strictly increasing instants [s].
        q: (n, len(names)) joint angles [rad] (m for a prismatic joint).
        v: (n, len(names)) rates, or ``None`` (from the spline).
        a: (n, len(names)) accelerations, or ``None`` (from the spline).
        lines: The file line of each data row (for messages).
    """

    source: str
    names: tuple[str, ...]
    time_s: NDArray[np.float64]
    q: NDArray[np.float64]
    v: NDArray[np.float64] | None = None
    a: NDArray[np.float64] | None = None
    lines: tuple[int, ...] = ()


@dataclass(frozen=True)
class MoveSpec:
    """A motion in time rather than a cycle: a joint or task-space move from rest, or a joint table.

    Attributes:
        law: ``"quintic"`` or ``"trapezoid"`` (kinds ``joint`` and ``move``), ``"file"`` (``joint_file``).
        blend_fraction: Share of a trapezoid move spent accelerating (and decelerating), in (0, 0.5].
        move_s: Duration of each segment [s] (one per pair of consecutive poses).
        hold_s: Time held still after the last segment [s].
        output_step_s: Spacing of the output samples [s].
        poses_rad: (P, nv) joint poses passed through at rest (kind ``joint``), else ``None``.
        points_m: (2, 3) start and end of a task-space move (kind ``move``), else ``None``.
        table: The joint table (kind ``joint_file``), else ``None``.
        periodic: The table is one period of a cycle (the last row wraps to the first).
    """

    law: str
    blend_fraction: float
    move_s: tuple[float, ...]
    hold_s: float
    output_step_s: float
    poses_rad: NDArray[np.float64] | None = None
    points_m: NDArray[np.float64] | None = None
    table: JointTable | None = None
    periodic: bool = False

    @property
    def move_end_s(self) -> float:
        """When the (last) move ends [s]: the sum of the segments, or the table's last instant."""
        if self.table is not None:
            return float(self.table.time_s[-1])
        return float(sum(self.move_s))

    @property
    def duration_s(self) -> float:
        """The move and the hold [s]."""
        return self.move_end_s + self.hold_s


@dataclass(frozen=True)
class TrajectorySpec:
    """The motion: a periodic task path of the end frame, or a move in time.

    Attributes:
        kind: ``circle``, ``line``, ``waypoints`` or ``seed_inp`` (the seed paper's File 1 format):
            periodic paths; ``joint``, ``joint_file`` or ``move``: motions in time (``move``).
        period_s: T = 60 / speed_cpm [s]; for a move from rest, the span the samples cover
            (``samples * output_step_s``); for a periodic joint file, its period.
        samples: Samples per period of the output (a move: its output samples, hold included).
        orientation: ``free`` (only the position is prescribed) or ``fixed`` (the end frame keeps one
            orientation: ``orientation_rpy_rad`` if given, else its orientation at the initial
            configuration).
        orientation_rpy_rad: (3,) roll, pitch, yaw [rad] of the held orientation (world frame,
            ``R = Rz(yaw) Ry(pitch) Rx(roll)``), or ``None``.
        center_m, radius_m, normal, start_direction: Circle (normal and start direction unit, orthogonal).
        start_m, end_m: Line ends [m] (p = mid + (start - mid) cos(2 pi t / T)).
        points_m: (n, 3) waypoints of a closed periodic spline [m].
        inp: The samples read from a ``seed_inp`` file (path, rates and payload).
        move: The motion in time (kinds ``joint``, ``joint_file``, ``move``), else ``None``.
    """

    kind: str
    period_s: float
    samples: int
    orientation: str
    normal: NDArray[np.float64] | None = None
    center_m: NDArray[np.float64] | None = None
    radius_m: float | None = None
    start_direction: NDArray[np.float64] | None = None
    start_m: NDArray[np.float64] | None = None
    end_m: NDArray[np.float64] | None = None
    points_m: NDArray[np.float64] | None = None
    inp: Any = None
    orientation_rpy_rad: NDArray[np.float64] | None = None
    move: MoveSpec | None = None

    @property
    def from_rest(self) -> bool:
        """A move that starts at rest (analysed by marching in time), not a periodic cycle."""
        return self.move is not None and not self.move.periodic

    @property
    def in_joint_space(self) -> bool:
        """The joint motion is given (kinds ``joint`` and ``joint_file``): no inverse kinematics."""
        return self.kind in ("joint", "joint_file")


def _zeros(*shape: int) -> NDArray[np.float64]:
    out = np.zeros(shape)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class PayloadSpec:
    """The payload at the end frame: a force kind and, optionally, a rigid body.

    Attributes:
        kind: The payload force: ``tangential``, ``constant``, ``seed_line`` or ``none``.
        magnitude_n: Its magnitude (tangential, seed_line) [N].
        force_n, moment_nm: (3,) the constant force [N] and moment [N m] (world frame).
        mass_kg: Mass of the payload body (0: no body) [kg].
        com_m: (3,) its centre of mass in the end frame [m].
        inertia_kg_m2: (3, 3) its rotational inertia about the centre of mass, end-frame axes
            [kg m^2] (positive semidefinite, principal moments obeying the triangle inequalities).
    """

    kind: str
    magnitude_n: float
    force_n: NDArray[np.float64]
    moment_nm: NDArray[np.float64]
    mass_kg: float = 0.0
    com_m: NDArray[np.float64] = field(default_factory=lambda: _zeros(3))
    inertia_kg_m2: NDArray[np.float64] = field(default_factory=lambda: _zeros(3, 3))

    @property
    def has_body(self) -> bool:
        """Whether a payload body rides on the end frame (a positive mass)."""
        return self.mass_kg > 0.0


@dataclass(frozen=True)
class IKOptions:
    """Newton-Raphson options: step tolerance [rad], minimum and maximum iterations."""

    tolerance_rad: float = 0.001
    min_iterations: int = 5
    max_iterations: int = 20


@dataclass(frozen=True)
class AnalysisOptions:
    """Options of the elastic analysis (the ``[analysis]`` table; ``docs/study.md``)."""

    method: str = "periodic"
    damping_ratio: float = 0.02
    steps_per_period: int | None = None
    cycles: int = 20
    modes: int = 6
    timoshenko: bool = False
    geometric_stiffness: bool = False
    spatial: bool = False
    #: An equilibrium residual above the check's limit is a warning instead of an error.
    allow_residual: bool = False
    #: Links whose safety factor is below this are warned about (``None``: 1.0 with a yield strength).
    min_safety_factor: float | None = None
    #: A planar arm runs the planar model (the in-plane response only) even when its out-of-plane
    #: modes lie lower, as the seed paper's own FE model did.
    in_plane_only: bool = False
    #: A move has settled once its end-point vibration stays below this [m].
    settle_tolerance_m: float = 5e-5
    #: The Newmark step of a move [s] (``None``: automatic, from the output step and the first mode).
    time_step_s: float | None = None


@dataclass(frozen=True)
class Study:
    """A validated study: resolved tables, one spec per stage, and the bytes of the files it read.

    Attributes:
        raw: The resolved tables (defaults filled, JSON-serialisable, paths as given; treat as
            read-only: :meth:`resolved` returns a copy).
        path: The study file, or ``None`` for a study built from tables.
        robot: What the robot stage reads (:class:`RobotSpec`).
        material: Default material of the flexible links.
        section: Default cross-section of the flexible links.
        elements: Default element count per link.
        link_overrides: Per-link beam overrides, by link name.
        joint_stiffness_nm_rad: Joint name to torsional stiffness [N m/rad]; absent joints are rigid.
        trajectory: The task path.
        payload: The payload at the end frame.
        ik: Newton-Raphson options.
        analysis: Options of the elastic analysis.
        tables: The tables as parsed, before overrides (what :func:`flexpin.study.with_overrides`
            starts from).
        overrides: The dotted-key overrides applied (as ``--set``).
        files: The bytes of every file read, by resolved path (the study file, the URDF, a
            trajectory file): the snapshot later stages and re-parses read instead of the disk.
    """

    raw: dict[str, Any]
    path: Path | None
    robot: RobotSpec
    material: Material
    section: Section
    elements: int
    link_overrides: Mapping[str, LinkOverride]
    joint_stiffness_nm_rad: Mapping[str, float]
    trajectory: TrajectorySpec
    payload: PayloadSpec
    ik: IKOptions
    analysis: AnalysisOptions
    tables: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)
    overrides: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)
    files: Mapping[str, bytes] = field(default_factory=dict, repr=False, compare=False)

    @cached_property
    def digest(self) -> str:
        """The study's content (resolved tables and the bytes of every file read), as a hex digest."""
        return content_digest(self.raw, *(x for name in sorted(self.files) for x in (name, self.files[name])))

    @property
    def urdf_path(self) -> Path | None:
        """The robot description file (``None``: the study leaves it to a given ``pin.Model``)."""
        return self.robot.urdf_path

    @property
    def end_frame(self) -> str:
        """The frame whose origin follows the path."""
        return self.robot.end_frame

    @property
    def gravity_m_s2(self) -> tuple[float, float, float]:
        """Gravity in the world frame [m/s^2]."""
        return self.robot.gravity_m_s2

    @property
    def initial_q_rad(self) -> tuple[float, ...] | None:
        """The IK initial guess and posture, or ``None``."""
        return self.robot.initial_q_rad

    @property
    def package_dirs(self) -> tuple[Path, ...]:
        """Folders where ``package://`` mesh paths resolve."""
        return self.robot.package_dirs

    def resolved(self) -> dict[str, Any]:
        """Return a deep copy of the resolved study tables."""
        return _copy_plain(self.raw)

    def value(self, key: str) -> Any:
        """The resolved value of a dotted key (``"section.area_m2"``), or ``None`` when it has none."""
        node: Any = self.raw
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                return None
            node = node[part]
        return node

    def __repr__(self) -> str:
        return (
            f"Study(path={str(self.path)!r}, urdf={self.raw['robot'].get('urdf')!r}, "
            f"trajectory={self.trajectory.kind!r}, payload={self.payload.kind!r}, "
            f"mass={self.robot.mass_mode!r})"
        )


def _copy_plain(node: Any) -> Any:
    """A deep copy of JSON-like data (dicts, lists, immutable values)."""
    if isinstance(node, dict):
        return {k: _copy_plain(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_copy_plain(v) for v in node]
    return node
