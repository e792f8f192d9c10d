"""The scene and keyframes of :func:`flexpin.viz.build_animation`.

Scene tree (under ``/meshcat/flexpin``, translated by ``-c`` so that the centre c of everything drawn
sits at the orbit target, the world origin):

- ``visuals/<geometry>``: rigid URDF visuals, pose ``oMg(q_k)``, translucent;
- ``links/<link>/e<i>``: element i of the deformed centre line, a unit cylinder with pose and
  length from its end nodes ``x = x_rigid + scale u``; its ``<object>`` carries the colour track;
- ``links/<link>/n<j>``: FE node j (dark sphere);
- ``paths/rigid``, ``paths/flexible``: static tubes along the RB path and ``p_RB + scale (p_FB - p_RB)``;
- ``legend``: a plane with the colour bar image.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.errors import UsageError
from flexpin.viz.data import DRAWN_LIMIT_M, AnimationData
from flexpin.viz.scene import legend_png, plane_geometry, rgb_to_int, segment_pose, stress_colors, tube_mesh
from flexpin.viz.visuals import visual_shape

__all__ = ["draw", "CAMERA_FOV_DEG", "CAMERA_TILT_DEG", "GHOST_OPACITY"]

CAMERA_FOV_DEG = 35.0  # vertical field of view (meshcat's default 75 deg distorts the view edges)
CAMERA_TILT_DEG = 15.0  # view direction from the plane normal (z) towards -y
GHOST_OPACITY = 0.35
RB_PATH_COLOR = 0x4D4D4D
FB_PATH_COLOR = 0xD020C8
NODE_COLOR = 0x202830


def _visual_placements(data: AnimationData) -> NDArray[np.float64]:
    """(N, n_visuals, 4, 4) world transforms oMg of every visual at every sample (Pinocchio FK)."""
    import pinocchio as pin

    model, geom = data.model, data.visual_model
    pdata, gdata = model.createData(), pin.GeometryData(geom)
    out = np.empty((data.time_s.size, len(geom.geometryObjects), 4, 4))
    for k, q in enumerate(data.q):
        pin.forwardKinematics(model, pdata, np.asarray(q))
        pin.updateGeometryPlacements(model, pdata, geom, gdata)
        for i in range(len(geom.geometryObjects)):
            out[k, i] = gdata.oMg[i].homogeneous
    return out


def _visual_radius(geometry_object: Any) -> float:
    """Radius [m] of a ball around the visual's origin that holds a primitive shape (0 for meshes)."""
    g = geometry_object.geometry
    kind = type(g).__name__
    if kind == "Box":
        return float(np.linalg.norm(g.halfSide))
    if kind in ("Cylinder", "Capsule"):
        return float(math.hypot(g.radius, g.halfLength))
    return float(getattr(g, "radius", 0.0)) if kind == "Sphere" else 0.0


def _bounds(points: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    return points.min(axis=0), points.max(axis=0)


def _setup_view(vis: Any, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.float64]:
    """Light background, no axes, grid under the arm; camera that frames the box [lo, hi]; returns c."""
    import meshcat.transformations as tf

    c = 0.5 * (lo + hi)
    vis["/Background"].set_property("top_color", [0.98, 0.98, 0.99])  # RGB in [0, 1]
    vis["/Background"].set_property("bottom_color", [0.77, 0.80, 0.85])
    vis["/Axes"].set_property("visible", False)
    vis["/Grid"].set_transform(tf.translation_matrix(-c + np.array([0.0, 0.0, lo[2] - c[2] - 0.05])))
    half = np.maximum(0.5 * (hi - lo), 1e-3)
    tan_v = math.tan(math.radians(CAMERA_FOV_DEG) / 2.0)
    tilt = math.radians(CAMERA_TILT_DEG)
    # fit the height (foreshortened by the tilt) and the width of a 16:9 view, with a margin
    dist = 1.1 * max(half[1] * math.cos(tilt) / tan_v, half[0] / (tan_v * 16.0 / 9.0)) + half[2]
    offset_world = dist * np.array([0.0, -math.sin(tilt), math.cos(tilt)])
    # the camera's parent frame "rotated" turns three.js's y-up into z-up: world (x, y, z) = (x, -z, y)
    position = [float(offset_world[0]), float(offset_world[2]), float(-offset_world[1])]
    vis["/Cameras/default"].set_transform(np.eye(4))
    vis["/Cameras/default/rotated/<object>"].set_property("fov", CAMERA_FOV_DEG)
    vis["/Cameras/default/rotated/<object>"].set_property("position", position)
    return c


def draw(vis: Any, data: AnimationData, scale: float, speed: float, tube_radius_m: float | None) -> Any:
    """Draw ``data`` into ``vis``, send the animation, and return it (see the module docstring)."""
    import meshcat.transformations as tf

    _check_drawing(data, scale, speed)
    drawn = [link.nodes_rigid_m + scale * link.displacement_m for link in data.links]
    fb_drawn = data.rigid_path_m + scale * (data.flexible_path_m - data.rigid_path_m)
    placements = _visual_placements(data)
    lo, hi = _bounds(_drawn_points(data, drawn, fb_drawn, placements))
    size = float(np.max(hi - lo))
    radius = tube_radius_m if tube_radius_m is not None else 0.012 * size
    vmax = max((float(np.max(np.abs(link.stress_pa))) for link in data.links), default=0.0) or 1.0
    root = vis["flexpin"]
    legend_lo, legend_hi = _draw_legend(root, data, lo, hi, vmax, scale, speed)
    root.set_transform(
        tf.translation_matrix(-_setup_view(vis, np.minimum(lo, legend_lo), np.maximum(hi, legend_hi)))
    )
    _draw_paths(root, data, fb_drawn, radius)
    _draw_visuals(root, data, placements)
    colors = [stress_colors(np.abs(link.stress_pa), vmax) for link in data.links]
    _draw_links(root, data, drawn, colors, radius)
    return _animate(vis, data, drawn, colors, placements, speed)


def _check_drawing(data: AnimationData, scale: float, speed: float) -> None:
    """Refuse a magnification that puts points beyond :data:`DRAWN_LIMIT_M`, or an infinite frame rate.

    Checked in Python floats before any array is scaled, so nothing overflows on the way.

    Raises:
        UsageError: Naming ``--scale`` (with the largest displacement) or ``--speed``.
    """
    rigid = [link.nodes_rigid_m for link in data.links] + [data.rigid_path_m]
    elastic = [link.displacement_m for link in data.links] + [data.flexible_path_m - data.rigid_path_m]
    far = max(float(np.max(np.abs(a))) for a in rigid)
    u_max = max(float(np.max(np.abs(a))) for a in elastic)
    if far + scale * u_max > DRAWN_LIMIT_M:
        raise UsageError(
            f"animation: --scale {scale:g} magnifies the largest elastic displacement ({u_max:.3g} m) to "
            f"{scale * u_max:.3g} m, beyond the {DRAWN_LIMIT_M:g} m a drawing may span; lower --scale",
            key="scale",
        )
    fps = speed / data.frame_step_s
    if not math.isfinite(fps) or fps <= 0.0:
        raise UsageError(
            f"animation: --speed {speed:g} over frames of {data.frame_step_s:g} s gives no usable frame rate",
            key="speed",
        )


def _drawn_points(
    data: AnimationData,
    drawn: list[NDArray[np.float64]],
    fb_drawn: NDArray[np.float64],
    placements: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Every point the scene draws (paths, nodes, a ball around each visual), for the bounds."""
    clouds = [data.rigid_path_m, fb_drawn] + [d.reshape(-1, 3) for d in drawn]
    for i, g in enumerate(data.visual_model.geometryObjects):
        r = _visual_radius(g)
        origins = placements[:, i, :3, 3]
        clouds += [origins - r, origins + r]
    return np.concatenate(clouds)


def _draw_legend(
    root: Any,
    data: AnimationData,
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    vmax: float,
    scale: float,
    speed: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The colour bar beside the content, in the plane of the arm; returns its bounds."""
    import meshcat.geometry as mg
    import meshcat.transformations as tf

    size = float(np.max(hi - lo))
    png, aspect = legend_png(vmax, scale, speed, data.title)
    leg_h = max(0.8 * float(hi[1] - lo[1]), 0.3 * size)
    leg_w = aspect * leg_h
    leg_c = np.array([hi[0] + 0.08 * size + 0.5 * leg_w, 0.5 * (lo[1] + hi[1]), hi[2] + 0.01])
    texture = mg.ImageTexture(mg.PngImage(png))
    root["legend"].set_object(
        plane_geometry(leg_w, leg_h), mg.MeshBasicMaterial(map=texture, transparent=True)
    )
    root["legend"].set_transform(tf.translation_matrix(leg_c))
    half = np.array([0.5 * leg_w, 0.5 * leg_h, 0.0])
    return leg_c - half, leg_c + half


def _draw_paths(root: Any, data: AnimationData, fb_drawn: NDArray[np.float64], radius: float) -> None:
    """The RB path (grey) and the magnified FB path (magenta) as static tubes."""
    import meshcat.geometry as mg

    for name, path, color in (
        ("rigid", data.rigid_path_m, RB_PATH_COLOR),
        ("flexible", fb_drawn, FB_PATH_COLOR),
    ):
        vertices, faces = tube_mesh(path, 0.45 * radius, closed=data.period_s is not None)
        root["paths"][name].set_object(
            mg.TriangularMeshGeometry(vertices, faces), mg.MeshLambertMaterial(color=color)
        )


def _draw_visuals(root: Any, data: AnimationData, placements: NDArray[np.float64]) -> None:
    """The URDF visuals as translucent ghosts at their first pose."""
    import meshcat.geometry as mg

    for i, g in enumerate(data.visual_model.geometryObjects):
        shape, intrinsic = visual_shape(g, data.asset_dirs)
        rgba = np.asarray(g.meshColor, float)
        node = root["visuals"][g.name]
        material = mg.MeshPhongMaterial(color=rgb_to_int(rgba[:3]), opacity=GHOST_OPACITY * float(rgba[3]))
        node["shape"].set_object(shape, material)
        node["shape"].set_transform(intrinsic)
        node.set_transform(placements[0, i])


def _draw_links(
    root: Any,
    data: AnimationData,
    drawn: list[NDArray[np.float64]],
    colors: list[NDArray[np.float64]],
    radius: float,
) -> None:
    """Each link's centre line (one cylinder per element, coloured by stress) and its nodes."""
    import meshcat.geometry as mg
    import meshcat.transformations as tf

    for link, x, rgb in zip(data.links, drawn, colors, strict=True):
        for e in range(x.shape[1] - 1):
            T, length = segment_pose(x[0, e], x[0, e + 1])
            material = mg.MeshPhongMaterial(color=rgb_to_int(rgb[0, e]))
            root["links"][link.name][f"e{e}"].set_object(mg.Cylinder(1.0, radius), material)
            root["links"][link.name][f"e{e}"].set_transform(T @ np.diag([1.0, length, 1.0, 1.0]))
        for j in range(x.shape[1]):
            root["links"][link.name][f"n{j}"].set_object(
                mg.Sphere(1.25 * radius), mg.MeshPhongMaterial(color=NODE_COLOR)
            )
            root["links"][link.name][f"n{j}"].set_transform(tf.translation_matrix(x[0, j]))


def _animate(
    vis: Any,
    data: AnimationData,
    drawn: list[NDArray[np.float64]],
    colors: list[NDArray[np.float64]],
    placements: NDArray[np.float64],
    speed: float,
) -> Any:
    """One keyframe per sample (a periodic motion closes its loop), sent to ``vis``; the animation."""
    import meshcat.transformations as tf
    from meshcat.animation import Animation

    anim = Animation(default_framerate=speed / data.frame_step_s)
    keys = [(float(f), k) for k, f in enumerate(data.frames)]
    if data.period_s is not None:
        keys.append((float(data.time_s.size), 0))  # close the loop: sample 0 again one period later
    objects = list(data.visual_model.geometryObjects)
    for frame, k in keys:
        with anim.at_frame(vis, frame) as at:
            for i, g in enumerate(objects):
                at["flexpin"]["visuals"][g.name].set_transform(placements[k, i])
            for link, x, rgb in zip(data.links, drawn, colors, strict=True):
                for e in range(x.shape[1] - 1):
                    T, length = segment_pose(x[k, e], x[k, e + 1])
                    element = at["flexpin"]["links"][link.name][f"e{e}"]
                    element.set_transform(T)
                    element.set_property("scale", "vector3", [1.0, length, 1.0])
                    element["<object>"].set_property("material.color", "color", [float(v) for v in rgb[k, e]])
                for j in range(x.shape[1]):
                    at["flexpin"]["links"][link.name][f"n{j}"].set_transform(tf.translation_matrix(x[k, j]))
    loop = data.period_s is not None if data.loop is None else bool(data.loop)
    vis.set_animation(anim, play=True, repetitions=math.inf if loop else 1)
    return anim
