"""Meshes embedded in the offline page keep no reference to anything outside it (flexpin.viz.assets)."""

from __future__ import annotations

import base64
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from flexpin.errors import RobotError
from flexpin.viz.assets import URL, clean_collada, clean_obj, embed_mesh, image_mime, texture_data_uri
from tests.viz.helpers import collada, png_bytes

NS = "{http://www.collada.org/2005/11/COLLADASchema}"
PNG = png_bytes()
PNG_URI = "data:image/png;base64," + base64.b64encode(PNG).decode()


def _images(text: str) -> dict[str, str]:
    root = ET.fromstring(text)
    return {im.get("id"): im.find(f"{NS}init_from").text for im in root.iter(f"{NS}image")}


@pytest.fixture
def package(tmp_path: Path) -> Path:
    """pkg/meshes/{tex.png, notimage.png, link.dae}, pkg/textures/up.png, and a secret outside pkg."""
    meshes = tmp_path / "pkg" / "meshes"
    meshes.mkdir(parents=True)
    (meshes / "tex.png").write_bytes(PNG)
    (meshes / "my tex.png").write_bytes(PNG)
    (meshes / "notimage.png").write_text("<svg xmlns='http://www.w3.org/2000/svg'/>")
    (tmp_path / "pkg" / "textures").mkdir()
    (tmp_path / "pkg" / "textures" / "up.png").write_bytes(PNG)
    (tmp_path / "secret.png").write_bytes(PNG)
    (meshes / "link_out.png").symlink_to(tmp_path / "secret.png")
    return meshes


@pytest.mark.parametrize(
    ("ref", "why"),
    [
        ("http://example.invalid/t.png", "a remote URL"),
        ("https://example.invalid/t.png", "a remote URL"),
        ("HTTPS://example.invalid/t.png", "a remote URL"),
        ("ftp://example.invalid/t.png", "a remote URL"),
        ("file:///etc/passwd", "a file: URL"),
        ("file:tex.png", "a file: URL"),
        ("//example.invalid/t.png", "protocol-relative"),
        ("\\\\server\\share\\t.png", "protocol-relative"),
        ("/etc/passwd", "an absolute path"),
        ("C:/textures/t.png", "a c: reference"),
        ("javascript:alert(1)", "a javascript: reference"),
        ("blob:null/1234", "a blob: reference"),
        ("../../secret.png", "leaves the mesh's package folder"),
        ("link_out.png", "leaves the mesh's package folder"),  # a symbolic link out of the package
        ("..%2F..%2Fsecret.png", "leaves the mesh's package folder"),
        ("missing.png", "not found"),
        ("notimage.png", "not a PNG"),
        ("data:text/html,<script>alert(1)</script>", "data: URI that is not"),
        ("data:image/svg+xml;base64,PHN2Zy8+", "data: URI that is not"),
        ("data:image/png;base64,AAAA", "data: URI that is not"),  # says PNG, is not one
        ("%00.png", "cannot be read"),
        ("", "empty"),
    ],
)
def test_texture_references_that_leave_the_page_are_dropped(package, ref, why):
    uri, reason = texture_data_uri(ref, package, ())
    assert uri is None and why in reason, (ref, reason)


@pytest.mark.parametrize("ref", ["tex.png", "./tex.png", "my%20tex.png", "tex.png?v=2", PNG_URI])
def test_textures_inside_the_package_become_data_uris(package, ref):
    uri, reason = texture_data_uri(ref, package, ())
    assert (uri, reason) == (PNG_URI, "")


def test_a_texture_beside_the_meshes_folder_needs_its_package_as_asset_folder(package):
    assert texture_data_uri("../textures/up.png", package, ())[0] is None
    assert texture_data_uri("../textures/up.png", package, (package.parent,))[0] == PNG_URI


def test_collada_keeps_in_package_textures_as_data_and_drops_the_rest(package):
    source = "<contributor><author>SimLab https://simlab.invalid</author>"
    source += "<source_data>file:///home/someone/link.blend</source_data></contributor>"
    text = collada(
        {"remote": "http://example.invalid/t.png", "local": "file:///etc/passwd", "inside": "tex.png"}, source
    )
    text = text.replace("<asset>", "<!-- http://example.invalid/comment --><asset>")
    clean, dropped, embedded = clean_collada(text.encode(), package)
    assert _images(clean) == {"inside": PNG_URI}
    assert embedded == ("tex.png",)
    assert len(dropped) == 2
    assert "'http://example.invalid/t.png' (a remote URL)" in dropped[0]
    assert "'file:///etc/passwd' (a file: URL" in dropped[1]
    # no URL is left but the namespace name and the embedded image
    rest = clean.replace('xmlns="http://www.collada.org/2005/11/COLLADASchema"', "").replace(PNG_URI, "")
    assert not URL.search(rest), rest
    # three.js matches tag names without prefixes: the document's namespace is written as the default
    assert "<COLLADA " in clean and "ns0:" not in clean
    assert ET.fromstring(clean).find(f"{NS}library_geometries") is not None


def test_collada_15_ref_and_hex_images(package):
    text = collada(
        {"a": "<ref>tex.png</ref>", "b": f'<hex format="PNG">{PNG.hex()}</hex>', "c": "<hex>00ff</hex>"}
    )
    text = text.replace('version="1.4.1"', 'version="1.5.0"')
    clean, dropped, embedded = clean_collada(text.encode(), package)
    assert _images(clean) == {"a": PNG_URI, "b": PNG_URI}
    assert len(dropped) == 1 and "<hex> image data" in dropped[0]


def test_collada_doctype_and_external_entities_are_not_followed(package, tmp_path):
    (tmp_path / "leak.txt").write_text("SECRET")
    text = collada({"inside": "tex.png"})
    doctype = f'<!DOCTYPE COLLADA [<!ENTITY leak SYSTEM "file://{tmp_path}/leak.txt"><!ENTITY n "1">]>'
    text = text.replace("<COLLADA", doctype + "\n<COLLADA", 1)
    clean, _, _ = clean_collada(text.replace("Z_UP", "Z_UP&n;").encode(), package)
    assert "DOCTYPE" not in clean and "ENTITY" not in clean and "leak.txt" not in clean
    assert "<up_axis>Z_UP1</up_axis>" in clean  # an internal entity is expanded
    with pytest.raises(RobotError, match="undefined entity") as err:  # an external one is not read
        clean_collada(text.replace("Z_UP", "Z_UP&leak;").encode(), package)
    assert "SECRET" not in str(err.value)


def test_collada_entity_expansion_bomb_is_refused(package):
    lol = (
        '<!ENTITY a "'
        + "x" * 100
        + '">'
        + "".join(f'<!ENTITY {chr(98 + i)} "' + f"&{chr(97 + i)};" * 10 + '">' for i in range(8))
    )
    text = collada({}).replace("<COLLADA", f"<!DOCTYPE COLLADA [{lol}]>\n<COLLADA", 1).replace("Z_UP", "&i;")
    with pytest.raises(RobotError, match="not well-formed"):
        clean_collada(text.encode(), package)


@pytest.mark.parametrize(
    "data",
    [b"<COLLADA><library_images>", b"\xff\xfe not xml", b"", "<COLLADA>\u00e9</COLLADA>".encode("latin-1")],
)
def test_collada_that_is_not_xml_is_a_robot_error(package, data):
    with pytest.raises(RobotError, match="not well-formed Collada XML"):
        clean_collada(data, package)


def test_collada_nested_too_deeply_is_a_robot_error(package):
    deep = "<COLLADA>" + "<node>" * 100_000 + "</node>" * 100_000 + "</COLLADA>"
    with pytest.raises(RobotError, match="nested too deeply"):
        clean_collada(deep.encode(), package)


def test_obj_loses_file_references_commands_comments_and_urls():
    text = (
        "# made by http://example.invalid\nmtllib http://example.invalid/m.mtl\nmtllib local.mtl\n"
        "call other.obj\ncsh rm -rf ~\nmaplib x.map\nusemap x\no http://example.invalid/name\n"
        "usemtl steel\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
    )
    clean, dropped = clean_obj(text.encode() + b"g caf\xe9\n")
    assert clean.splitlines() == ["usemtl steel", "v 0 0 0", "v 1 0 0", "v 0 1 0", "f 1 2 3", "g caf\ufffd"]
    assert [d.split(" (")[1].split(":")[0] for d in dropped] == [
        "mtllib",
        "mtllib",
        "call",
        "csh",
        "maplib",
        "usemap",
    ]


def test_embed_mesh_by_format(tmp_path):
    stl = tmp_path / "a.stl"
    stl.write_bytes(b"solid http://example.invalid\nendsolid\n")
    assert embed_mesh(stl).contents == stl.read_bytes()  # STL names no file: embedded as it is
    obj = tmp_path / "a.obj"
    obj.write_text("mtllib a.mtl\nv 0 0 0\n")
    mesh = embed_mesh(obj)
    assert (mesh.format, mesh.contents, len(mesh.dropped)) == ("obj", "v 0 0 0\n", 1)
    with pytest.raises(RobotError, match="format '.gltf' is not drawn"):
        embed_mesh(tmp_path / "a.gltf")
    with pytest.raises(RobotError, match="cannot be read"):
        embed_mesh(tmp_path / "missing.dae")


def test_unreadable_texture_is_dropped(package, monkeypatch):
    def refuse(self):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "read_bytes", refuse)  # the tests may run as root, who reads any file
    assert texture_data_uri("tex.png", package, ()) == (None, "cannot be read (Permission denied)")


def test_image_mime_by_bytes():
    assert image_mime(PNG) == "image/png"
    assert image_mime(b"\xff\xd8\xff\xe0....") == "image/jpeg"
    assert image_mime(b"GIF89a....") == "image/gif"
    assert image_mime(b"RIFF\x00\x00\x00\x00WEBPVP8 ") == "image/webp"
    assert image_mime(b"<svg/>") is None
