"""Meshcat scene primitives for :mod:`flexpin.viz`: a command recorder, shapes, tubes, colours, legend.

Nothing here knows about robots or beams: the functions take world-frame arrays and return meshcat
objects or 4x4 transforms. Meshcat and matplotlib are imported inside the functions, never at import.

Conventions: meshcat cylinders have their axis along their local y; Pinocchio/URDF cylinders along z.
A transform here is a (4, 4) homogeneous matrix ``T = [[R, p], [0, 1]]`` mapping local to world.
"""

from __future__ import annotations

import base64
import html
import io
import math
import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "import_meshcat",
    "SceneRecorder",
    "static_html",
    "LEGEND_LINES",
    "plain_text",
    "segment_pose",
    "tube_mesh",
    "stress_colors",
    "legend_png",
    "plane_geometry",
    "rgb_to_int",
    "COLORMAP",
]

TITLE_MAX = 120
"""Longest title shown (page title, legend); a longer one is cut with "..."."""

COLORMAP = "turbo"
"""Matplotlib colormap of |bending stress|: dark blue (0) through green and yellow to dark red (max)."""


def import_meshcat() -> Any:
    """Import meshcat, hiding the DeprecationWarning its server module raises on import (pyzmq >= 17)."""
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"meshcat\..*")
        warnings.filterwarnings("ignore", message=r".*zmq\.eventloop\.ioloop.*", category=DeprecationWarning)
        import meshcat
        import meshcat.servers.zmqserver  # noqa: F401

    return meshcat


class SceneRecorder:
    """A stand-in for meshcat's ``ViewerWindow`` that records commands instead of sending them.

    ``meshcat.Visualizer(window=SceneRecorder())`` accepts every scene call without a server. The
    recorded commands, in the order given, become a static page (:func:`static_html`) or are loaded
    into a live server's scene tree (:func:`flexpin.viz.serve`).

    Attributes:
        commands: ``(type, path, msgpack bytes)`` of each command, in order.
    """

    web_url = "(recorded scene: no server)"

    def __init__(self) -> None:
        self.commands: list[tuple[str, str, bytes]] = []

    def send(self, command: Any) -> None:
        """Record one meshcat command (``SetObject``, ``SetTransform``, ``SetProperty``, ...)."""
        import umsgpack

        data = command.lower()
        self.commands.append((str(data["type"]), str(data["path"]), umsgpack.packb(data)))

    def get_scene(self) -> str:
        """Return the recorded scene as one self-contained HTML page (``Visualizer.static_html``)."""
        return static_html(self.commands)

    def __repr__(self) -> str:
        return f"SceneRecorder({len(self.commands)} commands)"


#: The legend lines of the page's overlay (and of the in-scene legend image): what each object is.
LEGEND_LINES = (
    "translucent arm: the rigid-body arm (ghost, URDF visuals)",
    "tubes: the flexible links, coloured by |bending stress|",
    "grey: RB path, magenta: FB path",
)


def _hud(clock: tuple[float, float] | None, legend: tuple[str, ...]) -> str:
    """The overlay: the motion's time (updated from the viewer's animation clock) and the legend."""
    if clock is None and not legend:
        return ""
    lines = "".join(f"<div>{html.escape(plain_text(line))}</div>" for line in legend)
    script = ""
    time_line = ""
    if clock is not None:
        t0, speed = float(clock[0]), float(clock[1])
        time_line = f'<div id="flexpin-time">t = {t0:.4f} s</div>'
        script = f"""
<script>
(function () {{
  var t0 = {t0!r}, speed = {speed!r}, el = document.getElementById("flexpin-time");
  function tick() {{
    var a = viewer.animator, clip = a && isFinite(a.time) ? a.time : 0;
    el.textContent = "t = " + (t0 + clip * speed).toFixed(4) + " s";
    requestAnimationFrame(tick);
  }}
  requestAnimationFrame(tick);
}})();
</script>"""
    style = (
        "position: absolute; left: 8px; top: 8px; padding: 4px 8px; font: 13px sans-serif; "
        "background: rgba(255, 255, 255, 0.85); border-radius: 4px; pointer-events: none"
    )
    return f'<div id="flexpin-hud" style="{style}">{time_line}{lines}</div>{script}'


def static_html(
    commands: list[tuple[str, str, bytes]],
    title: str = "flexpin animation",
    clock: tuple[float, float] | None = None,
    legend: tuple[str, ...] = (),
) -> str:
    """Build a self-contained page: meshcat's viewer script inline, then every command, decoded in order.

    Unlike meshcat's own ``static_html`` (one asynchronous ``fetch`` of a data URL per command, the root
    animation first) the commands are decoded synchronously in the order recorded, so the animation
    binds to objects that already exist. The page loads nothing from anywhere (the meshes in the
    commands are cleaned of references first, :mod:`flexpin.viz.assets`). A command that the viewer
    cannot handle is reported on the browser console and the next one runs.

    Args:
        commands: Recorded ``(type, path, msgpack bytes)``.
        title: Page title, plain text (HTML-escaped here; cut to :data:`TITLE_MAX` characters).
        clock: ``(t_0 [s], speed)``: an overlay shows the motion's time ``t_0 + speed * clip time``,
            read from the viewer's animation clock at every frame (so it follows play, pause and the
            time slider); ``None``: no clock.
        legend: Lines of the overlay's legend (plain text, escaped), e.g. :data:`LEGEND_LINES`.

    Returns:
        The HTML text.
    """
    import meshcat

    viewer_root = os.path.join(os.path.dirname(meshcat.__file__), "viewer", "dist")
    with open(os.path.join(viewer_root, "main.min.js"), encoding="utf-8") as f:
        viewer_js = f.read()
    lines = [f'flexpinRun("{base64.b64encode(data).decode("ascii")}");' for _, _, data in commands]
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{html.escape(plain_text(title))}</title>
<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
function flexpinRun(b64) {{
  var raw = atob(b64);
  var bytes = new Uint8Array(raw.length);
  for (var i = 0; i < raw.length; i++) {{ bytes[i] = raw.charCodeAt(i); }}
  try {{ viewer.handle_command_bytearray(bytes); }}
  catch (err) {{ console.error("flexpin: command skipped", err); }}
}}
{chr(10).join(lines)}
</script>
{_hud(clock, tuple(legend))}
</body>
</html>
"""


def plain_text(text: str, limit: int = TITLE_MAX) -> str:
    """``text`` on one line of at most ``limit`` characters (control characters become spaces)."""
    line = "".join(c if c.isprintable() else " " for c in str(text)[: 4 * limit]).strip()
    return line if len(line) <= limit else line[: limit - 3] + "..."


def segment_pose(
    p_start: NDArray[np.float64], p_end: NDArray[np.float64]
) -> tuple[NDArray[np.float64], float]:
    """Pose and length of a unit-height meshcat cylinder (axis y) stretched from ``p_start`` to ``p_end``.

    The cylinder's transform is ``T diag(1, L, 1, 1)`` with ``T = [[R, (p_start + p_end)/2], [0, 1]]``,
    R's y column the unit direction d, L = |p_end - p_start|. R's x column is ``d x z_ref`` (z_ref the
    world z, or x when d is nearly vertical), so the frame turns smoothly with a planar arm.

    Args:
        p_start: (3,) start point [m].
        p_end: (3,) end point [m].

    Returns:
        (rigid (4, 4) transform T, length L [m]).
    """
    p0 = np.asarray(p_start, float)
    p1 = np.asarray(p_end, float)
    delta = p1 - p0
    length = float(np.linalg.norm(delta))
    d = delta / length if length > 0.0 else np.array([0.0, 1.0, 0.0])
    z_ref = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(d, z_ref)
    x /= np.linalg.norm(x)
    z = np.cross(x, d)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = x, d, z
    T[:3, 3] = 0.5 * (p0 + p1)
    return T, length


def tube_mesh(
    points_m: NDArray[np.float64], radius_m: float, closed: bool, sides: int = 8
) -> tuple[NDArray[np.float32], NDArray[np.uint32]]:
    """Triangulated tube of radius r around a polyline (for the static RB and FB paths).

    Each point P_i gets a ring ``P_i + r (cos a n1 + sin a n2)``, a = 2 pi j / sides, with n1, n2
    perpendicular to the local tangent; consecutive rings are joined by two triangles per side.

    Args:
        points_m: (N, 3) polyline [m].
        radius_m: Tube radius [m].
        closed: Join the last point back to the first (a periodic path).
        sides: Vertices per ring.

    Returns:
        (vertices (N * sides, 3), faces (M, 3)).
    """
    P = np.asarray(points_m, float)
    if not closed and len(P) > 1:  # a path that rests (a move's hold) repeats points: one ring each
        size = float(np.ptp(P, axis=0).max()) if len(P) else 0.0
        keep = np.concatenate([[True], np.linalg.norm(np.diff(P, axis=0), axis=1) > 1e-9 * max(size, 1e-12)])
        P = (
            P[keep]
            if keep.sum() > 1
            else P[:1].repeat(2, axis=0) + np.array([[0.0, 0.0, 0.0], [1e-9, 0.0, 0.0]])
        )
    n = len(P)
    tangent = np.roll(P, -1, axis=0) - np.roll(P, 1, axis=0) if closed else np.gradient(P, axis=0)
    rings = []
    for i in range(n):
        t = tangent[i] / max(float(np.linalg.norm(tangent[i])), 1e-15)
        ref = np.array([0.0, 0.0, 1.0]) if abs(t[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        n1 = np.cross(t, ref)
        n1 /= np.linalg.norm(n1)
        n2 = np.cross(t, n1)
        a = 2.0 * math.pi * np.arange(sides) / sides
        rings.append(P[i] + radius_m * (np.cos(a)[:, None] * n1 + np.sin(a)[:, None] * n2))
    vertices = np.concatenate(rings).astype(np.float32)
    faces = []
    for i in range(n if closed else n - 1):
        i2 = (i + 1) % n
        for j in range(sides):
            j2 = (j + 1) % sides
            a0, a1, b0, b1 = i * sides + j, i * sides + j2, i2 * sides + j, i2 * sides + j2
            faces += [(a0, b0, a1), (a1, b0, b1)]
    return vertices, np.asarray(faces, dtype=np.uint32)


def stress_colors(stress_abs_pa: NDArray[np.float64], vmax_pa: float) -> NDArray[np.float64]:
    """RGB colours in [0, 1] of |stress| on the fixed scale [0, vmax] (colormap :data:`COLORMAP`).

    Args:
        stress_abs_pa: Any shape, |bending stress| [Pa].
        vmax_pa: Top of the scale [Pa], > 0.

    Returns:
        Array of shape ``stress_abs_pa.shape + (3,)``.
    """
    import matplotlib

    cmap = matplotlib.colormaps[COLORMAP]
    return np.asarray(cmap(np.clip(np.asarray(stress_abs_pa) / vmax_pa, 0.0, 1.0)))[..., :3]


def rgb_to_int(rgb: Any) -> int:
    """Pack an RGB triple in [0, 1] into three.js's 0xRRGGBB integer."""
    r, g, b = (int(round(255 * min(max(float(c), 0.0), 1.0))) for c in list(rgb)[:3])
    return (r << 16) | (g << 8) | b


def legend_png(vmax_pa: float, scale: float, speed: float, title: str = "") -> tuple[bytes, float]:
    """Render the colour bar of |bending stress| (with the drawing scale and speed) as a PNG.

    Meshcat has no colour bar, so the legend is this image on a plane in the scene, beside the arm.

    Args:
        vmax_pa: Top of the stress scale [Pa].
        scale: Drawing scale of the elastic displacement.
        speed: Playback speed (1 = real time).
        title: Optional first line (e.g. the study name).

    Returns:
        (PNG bytes, aspect ratio width / height).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    width_in, height_in = 2.2, 4.0
    fig = Figure(figsize=(width_in, height_in), dpi=110)
    FigureCanvasAgg(fig)
    fig.patch.set_facecolor((1.0, 1.0, 1.0, 0.9))
    ax = fig.add_axes((0.12, 0.22, 0.2, 0.62))
    mappable = ScalarMappable(norm=Normalize(0.0, vmax_pa / 1e6), cmap=COLORMAP)
    bar = fig.colorbar(mappable, cax=ax)
    bar.ax.tick_params(labelsize=9)
    head = (plain_text(title, 40) + "\n") if title else ""  # as text: no mathtext for "$...$"
    fig.text(0.06, 0.97, head + "|bending stress| [MPa]", fontsize=9, va="top", parse_math=False)
    fig.text(0.06, 0.18, f"deflection x{scale:g}", fontsize=9, va="top")
    fig.text(0.06, 0.12, f"speed x{speed:g} (1 = real time)", fontsize=8, va="top")
    fig.text(0.06, 0.05, "translucent: rigid arm (ghost)", fontsize=7, va="bottom")
    fig.text(0.06, 0.015, "grey: RB path, magenta: FB path", fontsize=7, va="bottom")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", facecolor=fig.get_facecolor())
    return buf.getvalue(), width_in / height_in


def plane_geometry(width_m: float, height_m: float) -> Any:
    """A three.js ``PlaneGeometry`` (in the local x-y plane, facing +z) for the legend image."""
    from meshcat.geometry import Geometry

    class _Plane(Geometry):  # meshcat 0.3.2 has no plane geometry
        def lower(self, object_data: Any) -> dict[str, Any]:
            return {"uuid": self.uuid, "type": "PlaneGeometry", "width": width_m, "height": height_m}

    return _Plane()
