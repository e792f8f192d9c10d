"""Content digests: the keys under which results of pure stages are reused (never paths or names)."""

from __future__ import annotations

import hashlib
import json
from typing import Any

import numpy as np

__all__ = ["content_digest"]


def content_digest(*parts: Any) -> str:
    """SHA-256 (hex) of the parts in order: bytes, numpy arrays (dtype, shape, values) or JSON-able data.

    Two calls give the same digest exactly when their parts are equal in content (JSON with sorted keys;
    other objects by ``str``, so pass only objects whose ``str`` shows their whole content).
    """
    h = hashlib.sha256()
    for part in parts:
        if isinstance(part, bytes | bytearray | memoryview):
            h.update(b"b%d:" % len(part))
            h.update(part)
        elif isinstance(part, np.ndarray):
            h.update(f"a{part.dtype.str}{part.shape}:".encode())
            h.update(np.ascontiguousarray(part).tobytes())
        else:
            text = json.dumps(part, sort_keys=True, default=str).encode()
            h.update(b"j%d:" % len(text))
            h.update(text)
    return h.hexdigest()
