"""The elastic arm: the whole arm as one frame structure along its rigid motion, its response, the deviation.

:func:`build_structure` gives the :class:`ArmStructure` (K, M and the d'Alembert loads at every sample),
:func:`elastic_response` solves it (quasi-static, periodic or transient) and checks its loads against
RNEA, :func:`deviation` turns the end frame's elastic displacement into the flexible path.
"""

from flexpin.elastic.deflection import Deviation, deviation, end_deflection, path_frame
from flexpin.elastic.equilibrium import cut_wrenches, equilibrium_residual
from flexpin.elastic.links import link_diagrams, link_frequency_hz, resonance_warnings
from flexpin.elastic.response import ElasticResponse, elastic_response, resolves_in_time, world_fields
from flexpin.elastic.whole_arm import ArmStructure, LinkMesh, build_structure

__all__ = [
    "ArmStructure",
    "Deviation",
    "ElasticResponse",
    "LinkMesh",
    "build_structure",
    "cut_wrenches",
    "deviation",
    "elastic_response",
    "end_deflection",
    "equilibrium_residual",
    "link_diagrams",
    "link_frequency_hz",
    "path_frame",
    "resolves_in_time",
    "resonance_warnings",
    "world_fields",
]
