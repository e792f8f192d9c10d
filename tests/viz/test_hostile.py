"""The animation API under hostile or careless input: FlexpinError subclasses, never a foreign exception."""

from __future__ import annotations

import html
import warnings

import numpy as np
import pytest

from flexpin.errors import FlexpinError, RobotError, UsageError
from flexpin.viz import (
    AnimationData,
    LinkDeformation,
    MissingMeshWarning,
    animation_data,
    build_animation,
    check_playback,
    load_visual_model,
    serve,
    write_html,
)
from flexpin.viz.data import SCALE_MAX, SPEED_RANGE, check_port
from tests.viz.helpers import (
    commands_in_page,
    decode_commands,
    mesh_urdf,
    png_bytes,
    synthetic_module,
    with_changes,
)


@pytest.fixture(scope="module")
def data() -> AnimationData:
    return synthetic_module().synthetic_data(n_samples=8)


def test_the_stated_ranges_hold_at_their_edges():
    assert check_playback(0.0, SPEED_RANGE[0]) == (0.0, SPEED_RANGE[0])
    assert check_playback(SCALE_MAX, SPEED_RANGE[1]) == (SCALE_MAX, SPEED_RANGE[1])
    assert check_playback(np.float32(2.0), np.int64(1)) == (2.0, 1.0)  # numpy scalars are numbers
    for bad in (np.bool_(True), None, "1", [1.0]):
        with pytest.raises(UsageError, match="--scale must be a number"):
            check_playback(bad, 1.0)


@pytest.mark.parametrize("port", [0, -1, 65536, 99999, True, 7000.0, "7000", np.bool_(False)])
def test_bad_port_is_a_usage_error_naming_port(port):
    with pytest.raises(UsageError, match=r"--port must be an integer in 1\.\.65535") as err:
        check_playback(100.0, 1.0, port)
    assert err.value.key == "port"


@pytest.mark.parametrize("port", [None, 1, 7000, 65535, np.int64(8080), np.uint16(9000)])
def test_good_ports_pass(port):
    assert check_port(port) == (None if port is None else int(port))


def test_serve_checks_its_arguments_before_drawing(data):
    with pytest.raises(UsageError, match="port"):
        serve(data, port=70000, block=False)
    with pytest.raises(UsageError, match="host"):
        serve(data, host=None, block=False)  # type: ignore[arg-type]
    with pytest.raises(UsageError, match="AnimationData"):
        serve(None, block=False)  # type: ignore[arg-type]


def test_a_magnification_beyond_the_drawable_span_is_refused_naming_scale(data):
    link = data.links[0]
    huge = LinkDeformation(link.name, link.nodes_rigid_m, link.displacement_m * 1e290, link.stress_pa)
    wild = with_changes(data, links=(huge, *data.links[1:]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # and no numpy overflow warning on the way
        with pytest.raises(UsageError, match=r"--scale 100 magnifies .* lower --scale") as err:
            build_animation(wild, scale=100.0)
    assert err.value.key == "scale"
    build_animation(data, scale=SCALE_MAX)  # a 1 mm bending at the largest scale: 1e6 m, still drawn


def test_an_infinite_frame_rate_is_refused_naming_speed(data):
    t = np.array([0.0, 1e-305, 2e-305])
    tiny = with_changes(
        data,
        time_s=t,
        q=data.q[:3],
        links=(),
        rigid_path_m=data.rigid_path_m[:3],
        flexible_path_m=data.flexible_path_m[:3],
        period_s=None,
    )
    with pytest.raises(UsageError, match="--speed .* no usable frame rate") as err:
        build_animation(tiny, speed=1e6)
    assert err.value.key == "speed"


@pytest.mark.parametrize(
    "call",
    [
        lambda d, p: build_animation(None),
        lambda d, p: build_animation("data"),
        lambda d, p: build_animation(d, tube_radius_m=-1.0),
        lambda d, p: build_animation(d, tube_radius_m="thick"),
        lambda d, p: write_html(None, p / "a.html"),
        lambda d, p: write_html(d, 42),
        lambda d, p: write_html(d, None),
        lambda d, p: animation_data(None),
        lambda d, p: animation_data(d),
        lambda d, p: with_changes(d, title=5),
        lambda d, p: with_changes(d, period_s="long"),
        lambda d, p: with_changes(d, period_s=np.nan),
        lambda d, p: with_changes(d, links=d.links[0]),
        lambda d, p: with_changes(d, links=None),
        lambda d, p: with_changes(d, asset_dirs=[1, 2]),
        lambda d, p: with_changes(d, model=None),
        lambda d, p: with_changes(d, q="q"),
        lambda d, p: LinkDeformation(
            3, d.links[0].nodes_rigid_m, d.links[0].displacement_m, d.links[0].stress_pa
        ),
        lambda d, p: LinkDeformation("x", None, None, None),
        lambda d, p: load_visual_model(None, "robot.urdf"),
        lambda d, p: load_visual_model(d.model, 42),
        lambda d, p: load_visual_model(d.model, "<robot/>", package_dirs="pkgs"),
        lambda d, p: load_visual_model(d.model, "<robot/>", base_dir=3),
        lambda d, p: load_visual_model(d.model, p / "missing.urdf"),
        lambda d, p: load_visual_model(d.model, "<robot><link"),
    ],
)
def test_bad_arguments_raise_flexpin_errors(data, tmp_path, call):
    with pytest.raises(FlexpinError):
        call(data, tmp_path)
    assert not list(tmp_path.iterdir())


def test_user_text_in_the_page_is_plain_text(data, tmp_path):
    title = '</title><script>alert("x")</script> $\\frac{a}{$ & more'
    page = write_html(with_changes(data, title=title), tmp_path / "a.html")  # mathtext would fail
    text = page.read_text(encoding="utf-8")
    assert "<script>alert" not in text
    assert f"<title>{html.escape(title)}</title>" in text
    long_page = write_html(with_changes(data, title="x" * 100_000 + "\n\x00"), tmp_path / "b.html")
    head = long_page.read_text(encoding="utf-8").split("</title>")[0]
    assert head.endswith("x...") and len(head) < 300


def test_a_broken_collada_in_the_urdf_is_a_robot_error_and_a_non_utf8_obj_is_drawn(data, tmp_path):
    meshes = tmp_path / "pkg" / "meshes"
    meshes.mkdir(parents=True)
    (meshes / "bad.dae").write_bytes(b"<COLLADA><unclosed>\xff")
    (meshes / "bad.obj").write_bytes(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no caf\xe9\n")  # not UTF-8: fine
    with pytest.raises(RobotError, match="cannot build the visual model"):  # Pinocchio (assimp) refuses it
        load_visual_model(
            data.model, mesh_urdf(tmp_path, "package://pkg/meshes/bad.dae"), package_dirs=[tmp_path]
        )
    visual = load_visual_model(
        data.model, mesh_urdf(tmp_path, "package://pkg/meshes/bad.obj"), package_dirs=[tmp_path]
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        vis, _ = build_animation(with_changes(data, visual_model=visual))
    assert [str(w.message) for w in caught if w.category is MissingMeshWarning] == []
    shapes = [c for c in decode_commands(vis.window.commands) if c["path"].endswith("link3_0/shape")]
    assert shapes and shapes[0]["object"]["geometries"][0]["format"] == "obj"


def test_an_unparsable_collada_in_a_hand_made_visual_model_warns_and_draws_a_box(data, tmp_path):
    import pinocchio as pin

    mesh = tmp_path / "bad.dae"
    mesh.write_bytes(b"<COLLADA><unclosed>")
    visual = pin.GeometryModel()
    for g in data.visual_model.geometryObjects:
        visual.addGeometryObject(g)
    obj = visual.geometryObjects[0]
    obj.meshPath = str(mesh)
    visual.geometryObjects[0] = obj
    with pytest.warns(MissingMeshWarning, match=r"bad.dae.*not well-formed Collada XML.*drawing a box"):
        vis, _ = build_animation(with_changes(data, visual_model=visual))


def test_mesh_scale_that_is_not_three_numbers_is_a_robot_error(data, tmp_path):
    urdf = mesh_urdf(tmp_path, "package://nowhere/x.stl")
    urdf.write_text(urdf.read_text().replace('scale="2 2 2"', 'scale="a b c"'))
    with pytest.raises(RobotError, match="scale 'a b c' must be three finite numbers"):
        load_visual_model(data.model, urdf, package_dirs=[tmp_path])


def test_mesh_names_the_system_refuses_are_not_found(data, tmp_path):
    urdf = mesh_urdf(tmp_path, "meshes/" + "x" * 5000 + ".stl")  # longer than any file name
    with pytest.warns(MissingMeshWarning, match="not found"):
        load_visual_model(data.model, urdf)


def test_textures_beside_the_mesh_folder_are_kept_when_the_package_is_an_asset_dir(data, tmp_path):
    (tmp_path / "pkg" / "meshes").mkdir(parents=True)
    (tmp_path / "pkg" / "textures").mkdir()
    (tmp_path / "pkg" / "textures" / "t.png").write_bytes(png_bytes())
    from tests.viz.helpers import collada

    (tmp_path / "pkg" / "meshes" / "m.dae").write_text(collada({"t": "../textures/t.png"}))
    urdf = mesh_urdf(tmp_path, "package://pkg/meshes/m.dae")
    visual = load_visual_model(data.model, urdf, package_dirs=[tmp_path])
    for dirs, embedded in (((), False), ((tmp_path,), True)):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            page = write_html(with_changes(data, visual_model=visual, asset_dirs=dirs), tmp_path / "a.html")
        decoded = commands_in_page(page.read_text(encoding="utf-8"))
        dae = [g["data"] for c in decoded for g in c.get("object", {}).get("geometries", []) if "format" in g]
        assert ("data:image/png;base64," in dae[0]) == embedded
        assert bool(caught) != embedded, [str(w.message) for w in caught]
