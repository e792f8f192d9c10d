"""Browser animation of the bending arm in meshcat: live on a local server, or one offline HTML page.

What is drawn at sample k (all positions in the world frame):

- the URDF visuals at their rigid pose ``oMg(q_k)``, as translucent ghosts;
- each flexible link's deformed centre line through its FE nodes,
  ``x_drawn = x_rigid + scale * u`` (u the true-scale elastic displacement), as a tube of one
  cylinder per element coloured by |bending stress| on one fixed scale [0, max |sigma|];
- the RB path and the FB path drawn at the same scale, ``p_RB + scale * (p_FB - p_RB)``.

The animation has one keyframe per sample at frame ``(t_k - t_0) / dt`` and plays at
``fps = speed / dt`` frames per second, so one period takes ``period_s / speed`` seconds (speed 1 =
real time). The offline page shows the motion's time ``t_0 + speed * clip time`` and a legend (the ghost,
the links, the paths) in an overlay; the live page shows the clip time in meshcat's controls and the
legend image in the scene. Meshcat and matplotlib are imported inside the functions, never at import.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from flexpin.base.checks import number
from flexpin.errors import OutputError, UsageError
from flexpin.io import atomic_write
from flexpin.viz.data import AnimationData, check_playback, check_port
from flexpin.viz.draw import draw
from flexpin.viz.scene import LEGEND_LINES, SceneRecorder, import_meshcat, static_html
from flexpin.viz.server import start_bridge, stop_bridge

__all__ = ["build_animation", "page_html", "write_html", "serve", "DEFAULT_PORT"]

DEFAULT_PORT = 7000
"""First web port tried by :func:`serve` (meshcat's own default)."""


def _check_data(data: Any) -> None:
    if not isinstance(data, AnimationData):
        raise UsageError(f"animation: data must be a flexpin.viz.AnimationData, got {type(data).__name__}")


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
        UsageError: Bad data, scale, speed or tube radius.
    """
    _check_data(data)
    scale, speed = check_playback(scale, speed)
    if tube_radius_m is not None:
        tube_radius_m = number(tube_radius_m, "animation: tube_radius_m", error=UsageError)
    meshcat = import_meshcat()
    if vis is None:
        vis = meshcat.Visualizer(window=SceneRecorder())
    return vis, draw(vis, data, scale, speed, tube_radius_m)


def page_html(data: AnimationData, scale: float = 100.0, speed: float = 1.0) -> str:
    """The self-contained page of :func:`write_html` as text (to write it through an ``OutputSet``).

    Raises:
        UsageError: Bad data, scale or speed.
    """
    _check_data(data)
    scale, speed = check_playback(scale, speed)
    vis, _ = build_animation(data, scale, speed)
    clock = (float(data.time_s[0]), speed)
    return static_html(vis.window.commands, data.title or "flexpin animation", clock, LEGEND_LINES)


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
        UsageError: Bad data, path, scale or speed.
        OutputError: The file cannot be written (missing or read-only directory, a directory in the way).
    """
    _check_data(data)
    if not isinstance(path, str | os.PathLike):
        raise UsageError(f"animation: the page path must be a file name, got {type(path).__name__}")
    scale, speed = check_playback(scale, speed)
    out = Path(path)
    if out.is_dir():
        raise OutputError(f"cannot write the animation to {out}: it is a directory; give a file name")
    if not out.parent.is_dir():
        raise OutputError(f"cannot write the animation to {out}: directory {out.parent} does not exist")
    html = page_html(data, scale, speed)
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
        UsageError: Bad data, scale, speed, port or host.
        OutputError: No free port near the one asked for.
    """
    _check_data(data)
    scale, speed = check_playback(scale, speed)
    port = check_port(port)
    if not isinstance(host, str) or not host:
        raise UsageError(f"animation: host must be an interface name or address, got {host!r}", key="host")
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
            stop_bridge(bridge)
    return url
