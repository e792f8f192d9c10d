"""Arrays of frozen dataclasses: read-only checked copies, a short cross product, where samples rest."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["readonly", "cross", "repeats_last_from"]


def readonly(
    x: Any, shape: tuple[int | None, ...] | None = None, name: str = "array", dtype: Any = float
) -> NDArray[Any]:
    """``x`` as a read-only array of ``dtype``, its shape checked when ``shape`` is given.

    An array that is already read-only and of that type is kept (frozen objects may share it);
    anything else is copied first, so that no one else can change it.

    Args:
        x: Anything numpy turns into an array.
        shape: The expected shape; ``None`` entries match any size.
        name: What the array is, for the message.
        dtype: The element type (float64 by default).

    Raises:
        ValueError: The shape differs (the message shows both); a programming error, not a user one.
    """
    keep = isinstance(x, np.ndarray) and x.dtype == dtype and not x.flags.writeable
    a = x if keep else np.array(x, dtype=dtype)
    if shape is not None and (
        a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape, strict=True))
    ):
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name}: expected shape {want}, got {a.shape}")
    if not keep:
        a.setflags(write=False)
    return a


def cross(a: Any, b: Any) -> NDArray[np.float64]:
    """``a x b`` over the last axis (length 3), broadcasting.

    The products and differences of ``np.cross`` in its order (the same bits), without its axis
    bookkeeping, which dominates for short stacks: component i is ``a[i+1] b[i+2] - a[i+2] b[i+1]``.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.take(_NEXT, axis=-1) * b.take(_AFTER, axis=-1) - a.take(_AFTER, axis=-1) * b.take(_NEXT, axis=-1)


_NEXT, _AFTER = np.array([1, 2, 0]), np.array([2, 0, 1])  # components i + 1 and i + 2 (mod 3)


def repeats_last_from(*arrays: NDArray[Any]) -> int:
    """The first sample from which every array (samples first) repeats its last sample exactly.

    0 when all samples are the same, the last index when the last two differ.
    """
    moving = np.zeros(len(arrays[0]), dtype=bool)
    for a in arrays:
        moving |= np.any((a != a[-1]).reshape(len(a), -1), axis=1)
    changed = np.flatnonzero(moving)
    return int(changed[-1]) + 1 if changed.size else 0
