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
    bookkeeping, which dominates for short stacks: component i is ``a[i+1] b[i+2] - a[i+2] b[i+1]``,
    all three at once from the cyclically permuted components (four gathers, three operations).
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.take(_NEXT, axis=-1) * b.take(_AFTER, axis=-1) - a.take(_AFTER, axis=-1) * b.take(_NEXT, axis=-1)


_NEXT, _AFTER = np.array([1, 2, 0]), np.array([2, 0, 1])  # components i + 1 and i + 2 (mod 3)
