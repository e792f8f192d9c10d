"""Browser animation of the bending arm in meshcat: live on a local server, or one offline HTML page.

What is drawn at sample k (all positions in the world frame):

- the URDF visuals at their rigid pose ``oMg(q_k)``, as translucent ghosts;
- each flexible link's deformed centre line through its FE nodes,
  ``x_drawn = x_rigid + scale * u`` (u the true-scale elastic displacement), as a tube of one
  cylinder per element coloured by |bending stress| on one fixed scale [0, max |sigma|];
- the RB path and the FB path drawn at the same scale, ``p_RB + scale * (p_FB - p_RB)``.

The animation has one keyframe per sample at frame ``(t_k - t_0) / dt`` and plays at
``fps = speed / dt`` frames per second, so one period takes ``period_s / speed`` seconds (speed 1 =
real time). Meshcat and matplotlib are imported inside the functions, never at module import.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin._viz_visuals import MissingMeshWarning, load_visual_model
from flexpin.errors import ModelError, OutputError, StudyError

__all__ = [
    "LinkDeformation",
    "AnimationData",
    "animation_data",
    "MissingMeshWarning",
    "load_visual_model",
    "check_playback",
    "build_animation",
    "write_html",
    "serve",
    "DEFAULT_PORT",
]

DEFAULT_PORT = 7000
"""First web port tried by :func:`serve` (meshcat's own default)."""


def _frozen(name: str, value: Any, shape: tuple[int | None, ...], where: str) -> NDArray[np.float64]:
    """Return a read-only float copy of ``value`` after checking its shape (None = any) and finiteness."""
    arr = np.array(value, dtype=float)
    if arr.ndim != len(shape) or any(
        s is not None and s != a for s, a in zip(shape, arr.shape, strict=False)
    ):
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise ModelError(f"{where}: {name} has shape {arr.shape}, expected {want}")
    if not np.all(np.isfinite(arr)):
        raise ModelError(f"{where}: {name} holds NaN or inf")
    arr.setflags(write=False)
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
        where = f"LinkDeformation {self.name!r}"
        nodes = _frozen("nodes_rigid_m", self.nodes_rigid_m, (None, None, 3), where)
        n, n_nodes = nodes.shape[:2]
        if n_nodes < 2:
            raise ModelError(f"{where}: needs at least 2 nodes, got {n_nodes}")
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
        title: Shown in the legend and the page title.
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
    _frames: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        where = "AnimationData"
        t = _frozen("time_s", self.time_s, (None,), where)
        n = t.size
        if n < 2 or np.any(np.diff(t) <= 0.0):
            raise ModelError(f"{where}: time_s needs >= 2 strictly increasing samples, got {t[:5]}...")
        object.__setattr__(self, "time_s", t)
        nq = getattr(self.model, "nq", None)
        if nq is None or not hasattr(self.visual_model, "geometryObjects"):
            raise ModelError(f"{where}: model must be a pin.Model and visual_model a pin.GeometryModel")
        object.__setattr__(self, "q", _frozen("q", self.q, (n, nq), where))
        for g in self.visual_model.geometryObjects:
            if g.parentJoint >= self.model.njoints:
                raise ModelError(
                    f"{where}: visual {g.name!r} hangs on joint {g.parentJoint}, not in the model"
                )
        links = tuple(self.links)
        for link in links:
            if not isinstance(link, LinkDeformation) or link.nodes_rigid_m.shape[0] != n:
                raise ModelError(f"{where}: link {getattr(link, 'name', link)!r} does not hold {n} samples")
        object.__setattr__(self, "links", links)
        object.__setattr__(self, "rigid_path_m", _frozen("rigid_path_m", self.rigid_path_m, (n, 3), where))
        fb = _frozen("flexible_path_m", self.flexible_path_m, (n, 3), where)
        object.__setattr__(self, "flexible_path_m", fb)
        span = float(t[-1] - t[0])
        if self.period_s is None:
            step = span / (n - 1)
        else:
            period = float(self.period_s)
            if not math.isfinite(period) or period <= span:
                raise ModelError(f"{where}: period_s = {self.period_s} must exceed the sampled span {span} s")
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

    def __repr__(self) -> str:
        kind = f"period {self.period_s} s" if self.period_s is not None else "transient"
        names = ", ".join(link.name for link in self.links)
        return f"AnimationData({self.time_s.size} samples, {kind}, flexible links: {names or 'none'})"


def animation_data(result: Any, title: str = "") -> AnimationData:
    """The :class:`AnimationData` of an analysis result (its output samples, one period).

    Args:
        result: A :class:`flexpin.analysis.Result` with its flexible part.
        title: Shown in the legend.

    Returns:
        Nodes, displacements and stresses of every flexible link, the paths, the joint motion and
        the URDF visuals.
    """
    arm, structure, elastic = result.arm, result.structure, result.elastic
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
    visual = getattr(arm, "visual_model", None)
    if visual is None:  # meshes from the URDF, ``package://`` paths through the arm's package_dirs
        packages = tuple(Path(d) for d in getattr(arm, "package_dirs", ()))
        base = Path(arm.urdf_path).parent if getattr(arm, "urdf_path", None) else None
        for d in packages:  # a URDF inside a package folder: its meshes may lie anywhere in that folder
            if base is not None and base.resolve().is_relative_to(d.resolve()):
                base = d
                break
        visual = load_visual_model(arm.model, arm.urdf_xml, package_dirs=packages, base_dir=base)
    return AnimationData(
        time_s=result.time_s,
        q=result.q_rad,
        model=arm.model,
        visual_model=visual,
        links=links,
        rigid_path_m=result.rigid_path_m,
        flexible_path_m=result.flexible_path_m,
        period_s=float(result.path.period_s),
        title=title,
    )


def check_playback(scale: float, speed: float) -> tuple[float, float]:
    """Validate the drawing scale and the playback speed.

    Args:
        scale: Factor on the elastic displacement, finite and >= 0 (0 draws the rigid arm).
        speed: Playback rate, finite and > 0 (1 = real time, 0.1 = ten times slower).

    Returns:
        (scale, speed) as floats.

    Raises:
        StudyError: A value out of range, with ``key`` "scale" or "speed".
    """
    try:
        scale_f, speed_f = float(scale), float(speed)
    except (TypeError, ValueError) as exc:
        raise StudyError(f"animation: scale and speed must be numbers, got {scale!r}, {speed!r}") from exc
    if not math.isfinite(scale_f) or scale_f < 0.0:
        raise StudyError(f"animation: --scale must be finite and >= 0, got {scale!r}", key="scale")
    if not math.isfinite(speed_f) or speed_f <= 0.0:
        raise StudyError(
            f"animation: --speed must be finite and > 0 (1 = real time), got {speed!r}", key="speed"
        )
    return scale_f, speed_f


def build_animation(
    data: AnimationData,
    scale: float = 100.0,
    speed: float = 1.0,
    *,
    vis: Any = None,
    tube_radius_m: float | None = None,
) -> tuple[Any, Any]:
    """Draw the arm, its deformed centre lines and paths into a meshcat scene and animate them.

    Args:
        data: What to draw.
        scale: Drawing factor on the elastic displacement (the results stay true scale).
        speed: Playback rate (1 = real time: one period lasts ``period_s / speed`` s).
        vis: A ``meshcat.Visualizer`` to draw into; ``None`` records into a server-less scene.
        tube_radius_m: Radius of the centre-line tubes [m]; ``None`` = 1.2 % of the scene size.

    Returns:
        (the visualizer, the ``meshcat.animation.Animation`` that was sent to it).

    Raises:
        StudyError: Bad scale or speed.
    """
    from flexpin._viz_build import draw
    from flexpin._viz_scene import SceneRecorder, import_meshcat

    scale, speed = check_playback(scale, speed)
    meshcat = import_meshcat()
    if vis is None:
        vis = meshcat.Visualizer(window=SceneRecorder())
    return vis, draw(vis, data, scale, speed, tube_radius_m)


def write_html(
    data: AnimationData, path: str | os.PathLike[str], scale: float = 100.0, speed: float = 1.0
) -> Path:
    """Write the animation as one self-contained HTML page that plays offline (no server, no network).

    The page is written to a temporary file in the same directory and moved into place (``os.replace``),
    so a reader never sees half a page.

    Args:
        data: What to draw.
        path: Output ``.html`` file.
        scale: Drawing factor on the elastic displacement.
        speed: Playback rate (1 = real time).

    Returns:
        The path written.

    Raises:
        StudyError: Bad scale or speed.
        OutputError: The file cannot be written (missing or read-only directory, a directory in the way).
    """
    from flexpin._viz_scene import static_html

    scale, speed = check_playback(scale, speed)
    out = Path(path)
    if out.is_dir():
        raise OutputError(f"cannot write the animation to {out}: it is a directory; give a file name")
    if not out.parent.is_dir():
        raise OutputError(f"cannot write the animation to {out}: directory {out.parent} does not exist")
    vis, _ = build_animation(data, scale, speed)
    html = static_html(vis.window.commands, title=data.title or "flexpin animation")
    from flexpin.io import atomic_write

    try:
        atomic_write(out, html)
    except OutputError as exc:
        raise OutputError(f"cannot write the animation to {out}: {exc}") from None
    return out


def serve(
    data: AnimationData,
    scale: float = 100.0,
    speed: float = 1.0,
    port: int | None = None,
    *,
    host: str = "127.0.0.1",
    open_browser: bool = False,
    block: bool = True,
) -> str:
    """Serve the animation from a meshcat server on ``host`` (loopback by default) until Ctrl-C.

    Meshcat 0.3.2's ``Visualizer(zmq_url=None)`` starts a server subprocess that always picks its own
    web port (7000 upwards, silently) and has no option to choose one, so the server (meshcat's
    ``ZMQWebSocketBridge``) runs here, in this process, on the chosen port. A taken port is replaced by
    the next free one, and a line says so.

    Args:
        data: What to draw.
        scale: Drawing factor on the elastic displacement.
        speed: Playback rate (1 = real time).
        port: Web port; ``None`` = :data:`DEFAULT_PORT` or the next free one.
        host: Interface to bind.
        open_browser: Open the page in the default browser.
        block: Serve until Ctrl-C (False: return after printing the URL, for tests).

    Returns:
        The page URL.

    Raises:
        StudyError: Bad scale, speed or port.
        OutputError: No free port near the one asked for.
    """
    from flexpin._viz_build import start_bridge

    scale, speed = check_playback(scale, speed)
    if port is not None and not (isinstance(port, int) and 0 < port < 65536):
        raise StudyError(f"animation: --port must be an integer in 1..65535, got {port!r}", key="port")
    vis, _ = build_animation(data, scale, speed)
    bridge, url = start_bridge(vis.window.commands, host, DEFAULT_PORT if port is None else port)
    print(f"flexpin animation at {url}  (Ctrl-C to stop)", flush=True)
    if open_browser:
        import webbrowser

        webbrowser.open(url, new=2)
    if block:
        try:
            bridge.run()
        except KeyboardInterrupt:
            print("stopped", flush=True)
        finally:
            bridge.zmq_socket.close(linger=0)
    return url
