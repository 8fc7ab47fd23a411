"""Analysis on the base space: height, gamma and direction fields, singular configurations.

The height and gamma functions, Delta_rho, the rho_dot = 0 direction fields and the
singular configurations, all read from the reduction.

Functions take base points ``r`` of shape (n, m) (or (m,)) and return numpy arrays; they
evaluate the CasADi Functions of :class:`~snakeplan.mechanics.reduction.ReducedDynamics`
and never re-derive anything.

- :mod:`~snakeplan.analysis.fields`: the height functions F, the gamma functions G,
  Sigma_bar, Delta_rho, the rho_dot = 0 directions and integral curves, the base grid;
- :mod:`~snakeplan.analysis.integrating`: the integrating factor h (rho = h p) by graded
  quadrature, and h at the start of a motion;
- :mod:`~snakeplan.analysis.singular`: rcond(K), the singular configurations (their
  clustering within MERGE_RADIUS and local dimension) and the keep-out points around them.

The shared evaluation of the reduction's Functions at base points is the private
``snakeplan.analysis._common``.
"""

from .fields import (
    base_grid,
    delta_rho,
    gamma_functions,
    height_functions,
    kinematic_curve,
    kinematic_curves,
    kinematic_directions,
    sigma_bar,
)
from .integrating import (
    H_MIN_CLEARANCE,
    H_PANEL_FRACTION,
    H_PANEL_NODES,
    initial_integrating_factor,
    integrating_factor,
)
from .singular import (
    MERGE_RADIUS,
    PROBE_STEP,
    SingularConfiguration,
    keep_out_points,
    rcond_K,
    singular_configurations,
)

__all__ = [
    "H_MIN_CLEARANCE",
    "H_PANEL_FRACTION",
    "H_PANEL_NODES",
    "MERGE_RADIUS",
    "PROBE_STEP",
    "SingularConfiguration",
    "base_grid",
    "delta_rho",
    "gamma_functions",
    "height_functions",
    "initial_integrating_factor",
    "integrating_factor",
    "keep_out_points",
    "kinematic_curve",
    "kinematic_curves",
    "kinematic_directions",
    "rcond_K",
    "sigma_bar",
    "singular_configurations",
]
