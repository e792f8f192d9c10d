"""The per-link table of a result and the warnings drawn from it.

A link's row gives its length and mass, its first frequency alone (clamped at its root), its largest
stress and its largest elastic tip translation over the solver's steps.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

from flexpin import fem
from flexpin.elastic.response import ElasticResponse
from flexpin.elastic.whole_arm import ArmStructure

__all__ = ["link_table", "large_deflection_warnings", "LARGE_DEFLECTION_SHARE"]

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
