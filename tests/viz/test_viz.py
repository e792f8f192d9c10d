"""Tests of flexpin.viz: data checks, scene commands, keyframe timing, geometry of what is drawn, output."""

from __future__ import annotations

import math
import os
import re
import socket
import subprocess
import sys
import urllib.request
import warnings

import matplotlib
import numpy as np
import pytest

from flexpin.errors import OutputError, UsageError
from flexpin.viz import (
    AnimationData,
    DroppedReferenceWarning,
    LinkDeformation,
    MissingMeshWarning,
    build_animation,
    load_visual_model,
    write_html,
)
from flexpin.viz.scene import SceneRecorder, import_meshcat
from tests.viz.helpers import (
    ROOT,
    animation_of,
    commands_in_page,
    decode_commands,
    hostile_package,
    live_server,
    mesh_urdf,
    references_in_commands,
    synthetic_module,
    unpack_array,
    with_changes,
)

L2, L3 = 0.3, 0.4


@pytest.fixture(scope="module")
def data() -> AnimationData:
    return synthetic_module().synthetic_data()


def test_import_does_not_load_meshcat_or_matplotlib():
    code = "import sys, flexpin.viz; print('meshcat' in sys.modules, 'matplotlib' in sys.modules)"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_synthetic_ik_puts_the_tip_on_the_seed_circle(data):
    q2, q3 = data.q[:, 0], data.q[:, 1]
    tip = np.column_stack([L2 * np.cos(q2) + L3 * np.cos(q2 + q3), L2 * np.sin(q2) + L3 * np.sin(q2 + q3)])
    radius = np.hypot(tip[:, 0] - 0.396, tip[:, 1] - 0.059)
    np.testing.assert_allclose(radius, 0.1, atol=1e-12)
    np.testing.assert_allclose(data.rigid_path_m[:, :2], tip, atol=1e-12)  # Pinocchio FK agrees
    assert np.all(q3 < 0.0)  # the seed's elbow branch
    deflection = np.linalg.norm(data.flexible_path_m - data.rigid_path_m, axis=1)
    assert 0.5e-3 < deflection.max() < 2e-3  # "about 1 mm"


@pytest.mark.parametrize(
    ("scale", "speed", "key"),
    [
        (-1.0, 1.0, "scale"),
        (math.nan, 1.0, "scale"),
        (math.inf, 1.0, "scale"),
        (100.0, 0.0, "speed"),
        (100.0, -2.0, "speed"),
        (100.0, math.nan, "speed"),
        (100.0, math.inf, "speed"),
        ("big", 1.0, "scale"),
        (True, 1.0, "scale"),
        (1e100, 1.0, "scale"),  # float32 vertices overflowed to inf
        (1e150, 1.0, "scale"),
        (1e200, 1.0, "scale"),  # an internal LinAlgError
        (1e308, 1.0, "scale"),
        (1.000001e9, 1.0, "scale"),
        (100.0, 1e160, "speed"),
        (100.0, 1e-300, "speed"),
        (100.0, 1.000001e6, "speed"),
        (100.0, 0.999999e-6, "speed"),
    ],
)
def test_bad_scale_or_speed_is_a_usage_error(data, tmp_path, scale, speed, key):
    with pytest.raises(UsageError) as err:
        build_animation(data, scale=scale, speed=speed)
    assert err.value.key == key
    with pytest.raises(UsageError):
        write_html(data, tmp_path / "a.html", scale=scale, speed=speed)
    assert not list(tmp_path.iterdir())


def test_data_checks_name_the_field_and_shape(data):
    n = data.time_s.size
    with pytest.raises(UsageError, match=r"q: expected shape \(32, 2\), got \(32, 3\)"):
        with_changes(data, q=np.zeros((n, 3)))
    with pytest.raises(UsageError, match="rigid_path_m: expected shape"):
        with_changes(data, rigid_path_m=np.zeros((n, 2)))
    with pytest.raises(UsageError, match="strictly increasing"):
        with_changes(data, time_s=data.time_s[::-1].copy())
    with pytest.raises(UsageError, match="period_s"):
        with_changes(data, period_s=0.05)
    with pytest.raises(UsageError, match="NaN or inf"):
        with_changes(data, flexible_path_m=np.full((n, 3), np.nan))
    with pytest.raises(UsageError, match="does not hold 32 samples"):
        link = data.links[0]
        with_changes(
            data,
            links=(
                LinkDeformation("x", link.nodes_rigid_m[:5], link.displacement_m[:5], link.stress_pa[:5]),
            ),
        )
    link = data.links[0]
    with pytest.raises(UsageError, match=r"stress_pa: expected shape \(32, 7\), got \(32, 8\)"):
        LinkDeformation("link2", link.nodes_rigid_m, link.displacement_m, np.zeros((n, 8)))
    with pytest.raises(ValueError, match="read-only"):
        data.q[0, 0] = 1.0


def test_one_keyframe_per_sample_and_real_time_rate(data):
    speed = 0.25
    vis, anim = build_animation(data, speed=speed)
    clips = animation_of(decode_commands(vis.window.commands))
    n = data.time_s.size
    assert len(clips) == 3 + 2 * (7 + 7 + 8)  # visuals, element tubes + their colours, nodes
    for path, clip in clips.items():
        for name, keys in clip["tracks"].items():
            times = [key["time"] for key in keys]
            # one key per sample, plus sample 0 again after one period (the loop closes)
            np.testing.assert_allclose(times, np.arange(n + 1), atol=1e-9, err_msg=f"{path}{name}")
            assert keys[-1]["value"] == pytest.approx(keys[0]["value"])
        # one period plays in period_s / speed wall-clock seconds
        assert n / clip["fps"] == pytest.approx(data.period_s / speed, rel=1e-12)


def test_transient_clip_ends_at_the_last_sample(data):
    t = data.time_s.copy()
    t[1:] += 0.001  # uneven spacing
    transient = with_changes(data, time_s=t, period_s=None)
    vis, _ = build_animation(transient, speed=2.0)
    clips = animation_of(decode_commands(vis.window.commands))
    clip = clips["/meshcat/flexpin/links/link3/n7"]
    times = np.array([key["time"] for key in clip["tracks"][".position"]])
    assert times.size == t.size
    np.testing.assert_allclose(times / clip["fps"], (t - t[0]) / 2.0, rtol=1e-12)


@pytest.mark.parametrize("scale", [0.0, 100.0])
def test_centre_line_is_rigid_plus_scaled_displacement(data, scale):
    vis, _ = build_animation(data, scale=scale)
    clips = animation_of(decode_commands(vis.window.commands))
    for link in data.links:
        x = link.nodes_rigid_m + scale * link.displacement_m
        for j in (0, 3, 7):
            keys = clips[f"/meshcat/flexpin/links/{link.name}/n{j}"]["tracks"][".position"]
            np.testing.assert_allclose([k["value"] for k in keys[:-1]], x[:, j], atol=1e-12)
        e = 4
        clip = clips[f"/meshcat/flexpin/links/{link.name}/e{e}"]["tracks"]
        mid = np.array([k["value"] for k in clip[".position"][:-1]])
        np.testing.assert_allclose(mid, 0.5 * (x[:, e] + x[:, e + 1]), atol=1e-12)
        lengths = np.array([k["value"][1] for k in clip[".scale"][:-1]])
        np.testing.assert_allclose(lengths, np.linalg.norm(x[:, e + 1] - x[:, e], axis=1), rtol=1e-12)
        # the quaternion (x, y, z, w) turns the cylinder axis y onto the element direction
        qx, qy, qz, qw = np.array([k["value"] for k in clip[".quaternion"][:-1]]).T
        axis_y = np.column_stack([2 * (qx * qy - qz * qw), 1 - 2 * (qx**2 + qz**2), 2 * (qy * qz + qx * qw)])
        direction = (x[:, e + 1] - x[:, e]) / lengths[:, None]
        np.testing.assert_allclose(axis_y, direction, atol=1e-9)
    if scale == 0.0:  # with no bending drawn the tip node sits on the rigid path
        keys = clips["/meshcat/flexpin/links/link3/n7"]["tracks"][".position"]
        np.testing.assert_allclose([k["value"] for k in keys[:-1]], data.rigid_path_m, atol=1e-12)


def test_visuals_follow_the_closed_form_kinematics(data):
    vis, _ = build_animation(data)
    clips = animation_of(decode_commands(vis.window.commands))
    q2, q3 = data.q[:, 0], data.q[:, 1]
    elbow = L2 * np.column_stack([np.cos(q2), np.sin(q2)])
    box3 = elbow + 0.2 * np.column_stack([np.cos(q2 + q3), np.sin(q2 + q3)])  # URDF visual origin of link3
    keys = clips["/meshcat/flexpin/visuals/link3_0"]["tracks"][".position"][:-1]
    np.testing.assert_allclose([k["value"][:2] for k in keys], box3, atol=1e-12)


def test_colours_span_the_stress_scale(data):
    vis, _ = build_animation(data)
    clips = animation_of(decode_commands(vis.window.commands))
    turbo = matplotlib.colormaps["turbo"]
    stress = np.abs(data.links[0].stress_pa)
    k_max, e_max = np.unravel_index(np.argmax(stress), stress.shape)
    keys = clips[f"/meshcat/flexpin/links/link2/e{e_max}/<object>"]["tracks"][".material.color"]
    top = max(float(np.max(np.abs(link.stress_pa))) for link in data.links)
    np.testing.assert_allclose(keys[k_max]["value"], turbo(stress[k_max, e_max] / top)[:3], atol=1e-12)
    np.testing.assert_allclose(keys[0]["value"], turbo(0.0)[:3], atol=1e-12)  # sin(0) = 0: unstressed


def test_paths_are_drawn_at_the_same_scale(data):
    scale = 50.0
    vis, _ = build_animation(data, scale=scale)
    decoded = decode_commands(vis.window.commands)
    meshes = {c["path"]: c for c in decoded if c["type"] == "set_object" and "/paths/" in c["path"]}
    for name, expected in (
        ("rigid", data.rigid_path_m),
        ("flexible", data.rigid_path_m + scale * (data.flexible_path_m - data.rigid_path_m)),
    ):
        geometry = meshes[f"/meshcat/flexpin/paths/{name}"]["object"]["geometries"][0]
        vertices = unpack_array(geometry["data"]["attributes"]["position"]).astype(float)
        ring_centres = vertices.reshape(len(expected), -1, 3).mean(axis=1)
        np.testing.assert_allclose(ring_centres, expected, atol=1e-6)  # float32 vertices


def test_camera_frames_the_drawing(data):
    vis, _ = build_animation(data)
    decoded = decode_commands(vis.window.commands)
    root = next(c for c in decoded if c["type"] == "set_transform" and c["path"] == "/meshcat/flexpin")
    centre = -np.array(root["matrix"][12:15])  # column-major: translation of -c
    assert np.hypot(*(centre[:2] - [0.3, 0.1])) < 0.3  # between the arm and its legend
    cam = [c["value"] for c in decoded if c["type"] == "set_property" and c.get("property") == "position"][0]
    distance = float(np.linalg.norm(cam))
    assert 0.5 < distance < 5.0  # arm ~0.7 m across: the view is neither inside it nor far away


def test_write_html_is_self_contained_and_atomic(data, tmp_path):
    urdf, packages = hostile_package(tmp_path / "in")  # link3 drawn by a mesh with external textures
    visual = load_visual_model(data.model, urdf, package_dirs=[packages])
    meshed = with_changes(data, visual_model=visual)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    with pytest.warns(DroppedReferenceWarning, match="2 external reference"):
        out = write_html(meshed, out_dir / "arm.html", scale=100.0, speed=0.1)
    assert sorted(p.name for p in out_dir.iterdir()) == ["arm.html"]  # no temp file left
    html = out.read_text(encoding="utf-8")
    urls = set(re.findall(r"https?://[^\s\"'<>)]*", html))
    assert urls <= {"http://www.w3.org/1999/xhtml"}, urls  # a namespace name, nothing to fetch
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", html)
    decoded = commands_in_page(html)
    # the decoded commands too: the mesh's text, the legend's texture, every path
    assert references_in_commands(decoded) == []
    geometries = [g for c in decoded for g in c.get("object", {}).get("geometries", [])]
    dae = [g["data"] for g in geometries if g.get("format") == "dae"]
    assert len(dae) == 1 and "data:image/png;base64," in dae[0]  # the texture inside the package, as data
    with pytest.warns(DroppedReferenceWarning):
        assert len(decoded) == len(decode_commands(build_animation(meshed)[0].window.commands))
    keys = animation_of(decoded)["/meshcat/flexpin/links/link3/e6"]["tracks"][".position"]
    assert len(keys) == data.time_s.size + 1


def test_the_command_check_can_fail(data, tmp_path):
    """The raw mesh (as embedded before the cleaning) is caught by ``references_in_commands``."""
    _, packages = hostile_package(tmp_path)
    meshcat = import_meshcat()
    import meshcat.geometry as mg

    vis = meshcat.Visualizer(window=SceneRecorder())
    vis["raw"].set_object(mg.MeshGeometry((packages / "pkg" / "meshes" / "link.dae").read_text(), "dae"))
    found = references_in_commands(decode_commands(vis.window.commands))
    assert any(f.startswith("http://example.invalid/t.png") for f in found), found
    assert any(f.startswith("file:///etc/passwd") for f in found), found


def test_write_html_unwritable_paths(data, tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        write_html(data, tmp_path / "missing" / "a.html")
    with pytest.raises(OutputError, match="is a directory"):
        write_html(data, tmp_path)
    blocker = tmp_path / "file.txt"
    blocker.write_text("x")
    with pytest.raises(OutputError):
        write_html(data, blocker / "a.html")


def test_missing_mesh_warns_and_draws_a_box(data, tmp_path):
    urdf = mesh_urdf(tmp_path, "package://nowhere/meshes/link3.stl")
    with pytest.warns(MissingMeshWarning, match="link3.stl.*not found"):
        visual = load_visual_model(data.model, urdf, package_dirs=[tmp_path])
    g = visual.geometryObjects[visual.getGeometryId("link3_0")]
    np.testing.assert_allclose(2 * np.asarray(g.geometry.halfSide), [0.1, 0.1, 0.1])  # 0.05 m x scale 2
    assert type(g.geometry).__name__ == "Box"


def test_obj_mesh_is_embedded(data, tmp_path):
    mesh_dir = tmp_path / "arm_pkg" / "meshes"
    mesh_dir.mkdir(parents=True)
    (mesh_dir / "link3.obj").write_text(
        "v 0 0 0\nv 0.4 0 0\nv 0 0.02 0\nv 0 0 0.02\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"
    )
    urdf = mesh_urdf(tmp_path, "package://arm_pkg/meshes/link3.obj")
    with warnings.catch_warnings():
        warnings.simplefilter("error", MissingMeshWarning)
        visual = load_visual_model(data.model, urdf, package_dirs=[tmp_path])
    meshed = with_changes(data, visual_model=visual)
    vis, _ = build_animation(meshed)
    decoded = decode_commands(vis.window.commands)
    shape = next(c for c in decoded if c["type"] == "set_object" and c["path"].endswith("link3_0/shape"))
    geometry = shape["object"]["geometries"][0]
    assert geometry["type"] == "_meshfile" and geometry["format"] == "obj" and "v 0.4 0 0" in geometry["data"]
    scale_cmd = next(
        c for c in decoded if c["type"] == "set_transform" and c["path"].endswith("link3_0/shape")
    )
    np.testing.assert_allclose(np.diag(np.reshape(scale_cmd["matrix"], (4, 4)))[:3], [2.0, 2.0, 2.0])


def test_serve_on_a_taken_port_picks_another(tmp_path):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = live_server(port)
        try:
            lines = [proc.stdout.readline() for _ in range(2)]
            assert f"port {port} on 127.0.0.1 is taken" in lines[0], lines
            url = re.search(r"http://127\.0\.0\.1:(\d+)/static/", lines[1])
            assert url and int(url.group(1)) != port, lines
            page = urllib.request.urlopen(url.group(0), timeout=10).read().decode()
            assert "MeshCat" in page or "meshcat" in page
        finally:
            proc.terminate()
            proc.wait(timeout=10)


def test_serve_rejects_a_bad_port(data):
    from flexpin.viz import serve

    with pytest.raises(UsageError, match="port"):
        serve(data, port=70000, block=False)
