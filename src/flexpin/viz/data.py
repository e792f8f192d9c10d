"""What the animation draws, as plain arrays: each flexible link's nodes, displacements and stresses.

:func:`animation_data` takes them from an analysis result (its output samples, one period);
:class:`AnimationData` can also be filled by hand (the synthetic example does).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.analysis.result import Result
from flexpin.base.arrays import readonly
from flexpin.base.checks import number
from flexpin.errors import UsageError, short_text
from flexpin.robot.joints import q_from_angles
from flexpin.viz.visuals import load_visual_model

__all__ = [
    "LinkDeformation",
    "AnimationData",
    "animation_data",
    "check_playback",
    "check_port",
    "SCALE_MAX",
    "SPEED_RANGE",
]

SCALE_MAX = 1e9
"""Largest drawing scale (``--scale``): 0 <= scale <= 1e9 (0 draws the rigid arm)."""

SPEED_RANGE = (1e-6, 1e6)
"""Playback speeds allowed (``--speed``, 1 = real time), bounds included."""

DRAWN_LIMIT_M = 1e9
"""Largest distance [m] from the origin of a drawn point (``x_rigid + scale * u``): beyond it the
magnified drawing is refused (naming ``--scale``), before three.js's float32 buffers overflow."""


def _frozen(name: str, value: Any, shape: tuple[int | None, ...], where: str) -> NDArray[np.float64]:
    """A read-only float copy of ``value`` with its shape (``None`` = any size) checked, finite."""
    try:
        arr = readonly(value, shape, f"{where}: {name}")
    except (ValueError, TypeError) as exc:
        raise UsageError(str(exc)) from None
    if not np.all(np.isfinite(arr)):
        raise UsageError(f"{where}: {name} holds NaN or inf")
    return arr


@dataclass(frozen=True)
class LinkDeformation:
    """The elastic state of one flexible link at N samples.

    Attributes:
        name: URDF link name.
        nodes_rigid_m: (N, n_nodes, 3) world positions of the FE nodes on the rigid configuration [m].
        displacement_m: (N, n_nodes, 3) true-scale elastic displacement of the nodes, world frame [m].
        stress_pa: (N, n_nodes - 1) bending stress of each element [Pa] (sign ignored when drawn).
    """

    name: str
    nodes_rigid_m: NDArray[np.float64]
    displacement_m: NDArray[np.float64]
    stress_pa: NDArray[np.float64]

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise UsageError(f"LinkDeformation: name must be a non-empty string, got {short_text(self.name)}")
        where = f"LinkDeformation {self.name!r}"
        nodes = _frozen("nodes_rigid_m", self.nodes_rigid_m, (None, None, 3), where)
        n, n_nodes = nodes.shape[:2]
        if n_nodes < 2:
            raise UsageError(f"{where}: needs at least 2 nodes, got {n_nodes}")
        object.__setattr__(self, "nodes_rigid_m", nodes)
        u = _frozen("displacement_m", self.displacement_m, (n, n_nodes, 3), where)
        object.__setattr__(self, "displacement_m", u)
        object.__setattr__(self, "stress_pa", _frozen("stress_pa", self.stress_pa, (n, n_nodes - 1), where))

    def __repr__(self) -> str:
        n, n_nodes = self.nodes_rigid_m.shape[:2]
        return f"LinkDeformation({self.name!r}, {n} samples, {n_nodes} nodes)"


@dataclass(frozen=True)
class AnimationData:
    """Everything the animation draws, as plain arrays (time-major, world frame, SI units).

    Attributes:
        time_s: (N,) strictly increasing sample times [s].
        q: (N, nq) joint configurations (Pinocchio order).
        model: The ``pin.Model`` of the arm.
        visual_model: Its visual ``pin.GeometryModel`` (e.g. :func:`load_visual_model`).
        links: One :class:`LinkDeformation` per flexible link.
        rigid_path_m: (N, 3) end-point path of the rigid arm [m].
        flexible_path_m: (N, 3) true-scale end-point path of the flexible arm [m].
        period_s: The period for a periodic motion (the loop closes after it: sample 0 again at
            ``t_0 + period_s``), or ``None`` for a transient (the clip ends at the last sample).
        title: Shown in the legend and the page title (as plain text).
        loop: Play the clip over and over (``None``: a periodic motion loops, a move plays once).
        asset_dirs: Folders that a mesh's textures may come from besides the mesh's own folder (the
            URDF's folder, the package folders); see :mod:`flexpin.viz.assets`.
    """

    time_s: NDArray[np.float64]
    q: NDArray[np.float64]
    model: Any
    visual_model: Any
    links: tuple[LinkDeformation, ...]
    rigid_path_m: NDArray[np.float64]
    flexible_path_m: NDArray[np.float64]
    period_s: float | None = None
    title: str = ""
    asset_dirs: tuple[Path, ...] = ()
    loop: bool | None = None
    _frames: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        where = "AnimationData"
        if not isinstance(self.title, str):
            raise UsageError(f"{where}: title must be a string, got {short_text(self.title)}")
        dirs = (self.asset_dirs,) if isinstance(self.asset_dirs, str | os.PathLike) else self.asset_dirs
        if not isinstance(dirs, tuple | list) or not all(isinstance(d, str | os.PathLike) for d in dirs):
            raise UsageError(f"{where}: asset_dirs must be a tuple of folders, got {short_text(dirs)}")
        object.__setattr__(self, "asset_dirs", tuple(Path(d) for d in dirs))
        t = _frozen("time_s", self.time_s, (None,), where)
        n = t.size
        if n < 2 or np.any(np.diff(t) <= 0.0):
            raise UsageError(f"{where}: time_s needs >= 2 strictly increasing samples, got {t[:5]}...")
        object.__setattr__(self, "time_s", t)
        nq = getattr(self.model, "nq", None)
        if nq is None or not hasattr(self.visual_model, "geometryObjects"):
            raise UsageError(f"{where}: model must be a pin.Model and visual_model a pin.GeometryModel")
        object.__setattr__(self, "q", _frozen("q", self.q, (n, nq), where))
        for g in self.visual_model.geometryObjects:
            if g.parentJoint >= self.model.njoints:
                raise UsageError(
                    f"{where}: visual {g.name!r} hangs on joint {g.parentJoint}, not in the model"
                )
        if isinstance(self.links, LinkDeformation) or not isinstance(self.links, tuple | list):
            raise UsageError(
                f"{where}: links must be a tuple of LinkDeformation, got {short_text(self.links)}"
            )
        links = tuple(self.links)
        for link in links:
            if not isinstance(link, LinkDeformation) or link.nodes_rigid_m.shape[0] != n:
                raise UsageError(f"{where}: link {getattr(link, 'name', link)!r} does not hold {n} samples")
        object.__setattr__(self, "links", links)
        object.__setattr__(self, "rigid_path_m", _frozen("rigid_path_m", self.rigid_path_m, (n, 3), where))
        fb = _frozen("flexible_path_m", self.flexible_path_m, (n, 3), where)
        object.__setattr__(self, "flexible_path_m", fb)
        span = float(t[-1] - t[0])
        if self.period_s is None:
            step = span / (n - 1)
        else:
            period = number(self.period_s, f"{where}: period_s", error=UsageError, key="period_s")
            if period <= span:
                raise UsageError(f"{where}: period_s = {self.period_s} must exceed the sampled span {span} s")
            object.__setattr__(self, "period_s", period)
            step = period / n
        object.__setattr__(self, "_frames", (t - t[0]) / step)

    @property
    def frame_step_s(self) -> float:
        """Duration of one animation frame [s]: period / N, or the mean step of a transient."""
        t = self.time_s
        return (
            float(self.period_s) / t.size if self.period_s is not None else float(t[-1] - t[0]) / (t.size - 1)
        )

    @property
    def frames(self) -> NDArray[np.float64]:
        """(N,) animation frame of each sample, ``(t_k - t_0) / frame_step_s``."""
        return self._frames

    def every(self, stride: int) -> AnimationData:
        """The same animation at every ``stride``-th sample (fewer frames, a smaller page).

        A periodic motion needs a stride that divides its samples (its loop stays uniform).

        Raises:
            UsageError: A stride below 1, or one that does not divide a periodic motion's samples.
        """
        n = self.time_s.size
        if isinstance(stride, bool) or not isinstance(stride, int) or stride < 1:
            raise UsageError(f"AnimationData.every: stride must be an integer >= 1, got {stride!r}")
        if self.period_s is not None and n % stride:
            raise UsageError(
                f"AnimationData.every: stride {stride} does not divide the {n} samples of a period"
            )
        k = slice(None, None, stride)
        links = tuple(
            replace(
                link,
                nodes_rigid_m=link.nodes_rigid_m[k],
                displacement_m=link.displacement_m[k],
                stress_pa=link.stress_pa[k],
            )
            for link in self.links
        )
        return replace(
            self,
            time_s=self.time_s[k],
            q=self.q[k],
            links=links,
            rigid_path_m=self.rigid_path_m[k],
            flexible_path_m=self.flexible_path_m[k],
        )

    def __repr__(self) -> str:
        kind = f"period {self.period_s} s" if self.period_s is not None else "transient"
        names = ", ".join(link.name for link in self.links)
        return f"AnimationData({self.time_s.size} samples, {kind}, flexible links: {names or 'none'})"


def animation_data(result: Result, title: str = "", loop: bool | None = None) -> AnimationData:
    """The :class:`AnimationData` of an analysis result (its output samples: one period, or a move).

    Args:
        result: A :class:`flexpin.Result` with its flexible part.
        title: Shown in the legend.
        loop: Play over and over (``None``: a periodic motion loops, a move plays once, true time axis).

    Returns:
        Nodes, displacements and stresses of every flexible link, the paths, the joint motion and
        the URDF visuals.
    """
    if not isinstance(result, Result):
        raise UsageError(f"animation_data: result must be a flexpin.Result, got {type(result).__name__}")
    if not isinstance(title, str):
        raise UsageError(f"animation_data: title must be a string, got {short_text(title)}")
    flexible = result.flexible_parts("the animation")
    arm, structure, elastic = flexible.arm, flexible.structure, flexible.elastic
    out = slice(None, None, result.stride)
    links = tuple(
        LinkDeformation(
            name=mesh.name,
            nodes_rigid_m=structure.node_positions_m[out][:, mesh.nodes],
            displacement_m=elastic.translation_m[out][:, mesh.nodes],
            stress_pa=elastic.stress_pa[out][:, mesh.elements],
        )
        for mesh in structure.links
    )
    packages = tuple(Path(d) for d in getattr(arm, "package_dirs", ()))
    urdf_path = getattr(arm, "urdf_path", None)
    base = Path(urdf_path).parent if urdf_path is not None else None
    for d in packages:  # a URDF inside a package folder: its meshes may lie anywhere in that folder
        if base is not None and base.resolve().is_relative_to(d.resolve()):
            base = d
            break
    visual = getattr(arm, "visual_model", None)
    if visual is None:  # meshes from the URDF, ``package://`` paths through the arm's package_dirs
        visual = load_visual_model(arm.model, arm.urdf_xml, package_dirs=packages, base_dir=base)
    return AnimationData(
        time_s=result.time_s,
        q=np.array([q_from_angles(arm.model, a) for a in result.q_rad]),
        model=arm.model,
        visual_model=visual,
        links=links,
        rigid_path_m=result.rigid_path_m,
        flexible_path_m=flexible.flexible_path_m,
        period_s=None if result.motion == "move" else float(flexible.path.period_s),
        title=title,
        loop=loop,
        asset_dirs=packages if base is None else (base, *packages),
    )


def check_playback(scale: Any, speed: Any, port: Any = None) -> tuple[float, float]:
    """Validate the drawing scale, the playback speed and (when given) the live server's port.

    The command line calls it before the analysis, so a bad value costs nothing.

    Args:
        scale: Factor on the elastic displacement, 0 <= scale <= :data:`SCALE_MAX` (0 draws the rigid
            arm).
        speed: Playback rate within :data:`SPEED_RANGE` (1 = real time, 0.1 = ten times slower).
        port: Web port of the live server (see :func:`check_port`), or ``None``.

    Returns:
        (scale, speed) as floats.

    Raises:
        UsageError: A value out of range, with ``key`` "scale", "speed" or "port".
    """
    low, high = SPEED_RANGE
    scale = number(scale, "animation: --scale", strict=False, error=UsageError, key="scale")
    if scale > SCALE_MAX:
        raise UsageError(f"animation: --scale must be <= {SCALE_MAX:g}, got {scale:g}", key="scale")
    speed = number(speed, "animation: --speed (1 = real time)", error=UsageError, key="speed")
    if not low <= speed <= high:
        raise UsageError(
            f"animation: --speed (1 = real time) must be in [{low:g}, {high:g}], got {speed:g}", key="speed"
        )
    check_port(port)
    return scale, speed


def check_port(port: Any) -> int | None:
    """Validate the live server's web port: an integer in 1..65535, or ``None`` for the default.

    A port that is taken is not an error: the server takes the next free one and says so.

    Args:
        port: The port (Python or numpy integer; a bool is refused), or ``None``.

    Returns:
        The port as an int, or ``None``.

    Raises:
        UsageError: Not an integer in 1..65535 (``key`` "port").
    """
    if port is None:
        return None
    if not isinstance(port, int | np.integer) or isinstance(port, bool | np.bool_) or not 0 < port < 65536:
        raise UsageError(
            f"animation: --port must be an integer in 1..65535, got {short_text(port)}", key="port"
        )
    return int(port)
