"""Read-only array helper shared by the frozen dataclasses of the pipeline."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["readonly"]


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
