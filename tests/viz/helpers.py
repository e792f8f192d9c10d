"""Shared helpers of the animation tests: the synthetic seed-arm motion and a decoder of recorded pages."""

from __future__ import annotations

import base64
import importlib.util
import re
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
