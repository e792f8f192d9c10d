"""Shared helpers of the animation tests: the synthetic seed-arm motion and a decoder of recorded pages."""

from __future__ import annotations

import base64
import contextlib
import importlib.util
import json
import os
import re
import select
import shutil
import subprocess
import sys
import time
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


@cache
def synthetic_module() -> Any:
    """The example ``examples/animate_synthetic.py`` (closed-form IK of the seed circle, made-up bending)."""
    spec = importlib.util.spec_from_file_location(
        "animate_synthetic", ROOT / "examples" / "animate_synthetic.py"
    )
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    return module


def live_server(port: int) -> subprocess.Popen[str]:
    """A ``flexpin.viz.serve`` of the synthetic motion asked for ``port``, in its own process (pipes open).

    The server prints its URL once it listens; read ``stdout`` to wait for it, and terminate the process.
    """
    script = (
        f"import sys; sys.path.insert(0, {str(ROOT)!r})\n"
        "from tests.viz.helpers import synthetic_module\n"
        "from flexpin.viz import serve\n"
        f"serve(synthetic_module().synthetic_data(n_samples=8), speed=0.1, port={port})\n"
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    return subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    )


def decode_commands(commands: list[tuple[str, str, bytes]]) -> list[dict[str, Any]]:
    """Unpack recorded meshcat commands (msgpack) into dicts."""
    import umsgpack

    return [umsgpack.unpackb(blob) for _, _, blob in commands]


def commands_in_page(html: str) -> list[dict[str, Any]]:
    """Decode every command embedded in a page written by ``flexpin.viz.write_html``."""
    import umsgpack

    blobs = re.findall(r'flexpinRun\("([A-Za-z0-9+/=]+)"\);', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def unpack_array(packed: dict[str, Any]) -> np.ndarray:
    """Decode meshcat's packed numpy array (``{"itemSize", "type", "array": Ext}``) to (n, itemSize)."""
    dtype = {"Float32Array": np.float32, "Uint32Array": np.uint32}[packed["type"]]
    flat = np.frombuffer(packed["array"].data, dtype=dtype)
    return flat.reshape(-1, packed["itemSize"])


def animation_of(decoded: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Map each animated path to its clip ``{"fps", "tracks": {".position": keys, ...}}``."""
    anims = [c for c in decoded if c["type"] == "set_animation"]
    assert len(anims) == 1, f"expected one set_animation command, found {len(anims)}"
    out = {}
    for entry in anims[0]["animations"]:
        clip = entry["clip"]
        out[entry["path"]] = {"fps": clip["fps"], "tracks": {t["name"]: t["keys"] for t in clip["tracks"]}}
    return out


def with_changes(data: Any, **changes: Any) -> Any:
    """A copy of an ``AnimationData`` with some fields changed (checked again on construction)."""
    from flexpin.viz import AnimationData

    fields = dict(
        time_s=data.time_s,
        q=data.q,
        model=data.model,
        visual_model=data.visual_model,
        links=data.links,
        rigid_path_m=data.rigid_path_m,
        flexible_path_m=data.flexible_path_m,
        period_s=data.period_s,
    )
    fields.update(changes)
    return AnimationData(**fields)


def mesh_urdf(tmp_path: Path, filename: str) -> Path:
    """The two-link URDF in ``tmp_path`` with link3's box visual replaced by a mesh (scale 2)."""
    text = (ROOT / "robots" / "two_link.urdf").read_text()
    box = '<geometry><box size="0.4 0.02 0.02"/></geometry>'
    assert box in text
    path = tmp_path / "mesh_arm.urdf"
    path.write_text(text.replace(box, f'<geometry><mesh filename="{filename}" scale="2 2 2"/></geometry>'))
    return path


def png_bytes(width: int = 2, height: int = 2) -> bytes:
    """A valid RGB PNG image of one red colour."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    rows = b"".join(b"\x00" + b"\xff\x00\x00" * width for _ in range(height))
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    body = chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b"")
    return b"\x89PNG\r\n\x1a\n" + body


def collada(images: dict[str, str], extra_asset: str = "") -> str:
    """A small Collada 1.4.1 mesh (a tetrahedron) with one image, effect and material per entry.

    Args:
        images: Image id -> the text of its ``<init_from>`` (a URL, a relative name, a data: URI).
        extra_asset: More XML inside ``<asset>`` (e.g. a ``<source_data>``).
    """
    lib_images = "".join(f'<image id="{k}"><init_from>{v}</init_from></image>' for k, v in images.items())
    effects = "".join(
        f'<effect id="e_{k}"><profile_COMMON>'
        f'<newparam sid="s_{k}"><surface type="2D"><init_from>{k}</init_from></surface></newparam>'
        f'<newparam sid="p_{k}"><sampler2D><source>s_{k}</source></sampler2D></newparam>'
        f'<technique sid="common"><lambert><diffuse><texture texture="p_{k}" texcoord="UV"/>'
        f"</diffuse></lambert></technique></profile_COMMON></effect>"
        for k in images
    )
    materials = "".join(f'<material id="m_{k}"><instance_effect url="#e_{k}"/></material>' for k in images)
    first = next(iter(images), "none")
    return f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset>{extra_asset}<unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_images>{lib_images}</library_images>
  <library_effects>{effects}</library_effects>
  <library_materials>{materials}</library_materials>
  <library_geometries><geometry id="g"><mesh>
    <source id="pos"><float_array id="pos-a" count="12">0 0 0 0.4 0 0 0 0.02 0 0 0 0.02</float_array>
      <technique_common><accessor source="#pos-a" count="4" stride="3"><param name="X" type="float"/>
      <param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common></source>
    <vertices id="v"><input semantic="POSITION" source="#pos"/></vertices>
    <triangles material="mat" count="4"><input semantic="VERTEX" source="#v" offset="0"/>
      <p>0 1 2 0 1 3 0 2 3 1 2 3</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#g"><bind_material>
    <technique_common><instance_material symbol="mat" target="#m_{first}"/></technique_common>
  </bind_material></instance_geometry></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"""


#: The textures of :func:`hostile_package`'s mesh: two that leave the page, one inside the package.
HOSTILE_TEXTURES = {
    "remote": "http://example.invalid/t.png",
    "local": "file:///etc/passwd",
    "inside": "tex.png",
}


def hostile_package(tmp_path: Path) -> tuple[Path, Path]:
    """A package ``pkg`` whose link3 visual is a Collada mesh with :data:`HOSTILE_TEXTURES`.

    Returns:
        (the URDF file, the folder that holds the package: pass it as a package dir).
    """
    meshes = tmp_path / "pkg" / "meshes"
    meshes.mkdir(parents=True)
    (meshes / "tex.png").write_bytes(png_bytes())
    source = "<contributor><source_data>file:///home/someone/link.blend</source_data></contributor>"
    (meshes / "link.dae").write_text(collada(HOSTILE_TEXTURES, source), encoding="utf-8")
    return mesh_urdf(tmp_path, "package://pkg/meshes/link.dae"), tmp_path


_URL_IN_TEXT = re.compile(r"(?i)\b(?:[a-z][a-z0-9+.\-]*://|(?:https?|ftp|file|blob|javascript|data):)")
_XMLNS = re.compile(r"""xmlns(?::[\w.\-]+)?\s*=\s*("[^"]*"|'[^']*')""")


def strings_in(value: Any) -> list[str]:
    """Every string inside a decoded command (mesh text, texture URLs, paths), depth first."""
    if isinstance(value, str):
        return [value]
    if isinstance(value, dict):
        return [s for k, v in value.items() for s in strings_in(k) + strings_in(v)]
    if isinstance(value, list | tuple):
        return [s for v in value for s in strings_in(v)]
    return []


def references_in_commands(decoded: list[dict[str, Any]]) -> list[str]:
    """URLs in the decoded commands of a page, other than data: URIs of images and namespace names.

    Each string is scanned for ``scheme://``, ``http:``, ``file:``, ``data:``... after the XML namespace
    declarations are removed (a namespace names a schema and is never fetched).
    """
    found = []
    for text in (s for c in decoded for s in strings_in(c)):
        text = _XMLNS.sub("", text)
        for match in _URL_IN_TEXT.finditer(text):
            rest = text[match.start() : match.start() + 80]
            if not re.match(r"(?i)data:image/(png|jpeg|gif|webp|bmp);base64,", rest):
                found.append(rest)
    return found


#: A headless chromium, if installed (the browser tests skip without it).
CHROMIUM = next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None)
#: Chromium flags that keep its own background traffic down and resolve no host name.
QUIET = [
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-default-apps",
    "--no-first-run",
    "--metrics-recording-only",
    "--host-resolver-rules=MAP * ~NOTFOUND",  # no name resolves: nothing can leave the machine
]


#: Real seconds a browser test waits for its page to be ready (the virtual time runs first).
READY_DEADLINE_S = 90.0


class _DevTools:
    """A headless chromium driven over its DevTools pipe (``--remote-debugging-pipe``: fd 3 in, fd 4 out).

    Messages are JSON, each ended by a NUL byte; events are kept until asked for.
    """

    def __init__(self, args: list[str], log: Path) -> None:
        import fcntl

        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()
        # above fd 10, so that moving them onto 3 and 4 in the child cannot overwrite one with the other
        high = [fcntl.fcntl(fd, fcntl.F_DUPFD, 10) for fd in (to_chrome_r, from_chrome_w)]
        for fd in (to_chrome_r, from_chrome_w):
            os.close(fd)

        def onto_3_and_4() -> None:
            os.dup2(high[0], 3)
            os.dup2(high[1], 4)

        self._log = log
        with open(log, "wb") as out:  # a file, not a pipe: a full pipe would stall the browser
            self.process = subprocess.Popen(
                [CHROMIUM, "--remote-debugging-pipe", *args], stdin=subprocess.DEVNULL, stdout=out,
                stderr=subprocess.STDOUT, pass_fds=(3, 4), preexec_fn=onto_3_and_4,
            )  # fmt: skip
        for fd in high:
            os.close(fd)
        self._buffer = b""
        self._id = 0
        self.events: list[dict[str, Any]] = []

    def _message(self, deadline: float | None = None) -> dict[str, Any]:
        """The next message; an assertion when none has come by ``deadline`` (default: READY_DEADLINE_S)."""
        deadline = time.perf_counter() + READY_DEADLINE_S if deadline is None else deadline
        while b"\0" not in self._buffer:
            wait = max(0.0, deadline - time.perf_counter())
            if not select.select([self._from_chrome], [], [], wait)[0]:
                raise AssertionError("chromium sent nothing by the deadline")
            chunk = os.read(self._from_chrome, 1 << 16)
            if not chunk:
                raise AssertionError(f"chromium closed its pipe (exit {self.process.poll()})")
            self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method: str, session: str | None = None, **params: Any) -> dict[str, Any]:
        """Send one command and return its result (events that come first are kept)."""
        self._id += 1
        message: dict[str, Any] = {"id": self._id, "method": method, "params": params}
        if session is not None:
            message["sessionId"] = session
        os.write(self._to_chrome, json.dumps(message).encode() + b"\0")
        while True:
            reply = self._message()
            if reply.get("id") == self._id:
                assert "error" not in reply, f"{method}: {reply['error']}"
                return reply.get("result", {})
            self.events.append(reply)

    def wait_event(self, method: str, deadline: float) -> None:
        """Read until an event named ``method`` has come (an assertion past ``deadline``)."""
        while not any(e.get("method") == method for e in self.events):
            assert time.perf_counter() < deadline, f"no {method} event in time"
            self.events.append(self._message(deadline))

    def close(self) -> str:
        """Close the browser; what it printed."""
        with contextlib.suppress(AssertionError, OSError):
            self.call("Browser.close")
        try:
            self.process.wait(timeout=60)
        finally:
            self.process.kill()
            os.close(self._to_chrome)
            os.close(self._from_chrome)
        return self._log.read_text(errors="replace")


def open_logged(
    page: Path, tmp_path: Path, ready: str = 'document.readyState === "complete"', budget_ms: int = 5000
) -> tuple[list[str], list[str], str, float]:
    """Open ``page`` in headless chromium: (URLs it requested per the net log, console lines, DOM, seconds).

    The page first runs ``budget_ms`` of virtual time (its timers fire as fast as the machine allows,
    the clock waiting while a fetch is pending), then the JavaScript expression ``ready`` is polled in
    real time until it is true: a loaded machine only makes the test slower, up to ``READY_DEADLINE_S``.
    Chromium's own traffic (initiator "not an origin") is left out of the requests.
    """
    assert CHROMIUM is not None, "no chromium"
    net = tmp_path / f"{page.stem}.netlog.json"
    browser = _DevTools(["--headless", "--no-sandbox", "--disable-gpu", *QUIET,
                         f"--user-data-dir={tmp_path / (page.stem + '-profile')}", f"--log-net-log={net}",
                         "--enable-logging=stderr", "--v=0", "about:blank"],
                       tmp_path / f"{page.stem}.chromium.log")  # fmt: skip
    start = time.perf_counter()
    deadline = start + READY_DEADLINE_S
    try:
        target = browser.call("Target.createTarget", url="about:blank")["targetId"]
        session = browser.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        browser.call("Page.navigate", session, url=page.resolve().as_uri())  # (set before, the clock stalls)
        browser.call("Emulation.setVirtualTimePolicy", session, policy="pauseIfNetworkFetchesPending",
                     budget=budget_ms)  # fmt: skip
        browser.wait_event("Emulation.virtualTimeBudgetExpired", deadline)
        browser.call("Emulation.setVirtualTimePolicy", session, policy="advance")

        def value(expression: str) -> Any:
            return browser.call("Runtime.evaluate", session, expression=expression, returnByValue=True)[
                "result"
            ].get("value")

        while not value(ready):
            assert time.perf_counter() < deadline, f"{page.name} not ready: {ready}"
            time.sleep(0.2)
        dom = value("document.documentElement.outerHTML")
    finally:
        stderr = browser.close()
    seconds = time.perf_counter() - start
    assert net.is_file(), f"chromium wrote no net log: {stderr[-800:]}"
    text = net.read_text()
    try:
        log = json.loads(text)
    except json.JSONDecodeError:  # a log cut at exit lacks its closing brackets
        log = json.loads(text.rstrip().rstrip(",") + "]}")
    start_job = log["constants"]["logEventTypes"]["URL_REQUEST_START_JOB"]
    requests = [
        e["params"]["url"]
        for e in log["events"]
        if e["type"] == start_job
        and "url" in e.get("params", {})
        and e["params"].get("initiator") != "not an origin"  # chromium's own traffic
    ]
    console = re.findall(r':CONSOLE(?:\(\d+\))?:?\d*\] "(.*)", source:', stderr)
    return requests, console, dom, seconds
