"""Beam finite elements and frame structures (knows nothing of robots; testable alone against closed forms).

Elements in :mod:`~flexpin.fem.elements`, the structure in :mod:`~flexpin.fem.structure` (its
connectivity and dof map in :mod:`~flexpin.fem.topology`), assembly in :mod:`~flexpin.fem.assembly`,
constant-matrix solvers in :mod:`~flexpin.fem.solvers`, time-varying (sampled over a period) solvers in
:mod:`~flexpin.fem.series`, Ritz reduction in :mod:`~flexpin.fem.reduction`, internal forces and stresses
in :mod:`~flexpin.fem.recovery`, rigid links (master-slave constraints)
and hinges on per-sample axes in :mod:`~flexpin.fem.constraints`.
This face holds what a user of the FE package needs; the machinery the solvers share (factor
storage, band detection, pivot tests, scatter plans) stays in its modules.
"""

from __future__ import annotations

from flexpin.fem.assembly import (
    assemble,
    assemble_geometric,
    assemble_series,
    element_loads_to_global,
    expand,
    nodal_loads,
    transform_series,
)
from flexpin.fem.constraints import Hinge, RigidLink, constraint_transform, rigid_link_transform
from flexpin.fem.elements import (
    BeamProperties,
    distributed_load_local,
    dofs_per_node,
    geometric_stiffness_local,
    linear_load_maps,
    mass_local,
    point_load_local,
    shear_factor_rectangle,
    stiffness_local,
)
from flexpin.fem.recovery import end_forces, nodal_displacements, section_forces, stresses
from flexpin.fem.reduction import mode_acceleration, project, ritz_basis
from flexpin.fem.series import (
    along_time,
    factor_and_solve,
    lagrange_weights,
    march_from_rest,
    periodic_series,
    quasistatic_series,
    transient_series,
)
from flexpin.fem.solvers import (
    SeriesResult,
    buckling,
    frequencies,
    modes,
    newmark,
    periodic,
    rayleigh,
    static,
    stiffness_proportional,
)
from flexpin.fem.structure import FrameStructure, RotationalSpring, default_axes, rigid_body_mass

__all__ = [
    "BeamProperties",
    "FrameStructure",
    "Hinge",
    "RigidLink",
    "RotationalSpring",
    "SeriesResult",
    "assemble",
    "assemble_geometric",
    "assemble_series",
    "buckling",
    "constraint_transform",
    "default_axes",
    "distributed_load_local",
    "dofs_per_node",
    "element_loads_to_global",
    "end_forces",
    "expand",
    "factor_and_solve",
    "frequencies",
    "geometric_stiffness_local",
    "linear_load_maps",
    "mass_local",
    "mode_acceleration",
    "modes",
    "newmark",
    "nodal_displacements",
    "nodal_loads",
    "periodic",
    "periodic_series",
    "march_from_rest",
    "lagrange_weights",
    "along_time",
    "point_load_local",
    "project",
    "quasistatic_series",
    "rayleigh",
    "rigid_body_mass",
    "rigid_link_transform",
    "ritz_basis",
    "section_forces",
    "shear_factor_rectangle",
    "static",
    "stiffness_local",
    "stiffness_proportional",
    "stresses",
    "transform_series",
    "transient_series",
]
