"""Array helpers shared by the pipeline: read-only copies for the frozen dataclasses, a fast cross product."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["readonly", "cross"]


def readonly(x: Any, shape: tuple[int, ...] | None = None, name: str = "array") -> NDArray[np.float64]:
    """A read-only float64 copy of ``x``, its shape checked when ``shape`` is given.

    Raises:
        ValueError: The shape differs (the message shows both); a programming error, not a user one.
    """
    a = np.array(x, dtype=float)
    if shape is not None and a.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")
    a.setflags(write=False)
    return a


def cross(a: Any, b: Any) -> NDArray[np.float64]:
    """``a x b`` over the last axis (length 3), broadcasting.

    The products and differences of ``np.cross`` in its order (the same bits), without its axis
    bookkeeping, which dominates for short stacks.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)
