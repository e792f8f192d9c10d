r"""Lightest arm under limits: minimise the flexible mass (or a metric) over continuous study keys.

The problem, in the variables scaled to the unit box (:math:`x_i = (v_i - lo_i) / (hi_i - lo_i)`):

.. math::  \min_x f(x) / f_0 \quad \text{s.t.} \quad g_j(x) = \pm (V_j - m_j(x)) / |V_j| \ge 0,
           \quad 0 \le x \le 1

where ``f`` is the objective metric (``flexible_mass_kg``: the flexible links' beam masses), ``f_0`` its
value at the start, ``m_j`` a result metric and ``V_j`` its limit (``<=``: the plus sign). Geometric
sanity adds linear constraints on every tube section a variable changes: the wall at most the radius
(``t <= D/2``, a solid bar at equality) and ``D/t <=`` :data:`MAX_D_OVER_T` (thinner walls buckle locally
before the beam's stresses matter); a box with no point meeting them is refused before any analysis.

**Method.** ``scipy.optimize.minimize(method="SLSQP")``: the objective and the limits of a few
continuous section keys are smooth, SLSQP takes bounds and inequality constraints directly, and with
gradients it converges in a handful of iterations. Its gradients are forward differences of the
analysis (step :data:`FD_STEP` of the unit box, backwards at the upper bound), ``n`` analyses per
gradient run as one batch (in parallel on a sweep executor when ``workers > 1``). COBYLA, derivative
free, needs several times more analyses for the same tolerance; trust-constr more still. SLSQP starts
from the best point of a coarse sample of the box (a 5-point grid for one variable, else a seeded Latin
hypercube of ``4 n`` points and the centre): the feasible one of least objective, else the one of least
violation. The optimum is the best *evaluated* point that meets every limit to :data:`FEASIBLE_TOL`;
a limit is active when its margin is below :data:`ACTIVE_TOL` (relative).
"""

from flexpin.sizing.plot import convergence_plot, progress_line, summary_lines
from flexpin.sizing.search import design
from flexpin.sizing.spec import (
    ACTIVE_TOL,
    FD_STEP,
    FEASIBLE_TOL,
    LINK_METRICS,
    MAX_D_OVER_T,
    MAX_VARIABLES,
    SCHEMA,
    Design,
    Limit,
    Variable,
    parse_limit,
    parse_variable,
)

__all__ = [
    "Variable",
    "Limit",
    "Design",
    "SCHEMA",
    "LINK_METRICS",
    "MAX_VARIABLES",
    "MAX_D_OVER_T",
    "FD_STEP",
    "FEASIBLE_TOL",
    "ACTIVE_TOL",
    "parse_variable",
    "parse_limit",
    "design",
    "convergence_plot",
    "summary_lines",
    "progress_line",
]
