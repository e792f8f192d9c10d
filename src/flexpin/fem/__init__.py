"""Beam finite elements and frame structures (imports nothing of the robot side).

Elements in :mod:`~flexpin.fem.elements`, the structure and its dof map in
:mod:`~flexpin.fem.structure`, assembly in :mod:`~flexpin.fem.assembly`, constant-matrix solvers in
:mod:`~flexpin.fem.solvers`, time-varying (sampled over a period) solvers in :mod:`~flexpin.fem.series`,
internal forces and stresses in :mod:`~flexpin.fem.recovery`, rigid links (master-slave constraints) in
:mod:`~flexpin.fem.constraints`, Ritz reduction in :mod:`~flexpin.fem.reduction`, trigonometric
interpolation of periodic samples in :mod:`~flexpin.fem.fourier`.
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
from flexpin.fem.constraints import RigidLink, RigidLinkMap, rigid_link_transform
from flexpin.fem.elements import (
    BeamProperties,
    distributed_load_local,
    dofs_per_node,
    geometric_stiffness_local,
    mass_local,
    point_load_local,
    shear_factor_circle,
    shear_factor_rectangle,
    stiffness_local,
    transformation,
)
from flexpin.fem.fourier import resample, spectral_tail
from flexpin.fem.recovery import end_forces, nodal_displacements, section_forces, stresses
from flexpin.fem.reduction import mode_acceleration, project, ritz_basis
from flexpin.fem.series import (
    CholeskyFactors,
    SeriesResult,
    factor_and_solve,
    lower_bandwidth,
    periodic_series,
    quasistatic_series,
    transient_series,
)
from flexpin.fem.solvers import (
    buckling,
    cholesky_pivots_ok,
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
    "RigidLink",
    "RigidLinkMap",
    "RotationalSpring",
    "SeriesResult",
    "CholeskyFactors",
    "factor_and_solve",
    "lower_bandwidth",
    "assemble",
    "project",
    "resample",
    "ritz_basis",
    "mode_acceleration",
    "spectral_tail",
    "assemble_geometric",
    "assemble_series",
    "buckling",
    "frequencies",
    "cholesky_pivots_ok",
    "default_axes",
    "distributed_load_local",
    "dofs_per_node",
    "element_loads_to_global",
    "end_forces",
    "expand",
    "geometric_stiffness_local",
    "mass_local",
    "modes",
    "newmark",
    "nodal_displacements",
    "nodal_loads",
    "periodic",
    "periodic_series",
    "point_load_local",
    "quasistatic_series",
    "rayleigh",
    "rigid_link_transform",
    "rigid_body_mass",
    "section_forces",
    "shear_factor_circle",
    "shear_factor_rectangle",
    "static",
    "stiffness_local",
    "stiffness_proportional",
    "stresses",
    "transform_series",
    "transformation",
    "transient_series",
]
