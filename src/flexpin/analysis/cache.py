"""Reuse of stage results across analyses, keyed by the content of each stage's inputs.

A plain :func:`flexpin.analyze` reuses nothing: it is a pure function of its arguments. A sweep (or any
caller that runs many related analyses) creates one :class:`AnalysisCache` and passes it to every
``analyze(study, cache=...)``: a stage whose inputs have the same content as before (the kinematic arm
of the same robot spec and URDF bytes, the IK of the same kinematics, path and options, ...) returns the
earlier result instead of running again. Keys are the inputs' content (:func:`content_key`, and the
digests an arm carries of its model), never paths or names, so an edited file or a changed key is a
new key. Results are frozen (read-only arrays), so sharing them is safe.
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from collections.abc import Callable, Hashable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from flexpin.errors import UsageError, short_text

__all__ = ["AnalysisCache", "content_key"]

T = TypeVar("T")


class AnalysisCache:
    """Stage results by content key, a few per stage (least recently used dropped first).

    Args:
        size: How many results each stage keeps (1..1000000).

    Raises:
        UsageError: ``size`` is not such an integer.

    Attributes:
        hits, misses: Per stage, how often a result was reused or made.
    """

    def __init__(self, size: int = 8) -> None:
        if not isinstance(size, int | np.integer) or isinstance(size, bool) or not 1 <= size <= 10**6:
            raise UsageError(f"AnalysisCache: size must be an integer in 1..1000000, got {short_text(size)}")
        self.size = int(size)
        self._stages: dict[str, OrderedDict[Hashable, Any]] = {}
        self.hits: dict[str, int] = {}
        self.misses: dict[str, int] = {}

    def get(self, stage: str, key: Hashable, make: Callable[[], T]) -> T:
        """The result of ``stage`` for inputs of content ``key``: kept, or ``make()`` (then kept)."""
        store = self._stages.setdefault(stage, OrderedDict())
        if key in store:
            store.move_to_end(key)
            self.hits[stage] = self.hits.get(stage, 0) + 1
            return store[key]  # type: ignore[no-any-return]
        value = make()
        self.misses[stage] = self.misses.get(stage, 0) + 1
        store[key] = value
        while len(store) > self.size:
            store.popitem(last=False)
        return value

    def __repr__(self) -> str:
        stages = ", ".join(
            f"{s}: {self.hits.get(s, 0)}/{self.hits.get(s, 0) + self.misses.get(s, 0)}" for s in self._stages
        )
        return f"AnalysisCache(size={self.size}, reused/asked: {stages or 'nothing yet'})"


_SCALARS = (bool, int, float, str, bytes)
_SEQUENCES = (list, tuple)


def content_key(value: Any) -> Hashable:
    """A hashable image of ``value`` that is equal exactly when the content is (arrays by their bytes).

    For the keys of an :class:`AnalysisCache` (which lives in one process, so Python's own hashing
    serves): frozen specs (dataclasses of numbers, strings, arrays and nested specs), mappings,
    sequences, paths and scalars.
    """
    if value is None or isinstance(value, _SCALARS):
        return value
    if isinstance(value, np.ndarray):
        return (value.dtype.str, value.shape, np.ascontiguousarray(value).tobytes())
    if isinstance(value, _SEQUENCES):
        return tuple(content_key(v) for v in value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (
            type(value).__name__,
            *(content_key(getattr(value, f.name)) for f in dataclasses.fields(value)),
        )
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return tuple((str(k), content_key(v)) for k, v in value.items())
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"content_key: cannot key a {type(value).__name__}")
