"""The per-link table of a result and the warnings drawn from it.

A link's row gives its length and mass, its first frequency alone (clamped at its root), its largest
stress and its largest elastic tip translation over the solver's steps; with a yield strength, its safety
factor and where and when its stress peaks. The plausibility warnings: large deflections, low safety
factors, joint torques and velocities beyond the URDF's limits.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np
from numpy.typing import NDArray

from flexpin import fem
from flexpin.elastic.response import ElasticResponse
from flexpin.elastic.whole_arm import ArmStructure

__all__ = [
    "link_table",
    "large_deflection_warnings",
    "LARGE_DEFLECTION_SHARE",
    "add_safety_factors",
    "safety_warnings",
    "limit_warnings",
]

#: Elastic tip translation, as a share of the link's length, beyond which the linear (small-deflection)
#: analysis is flagged.
LARGE_DEFLECTION_SHARE = 0.1


def link_table(
    structure: ArmStructure, response: ElasticResponse, frequencies_hz: Sequence[float]
) -> dict[str, dict[str, float]]:
    """The result's table of the flexible links.

    Per link: ``length_m``, ``mass_kg``, ``first_frequency_hz`` (given: the link alone,
    :func:`flexpin.elastic.links.link_frequency_hz`), ``max_stress_pa`` and ``max_tip_deflection_m``.
    """
    out = {}
    props = cast(tuple[fem.BeamProperties, ...], structure.frame.properties)  # a tuple once built
    for k, mesh in enumerate(structure.links):
        mu = props[mesh.elements[0]].mu_kg_m
        out[mesh.name] = {
            "length_m": mesh.length_m,
            "mass_kg": mu * mesh.length_m,
            "first_frequency_hz": float(frequencies_hz[k]),
            "max_stress_pa": float(response.peak_stress_pa[mesh.elements].max()),
            "max_tip_deflection_m": float(response.peak_translation_m[mesh.nodes[-1]]),
        }
    return out


def large_deflection_warnings(links: dict[str, dict[str, float]]) -> list[str]:
    """A warning per link whose tip moves elastically more than ``LARGE_DEFLECTION_SHARE`` of its length.

    The analysis is linear (small deflections and rotations about the rigid motion); beyond a tenth of
    a link's length its numbers are not to be trusted, however smooth they look.
    """
    out = []
    for name, row in links.items():
        tip, length = row["max_tip_deflection_m"], row["length_m"]
        if tip > LARGE_DEFLECTION_SHARE * length:
            out.append(
                f"large deflection: the tip of {name} moves {tip * 1e3:.4g} mm elastically, "
                f"{100 * tip / length:.0f} % of its {length:.4g} m length; the linear (small-deflection) "
                "analysis does not hold there: stiffen the links or slow the motion"
            )
    return out


def add_safety_factors(
    links: dict[str, dict[str, float]],
    structure: ArmStructure,
    response: ElasticResponse,
    yield_pa: Sequence[float | None],
    time_s: NDArray[np.float64],
) -> None:
    """Each link's ``safety_factor`` (yield / its largest stress), where and when that stress peaks.

    Adds ``safety_factor``, ``max_stress_time_s`` (the sample of the largest stress, of the structure's
    samples ``time_s``) and ``max_stress_at_m`` (the middle of that element, from the link's root) to
    the rows of ``links`` whose material has a yield strength (``yield_pa``, one per flexible link).
    """
    for mesh, strength in zip(structure.links, yield_pa, strict=True):
        if strength is None:
            continue
        row = links[mesh.name]
        stress = response.stress_pa[:, mesh.elements]  # (N, n_el) at the samples
        k, e = np.unravel_index(int(np.argmax(stress)), stress.shape)
        peak = row["max_stress_pa"]
        row["safety_factor"] = float(strength / peak) if peak > 0.0 else float("inf")
        row["max_stress_time_s"] = float(time_s[k])
        row["max_stress_at_m"] = float(0.5 * (mesh.s_m[e] + mesh.s_m[e + 1]))


def safety_warnings(links: dict[str, dict[str, float]], minimum: float) -> list[str]:
    """A warning per link whose safety factor is below ``minimum``."""
    out = []
    for name, row in links.items():
        sf = row.get("safety_factor")
        if sf is not None and sf < minimum:
            out.append(
                f"low safety factor: link {name} has {sf:.3g} < {minimum:g} (analysis.min_safety_factor): "
                f"its stress peaks at {row['max_stress_pa'] / 1e6:.4g} MPa, {row['max_stress_at_m']:.4g} m "
                f"from its root at t = {row['max_stress_time_s']:.6g} s; stiffen the section, choose a "
                "stronger material or slow the motion"
            )
    return out


def limit_warnings(
    joint_names: Sequence[str],
    time_s: NDArray[np.float64],
    tau_nm: NDArray[np.float64],
    v_rad_s: NDArray[np.float64],
    effort_limit: NDArray[np.float64],
    velocity_limit: NDArray[np.float64],
) -> list[str]:
    """Warnings for joints whose torque or velocity exceeds the URDF's effort or velocity limit.

    A limit of zero or less (or one not given: shorter arrays) counts as no limit; the warning names
    the joint, the sample of the largest excess, the value and the limit.
    """
    out = []
    checks = (
        ("torque", "effort", tau_nm, effort_limit, "N m"),
        ("velocity", "velocity", v_rad_s, velocity_limit, "rad/s"),
    )
    for what, kind, values, limits, unit in checks:
        for i, name in enumerate(joint_names):
            if i >= len(limits) or i >= values.shape[1] or not np.isfinite(limits[i]) or limits[i] <= 0.0:
                continue
            k = int(np.argmax(np.abs(values[:, i])))
            peak = float(abs(values[k, i]))
            if peak > limits[i]:
                out.append(
                    f"joint {name}: |{what}| = {peak:.4g} {unit} at t = {time_s[k]:.6g} s (sample {k}) "
                    f"exceeds its URDF {kind} limit of {limits[i]:.4g} {unit} ({peak / limits[i]:.3g}x; "
                    "robot.check_limits = false silences this)"
                )
    return out
