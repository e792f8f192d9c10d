"""Reuse of stage results across analyses, keyed by the content of each stage's inputs.

A plain :func:`flexpin.analyze` reuses nothing: it is a pure function of its arguments. A sweep (or any
caller that runs many related analyses) creates one :class:`AnalysisCache` and passes it to every
``analyze(study, cache=...)``: a stage whose inputs have the same content as before (the kinematic arm
of the same robot spec and URDF bytes, the IK of the same kinematics, path and options, ...) returns the
earlier result instead of running again. Keys are digests of the inputs' content
(:func:`flexpin.base.digest.content_digest`), never paths or names, so an edited file or a changed key
is a new key. Results are frozen (read-only arrays), so sharing them is safe.
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from collections.abc import Callable, Hashable
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from flexpin.base.digest import content_digest
from flexpin.fem.topology import Topology

__all__ = ["AnalysisCache", "spec_digest"]

T = TypeVar("T")


class AnalysisCache:
    """Stage results by content key, a few per stage (least recently used dropped first).

    Args:
        size: How many results each stage keeps.

    Attributes:
        hits, misses: Per stage, how often a result was reused or made.
    """

    def __init__(self, size: int = 8) -> None:
        if size < 1:
            raise ValueError(f"AnalysisCache: size must be >= 1, got {size}")
        self.size = size
        self._stages: dict[str, OrderedDict[Hashable, Any]] = {}
        self._topologies: dict[Topology, Topology] = {}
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

    def shared(self, topology: Topology) -> Topology:
        """An equal topology met before (with its dof map and assembly plans built), or this one."""
        found = self._topologies.get(topology)
        if found is None:
            if len(self._topologies) >= 4 * self.size:
                self._topologies.clear()
            found = self._topologies[topology] = topology
        return found

    def __repr__(self) -> str:
        stages = ", ".join(
            f"{s}: {self.hits.get(s, 0)}/{self.hits.get(s, 0) + self.misses.get(s, 0)}" for s in self._stages
        )
        return f"AnalysisCache(size={self.size}, reused/asked: {stages or 'nothing yet'})"


def spec_digest(spec: Any) -> str:
    """The content of a frozen spec (dataclasses of numbers, strings, arrays and nested specs) as a digest."""
    return content_digest(*_parts(spec))


def _parts(value: Any) -> list[Any]:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out: list[Any] = [type(value).__name__]
        for f in dataclasses.fields(value):
            out += [f.name, *_parts(getattr(value, f.name))]
        return out
    if isinstance(value, np.ndarray):
        return [value]
    if isinstance(value, dict):
        return [sorted(value)] + [p for k in sorted(value) for p in _parts(value[k])]
    if isinstance(value, list | tuple):
        return [len(value)] + [p for v in value for p in _parts(v)]
    if isinstance(value, Path):
        return [str(value)]
    if isinstance(value, np.generic):
        return [value.item()]
    if value is None or isinstance(value, bool | int | float | str | bytes):
        return [value]
    if hasattr(value, "items"):  # a read-only mapping
        return _parts(dict(value.items()))
    raise TypeError(f"spec_digest: cannot digest a {type(value).__name__}")
