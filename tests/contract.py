"""The result file contract (``docs/results.md``) as a test helper: keys, types, shapes, finite numbers.

:func:`contract_errors` lists what a result object (the parsed JSON) breaks; an empty list means it
keeps the contract. Every test that writes a result file checks it here.
"""

from __future__ import annotations

import math
from typing import Any

SCHEMA = "flexpin.result/1"
LINK_KEYS = ("length_m", "mass_kg", "first_frequency_hz", "max_stress_pa", "max_tip_deflection_m")


def _shape(x: Any) -> tuple[int, ...]:
    dims = []
    while isinstance(x, list):
        dims.append(len(x))
        x = x[0] if x else None
    return tuple(dims)


def _non_finite(x: Any, where: str) -> list[str]:
    if isinstance(x, dict):
        return [e for k, v in x.items() for e in _non_finite(v, f"{where}.{k}")]
    if isinstance(x, list):
        return [e for v in x for e in _non_finite(v, where)][:1]
    if isinstance(x, float) and not math.isfinite(x):
        return [f"{where} holds a non-finite number"]
    return []


def contract_errors(r: dict[str, Any], rigid_only: bool = False) -> list[str]:
    """What the result ``r`` breaks of the contract (empty: it keeps it)."""
    errors: list[str] = []

    def need(key: str, kind: type | tuple[type, ...]) -> Any:
        if key not in r:
            errors.append(f"missing key {key!r}")
            return None
        if not isinstance(r[key], kind):
            errors.append(f"{key!r} is a {type(r[key]).__name__}")
            return None
        return r[key]

    if r.get("schema") != SCHEMA:
        errors.append(f"schema is {r.get('schema')!r}, not {SCHEMA!r}")
    need("study", dict)
    n = len(need("time_s", list) or [])
    names = need("joint_names", list) or []
    nv = len(names)
    for key, cols in (("q_rad", None), ("v_rad_s", nv), ("a_rad_s2", nv), ("tau_nm", nv)):
        value = need(key, list)
        shape = _shape(value)
        if value is not None and (len(shape) != 2 or shape[0] != n or cols not in (None, shape[1])):
            errors.append(f"{key!r} has shape {shape}")
    value = need("rigid_path_m", list)
    if value is not None and _shape(value) != (n, 3):
        errors.append(f"'rigid_path_m' has shape {_shape(value)}")
    wrench = need("joint_wrench", dict) or {}
    for name in names:
        if _shape(wrench.get(name)) != (n, 6):
            errors.append(f"joint_wrench[{name!r}] has shape {_shape(wrench.get(name))}")
    need("timing_s", dict)
    need("equilibrium_residual", (int, float))
    if not rigid_only:
        for key in ("flexible_path_m", "deflection_m", "deflection_path_m", "end_rotation_rad"):
            value = need(key, list)
            if value is not None and _shape(value) != (n, 3):
                errors.append(f"{key!r} has shape {_shape(value)}")
        value = need("deviation_m", list)
        if value is not None and _shape(value) != (n,):
            errors.append(f"'deviation_m' has shape {_shape(value)}")
        for key in ("max_abs_deflection_m", "max_abs_deviation_m", "rms_deviation_m"):
            need(key, (int, float))
        freqs = need("arm_frequencies_hz", list) or []
        if len(freqs) < 3 or any(b < a for a, b in zip(freqs, freqs[1:], strict=False)):
            errors.append("'arm_frequencies_hz' needs at least 3 ascending values")
        for name, link in (need("links", dict) or {}).items():
            errors += [f"links[{name!r}] lacks {key!r}" for key in LINK_KEYS if key not in link]
        need("warnings", list)
    return errors + _non_finite(r, "result")
