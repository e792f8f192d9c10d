"""Mesh files embedded in the offline page name nothing outside it: external references are removed.

A mesh goes into the page whole, and the browser's loaders follow what it names: a Collada
``<image><init_from>`` is fetched when the page opens (an http URL leaves the machine; a relative name
is resolved against the page, not the mesh). So each mesh is rewritten before it is embedded:

- **Collada** (``.dae``): a texture given by a relative name that resolves inside the mesh's folder or
  one of the asset folders (the same confinement as meshes, :mod:`flexpin.viz.safety`) and is a PNG,
  JPEG, GIF, WebP or BMP image (by its bytes, at most :data:`MAX_TEXTURE_BYTES`) is embedded as a
  ``data:image/...;base64`` URI, as is a ``data:`` URI or a COLLADA 1.5 ``<hex>`` block of such an
  image (re-encoded from its bytes). Every other texture (http, https, ftp, file, ``//host``, an
  absolute path, a name leaving the folders, a missing file, a ``data:`` URI that is not a raster
  image, any other scheme) is removed with its ``<image>`` element; the :class:`EmbeddedMesh` lists
  each (the caller warns). Metadata text or attributes holding a URL (``<source_data>file:///...``,
  ``<author>`` web sites, ``xsi:schemaLocation``) are blanked quietly, and comments, processing
  instructions and the document type are not kept: nothing would load them, but the page holds no
  URL. Namespace names stay (they name a schema; nothing loads them).
- **OBJ**: ``mtllib``, ``maplib``, ``usemap``, ``call`` and ``csh`` lines (files or commands the
  page never has) are removed and listed; comments and names holding a URL are left out quietly.
- **STL** (binary or ASCII) names no other file and is embedded as it is.

glTF is not drawn (meshcat 0.3.2 loads ``.dae``, ``.obj`` and ``.stl``), so it brings no references in.
"""

from __future__ import annotations

import base64
import binascii
import re
import urllib.parse
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from flexpin.errors import RobotError, short_text
from flexpin.viz.safety import is_inside

__all__ = [
    "EmbeddedMesh",
    "embed_mesh",
    "clean_collada",
    "clean_obj",
    "texture_data_uri",
    "image_mime",
    "has_url",
    "URL",
    "MAX_TEXTURE_BYTES",
]

MAX_TEXTURE_BYTES = 16 * 2**20
"""Largest texture file embedded in a page [bytes]; a larger one is dropped with the warning."""

URL = re.compile(
    r"(?i)(?<![a-z0-9+.\-])(?:[a-z][a-z0-9+.\-]*://"
    r"|(?:https?|ftps?|file|data|blob|javascript|vbscript|wss?|filesystem|jar):)"
    r"|(?<![\w/:.])//(?=[\w.\-\[])"
)
"""A URL: a scheme and ``//``, a scheme that loads without slashes, or a protocol-relative ``//host``."""

_SCHEME = re.compile(r"^([A-Za-z][A-Za-z0-9+.\-]*):")
_DATA_IMAGE = re.compile(
    r"^data:(image/(?:png|jpeg|gif|webp|bmp))((?:;[^,;]*)*?)(;base64)?,(.*)$", re.I | re.S
)
_OBJ_DROPPED_KEYWORDS = ("mtllib", "maplib", "usemap", "call", "csh")
_REMOTE = ("http", "https", "ftp", "ftps", "ws", "wss")


@dataclass(frozen=True)
class EmbeddedMesh:
    """A mesh file's content as the page embeds it.

    Attributes:
        format: ``"dae"``, ``"obj"`` or ``"stl"``.
        contents: The cleaned text (Collada, OBJ) or the file's bytes (STL).
        dropped: Each reference removed that the viewer would follow (a texture, an OBJ ``mtllib``),
            as ``'ref' (why)``.
        embedded: The textures embedded as ``data:`` URIs (their names in the mesh).
    """

    format: str
    contents: str | bytes
    dropped: tuple[str, ...] = ()
    embedded: tuple[str, ...] = ()


def image_mime(data: bytes) -> str | None:
    """The MIME type of a PNG, JPEG, GIF, WebP or BMP image by its first bytes, else ``None``."""
    if data.startswith(b"\x89PNG\r\n\x1a\n"):
        return "image/png"
    if data.startswith(b"\xff\xd8\xff"):
        return "image/jpeg"
    if data.startswith((b"GIF87a", b"GIF89a")):
        return "image/gif"
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return "image/webp"
    if data.startswith(b"BM") and len(data) > 26:
        return "image/bmp"
    return None


def _data_uri(data: bytes) -> str | None:
    mime = image_mime(data)
    return None if mime is None else f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def _decode_data_uri(ref: str) -> bytes | None:
    """The bytes of a ``data:image/...`` URI, or ``None`` when it is not one."""
    match = _DATA_IMAGE.match(ref.strip())
    if match is None:
        return None
    payload = match.group(4)
    if match.group(3):
        try:
            return base64.b64decode(re.sub(r"\s+", "", payload), validate=True)
        except (binascii.Error, ValueError):
            return None
    return urllib.parse.unquote_to_bytes(payload)


_NOT_AN_IMAGE = "not a PNG, JPEG, GIF, WebP or BMP image"


def texture_data_uri(ref: str, mesh_dir: Path, roots: Sequence[Path]) -> tuple[str | None, str]:
    """A texture reference of a mesh as a ``data:`` URI, or why it is dropped.

    Args:
        ref: The reference as written in the mesh (a relative name, a URL, a ``data:`` URI).
        mesh_dir: Folder of the mesh file (relative names are relative to it).
        roots: Folders the texture file may lie in (``mesh_dir`` counts always).

    Returns:
        (the ``data:`` URI or ``None``, the reason it was dropped or ``""``).
    """
    ref = ref.strip()
    if not ref:
        return None, "empty"
    scheme = _SCHEME.match(ref)
    if scheme is not None:
        name = scheme.group(1).lower()
        if name == "data":
            data = _decode_data_uri(ref)
            uri = None if data is None or len(data) > MAX_TEXTURE_BYTES else _data_uri(data)
            return (uri, "") if uri else (None, f"a data: URI that is {_NOT_AN_IMAGE}")
        if name in _REMOTE:
            return None, "a remote URL"
        if name == "file":
            return None, "a file: URL; textures must be relative names inside the package"
        return None, f"a {name}: reference"
    if ref.startswith(("//", "\\\\")):
        return None, "a protocol-relative URL"
    if ref.startswith(("/", "\\")):
        return None, "an absolute path; textures must be relative names inside the package"
    name = urllib.parse.unquote(re.split(r"[?#]", ref, maxsplit=1)[0]).replace("\\", "/")
    try:
        candidate = (mesh_dir / name).resolve()
        if not any(is_inside(candidate, root) for root in (mesh_dir, *roots)):
            return None, "leaves the mesh's package folder"
        if not candidate.is_file():
            return None, "not found next to the mesh"
        if candidate.stat().st_size > MAX_TEXTURE_BYTES:
            return None, f"larger than {MAX_TEXTURE_BYTES // 2**20} MiB"
        data = candidate.read_bytes()
    except (OSError, ValueError) as exc:
        return None, f"cannot be read ({getattr(exc, 'strerror', None) or exc})"
    uri = _data_uri(data)
    return (uri, "") if uri else (None, _NOT_AN_IMAGE)


def has_url(text: str) -> bool:
    """Whether ``text`` holds a :data:`URL` (a quick test for ``:`` and ``//`` first: number arrays)."""
    return (":" in text or "//" in text) and URL.search(text) is not None


def _local(tag: object) -> str:
    return tag.rpartition("}")[2] if isinstance(tag, str) else ""


def _note(ref: str, why: str) -> str:
    return f"{short_text(ref, 80)} ({why})"


def clean_collada(
    data: bytes, mesh_dir: Path, roots: Sequence[Path] = ()
) -> tuple[str, tuple[str, ...], tuple[str, ...]]:
    """Collada text without external references, in-package textures embedded (see the module docstring).

    Args:
        data: The ``.dae`` file's bytes (its XML declaration gives the encoding).
        mesh_dir: Folder of the mesh file.
        roots: Further folders its textures may lie in.

    Returns:
        (the Collada text, the textures dropped, the textures embedded). Metadata text holding a URL
        is blanked without a note: nothing would load it.

    Raises:
        RobotError: Not well-formed XML, or nested too deeply to rewrite.
    """
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise RobotError(f"not well-formed Collada XML ({exc})") from None
    parents = {child: parent for parent in root.iter() for child in parent}
    dropped: list[str] = []
    embedded: list[str] = []
    kept: set[ET.Element] = set()
    for image in [e for e in root.iter() if _local(e.tag) == "image"]:
        init = next((e for e in image.iter() if _local(e.tag) == "init_from"), None)
        hex_block = None if init is None else next((e for e in init.iter() if _local(e.tag) == "hex"), None)
        if hex_block is not None:
            ref = "<hex> image data"
            try:
                raw = bytes.fromhex("".join((hex_block.text or "").split()))
            except ValueError:
                raw = b""
            uri, why = _data_uri(raw), _NOT_AN_IMAGE
        elif init is not None:
            ref = "".join(init.itertext()).strip()
            uri, why = texture_data_uri(ref, mesh_dir, roots)
        else:
            ref, uri, why = f"<image id={image.get('id')!r}>", None, "names no file"
        if uri is not None and init is not None:
            for child in list(init):
                init.remove(child)
            init.text = uri
            kept.add(init)
            if not ref.startswith("data:"):
                embedded.append(ref)
            continue
        dropped.append(_note(ref, why))
        parent = parents.get(image)
        if parent is not None:
            parent.remove(image)
    for element in root.iter():  # metadata that nothing loads (``<source_data>``, ``<author>``): blanked
        for name, value in element.attrib.items():
            if has_url(value):
                element.set(name, "")
        if element not in kept and element.text and has_url(element.text):
            element.text = ""
        if element.tail and has_url(element.tail):
            element.tail = ""
    if isinstance(root.tag, str) and root.tag[:1] == "{":  # write the document's namespace unprefixed:
        namespace = root.tag[: root.tag.index("}") + 1]  # three.js matches tag names without a prefix
        for element in root.iter():
            if isinstance(element.tag, str) and element.tag.startswith(namespace):
                element.tag = element.tag[len(namespace) :]
        root.set("xmlns", namespace[1:-1])
    try:
        text = ET.tostring(root, encoding="unicode")
    except RecursionError:
        raise RobotError("Collada XML nested too deeply to rewrite") from None
    return '<?xml version="1.0" encoding="utf-8"?>\n' + text, tuple(dropped), tuple(embedded)


def clean_obj(data: bytes) -> tuple[str, tuple[str, ...]]:
    """OBJ text without file references, commands, comments or URLs (see the module docstring).

    Args:
        data: The ``.obj`` file's bytes (UTF-8; other bytes become U+FFFD).

    Returns:
        (the OBJ text, the lines dropped that named a file or a command).
    """
    text = data.decode("utf-8", errors="replace")
    kept: list[str] = []
    dropped: list[str] = []
    for line in text.splitlines():
        words = line.split(maxsplit=1)
        keyword = words[0].lower() if words else ""
        if keyword.startswith("#"):
            continue
        if keyword in _OBJ_DROPPED_KEYWORDS:
            dropped.append(_note(line.strip(), f"{keyword}: the page holds no other file"))
        elif not has_url(line):  # a name holding a URL (``o``, ``g``, ``usemtl``): left out quietly
            kept.append(line)
    return "\n".join(kept) + "\n", tuple(dropped)


def embed_mesh(path: Path, roots: Sequence[Path] = ()) -> EmbeddedMesh:
    """Read a ``.dae``, ``.obj`` or ``.stl`` mesh file and clean it for the page.

    Args:
        path: The mesh file.
        roots: Folders (besides the mesh's own) that its textures may lie in.

    Returns:
        The :class:`EmbeddedMesh`.

    Raises:
        RobotError: The file cannot be read, is not well-formed, or has another format.
    """
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("dae", "obj", "stl"):
        raise RobotError(f"format {path.suffix!r} is not drawn (use .dae, .stl or .obj)")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise RobotError(f"cannot be read ({exc.strerror})") from None
    if fmt == "stl":
        return EmbeddedMesh("stl", data)
    if fmt == "obj":
        text, dropped = clean_obj(data)
        return EmbeddedMesh("obj", text, dropped)
    text, dropped, embedded = clean_collada(data, path.parent, tuple(Path(r) for r in roots))
    return EmbeddedMesh("dae", text, dropped, embedded)
